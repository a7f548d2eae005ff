"""Gaussian and bell terms centred outside their variable's universe (MATLAB's invkine and
membrn engines): valid where their value on the universe reaches MIN_PEAK, a zero-term
error where it is 0 there, a tiny-term warning in between; on inputs and on outputs, where
the kernel's grid and the reference agree on them."""

from __future__ import annotations

import numpy as np
import pytest

from digfuzz.compiler import compile_ruleset
from digfuzz.compiler import reference as ref
from digfuzz.dsl import check, parse, parse_checked

OUT = "output y in [0, 1] default 0 { M = triangle(0, 0.5, 1) }"


def ruleset(term: str, out: str = OUT):
    return parse(f"ruleset r\ninput x in [0, 1] {{ L = triangle(0, 1, 1)  T = {term} }}\n{out}\n"
                 "block b {\n  rule 1: if x is T then y is M\n}\n", "t.fz")


def found(rs, severity=None):
    return {(d.code, d.span.line, d.span.col) for d in check(rs)
            if severity is None or d.severity == severity}


@pytest.mark.parametrize("term", [
    "bell(1.31, 1.756, 1.789)",  # invkine1's in1mf7, shifted onto [0, 1]
    "bell(15.021, 1.843, -0.26)",  # membrn1's in2mf1, below the universe
    "gaussian(1.5, 0.4)", "gaussian(-2, 1)",
])
def test_a_centre_outside_that_reaches_into_the_universe_is_valid(term):
    assert found(ruleset(term), "error") == set()


@pytest.mark.parametrize("term", ["gaussian(100, 1)", "bell(0.001, 200, 5)"])
def test_a_term_0_everywhere_on_the_universe_is_a_zero_term_at_the_term(term):
    assert found(ruleset(term), "error") == {("zero-term", 2, 44)}


def test_a_centre_far_enough_to_stay_below_min_peak_draws_a_tiny_term_warning():
    rs = ruleset("gaussian(25, 1)")  # at most exp(-24^2 / 2) = 5e-126, above 1e-130
    assert {c for c, _, _ in found(rs)} <= {"unused-term", "uncovered"}
    rs = ruleset("gaussian(26, 1)")  # exp(-25^2 / 2) = 1.6e-136 < 1e-130
    assert ("tiny-term", 2, 44) in found(rs, "warning") and found(rs, "error") == set()


def test_triangles_wholly_outside_stay_term_outside_universe():
    assert found(ruleset("triangle(2, 3, 4)"), "error") == {("term-outside-universe", 2, 44)}


def test_the_invkine_terms_compile_and_fire_at_the_edge():
    """invkine1's input1 with its last term centred at 17.789 on [-6.287, 17]."""
    rs = parse_checked("""ruleset r
input a in [-6.287, 17] { m6 = bell(2.363, 2.267, 13.15)  m7 = bell(1.31, 1.756, 17.789) }
output y in [0, 1.5] default 0 { k = constant(1)  j = constant(0.5) }
block b { rule: if a is m6 then y is k
  rule: if a is m7 then y is j }""")
    kernel = compile_ruleset(rs, dtype="float64")
    xs = np.array([[13.0], [16.0], [17.0], [30.0]])
    _, y, _ = kernel.step_traced(kernel.init_state(len(xs)), xs)
    y = kernel.named(y)
    want = [ref.evaluate(rs, {"a": float(v)})[1]["y"] for v in xs[:, 0]]
    np.testing.assert_allclose(np.asarray(y["y"]), want, rtol=1e-12)
    assert 0.5 < want[2] < 1.0  # m7 fires at the upper edge, short of its centre


OUTPUT_TERMS = "lo = gaussian(-0.3, 0.4)  hi = bell(0.3, 2, 1.2)  mid = triangle(0.2, 0.5, 0.8)"


@pytest.mark.parametrize("defuzzifier", ["centroid", "bisector", "mean_of_maximum",
                                         "largest_of_maximum", "smallest_of_maximum"])
def test_output_terms_centred_outside_kernel_matches_reference(defuzzifier):
    """On an output such terms put it on the resolution grid, where nothing reads a
    centre: the float64 kernel and the reference agree on every defuzzifier."""
    rs = parse_checked(f"""ruleset r
operators {{ resolution = 500 }}
input x in [0, 1] {{ a = ramp(0, 1)  b = ramp(1, 0)  c = triangle(0.2, 0.5, 0.8) }}
output y in [0, 1] default 0 defuzzifier {defuzzifier} {{ {OUTPUT_TERMS} }}
block k {{ rule: if x is a then y is hi
  rule: if x is b then y is lo
  rule: if x is c then y is mid }}""")
    kernel = compile_ruleset(rs, dtype="float64")
    assert kernel.static.outputs[0].kind == "grid"
    xs = np.linspace(0.0, 1.0, 9)
    _, y, _ = kernel.step_traced(kernel.init_state(len(xs)), xs[:, None])
    y = kernel.named(y)
    want = [ref.evaluate(rs, {"x": float(v)})[1]["y"] for v in xs]
    np.testing.assert_allclose(np.asarray(y["y"]), want, atol=1e-9)
    assert want[0] < 0.3 and want[-1] > 0.7  # the outside terms pull it to the edges
