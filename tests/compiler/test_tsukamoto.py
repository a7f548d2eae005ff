"""Tsukamoto outputs (semantics.md §5.4): each monotone shape's inverse from its definition,
kernel and reference alike; a compiled ruleset against the reference; the checker's refusal
of a term with no inverse; FLL's Tsukamoto engine in and out."""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from digfuzz.compiler import compile_ruleset
from digfuzz.compiler import membership as km
from digfuzz.compiler import reference as ref
from digfuzz.compiler import reference_math as rm
from digfuzz.dsl import check, parse, parse_checked
from digfuzz.dsl.vocabulary import TSUKAMOTO_SHAPES
from digfuzz.interchange import export_ruleset, import_text
from tests.profile import examples

SHAPES = {  # shape: params, each monotone on [0, 1]
    "ramp": (0.8, 0.2), "right_shoulder": (0.1, 0.6), "left_shoulder": (0.3, 0.9),
    "s_shape": (0.0, 0.5), "z_shape": (0.4, 1.0), "sigmoid": (-20.0, 0.5),
    "concave": (0.2, 0.6), "arc": (0.9, 0.1),
}


def test_every_monotone_shape_is_covered():
    assert set(SHAPES) == set(TSUKAMOTO_SHAPES) == set(km.INVERSE_FUNCTIONS)


@pytest.mark.parametrize("shape", sorted(SHAPES))
@pytest.mark.parametrize("a", [0.05, 0.3, 0.5, 0.77, 0.999])
def test_the_inverse_reaches_the_degree(shape, a):
    p = SHAPES[shape]
    z_ref = rm.inverse(shape, p, a)
    z_k = float(km.INVERSE_FUNCTIONS[shape](jnp.float64(a), jnp.asarray(p, jnp.float64)))
    assert z_k == pytest.approx(z_ref, rel=1e-12, abs=1e-12)
    assert rm.membership(shape, p, z_ref) == pytest.approx(a, abs=1e-9)


def test_unreachable_degrees_are_infinite():
    assert rm.inverse("sigmoid", (-20.0, 0.5), 1.0) == -math.inf
    assert math.isinf(float(km.INVERSE_FUNCTIONS["sigmoid"](jnp.float64(1.0),
                                                             jnp.asarray([-20.0, 0.5]))))


TEXT = """ruleset t
input x in [-1, 1] { lo = z_shape(-1, 0.2)  mid = gaussian(0, 0.3)  hi = s_shape(-0.2, 1) }
output y in [0, 1] default nan defuzzifier tsukamoto {
  a = ramp(0, 0.4)  b = sigmoid(-25, 0.5)  c = concave(0.95, 0.7)  d = arc(0.3, 0.9)
  e = left_shoulder(0.1, 0.5)
}
block k {
  rule: if x is lo then y is a
  rule: if x is mid then y is b and y is d
  rule: if x is hi then y is c with 0.7
  rule: if x is very lo then y is e
}
"""


@pytest.fixture(scope="module")
def tsukamoto_kernel():
    rs = parse_checked(TEXT)
    return rs, compile_ruleset(rs, dtype="float64")


@settings(max_examples=examples(10), deadline=None)
@given(st.lists(st.floats(-1.2, 1.2, allow_nan=False), min_size=8, max_size=8))
def test_kernel_matches_the_reference(tsukamoto_kernel, xs):
    rs, kernel = tsukamoto_kernel
    _, y, trace = kernel.step_traced(kernel.init_state(len(xs)), np.asarray(xs)[:, None])
    y = kernel.named(y)
    for i, v in enumerate(xs):
        _, out, r_trace = ref.evaluate(rs, {"x": v})
        got, want = float(np.asarray(y["y"])[i]), out["y"]
        assert (math.isnan(got) and math.isnan(want)) or got == pytest.approx(want, abs=1e-9)
        assert int(np.asarray(trace.status)[i, 0]) == r_trace["status"][0]


def test_a_term_with_no_inverse_is_refused_at_it():
    text = TEXT.replace("e = left_shoulder(0.1, 0.5)", "e = triangle(0, 0.5, 1)")
    found = [d for d in check(parse(text)) if d.code == "tsukamoto-shape"]
    assert len(found) == 1 and found[0].span.line == 5 and "triangle" in found[0].message


def test_tsukamoto_is_no_ruleset_wide_defuzzifier():
    text = TEXT.replace(" defuzzifier tsukamoto", "").replace(
        "ruleset t", "ruleset t\noperators { defuzzifier = tsukamoto }")
    assert "unknown-defuzzifier" in {d.code for d in check(parse(text))}


def test_fll_tsukamoto_in_and_out():
    rs = parse_checked(TEXT.replace("left_shoulder(0.1, 0.5)", "ramp(0.5, 0.1)"))  # FLL's shapes
    fll = export_ruleset(rs, "fll")
    assert "  aggregation: none\n  defuzzifier: WeightedAverage Tsukamoto" in fll
    back = import_text(fll, "t.fll", "fll").ruleset
    assert back.outputs[0].defuzzifier == "tsukamoto"
    assert [t.shape for t in back.outputs[0].terms] == [t.shape for t in rs.outputs[0].terms]
