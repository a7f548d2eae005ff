"""fuzzylite's further term families (ramp ... sigmoid_product, semantics.md §2.1): hand
values from the definitions, the kernel's, the reference's and the checker's definitions
against each other on drawn terms, and one ruleset holding every family as an input and an
output term, kernel against reference."""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from digfuzz.compiler import compile_ruleset
from digfuzz.compiler import membership as km
from digfuzz.compiler import reference as ref
from digfuzz.compiler import reference_math as rm
from digfuzz.dsl import check, extended_shapes, format_ruleset, parse, parse_checked
from digfuzz.dsl.check_numbers import SMALLEST_NORMAL
from tests.profile import examples
from tests.strategies import EXTENDED_SHAPES, membership_terms, universes

# (shape, params, x, mu) straight from the definitions (semantics.md §2.1).
HAND = [
    ("ramp", (0, 2), 0.5, 0.25), ("ramp", (0, 2), 3, 1.0), ("ramp", (2, 0), 0.5, 0.75),
    ("ramp", (2, 0), 2, 0.0),
    ("rectangle", (1, 2), 1, 1.0), ("rectangle", (1, 2), 2.01, 0.0), ("rectangle", (2, 1), 1.5, 1.0),
    ("binary", (1, 1), 1, 1.0), ("binary", (1, 1), 0.9, 0.0), ("binary", (1, -1), 1, 1.0),
    ("binary", (1, -1), 1.1, 0.0),
    ("cosine", (0, 2), 0, 1.0), ("cosine", (0, 2), 0.5, 0.5), ("cosine", (0, 2), 1.5, 0.0),
    ("concave", (0, 1), 0, 0.5), ("concave", (0, 1), 1, 1.0), ("concave", (1, 0), 1, 0.5),
    ("concave", (1, 0), -3, 1.0),
    ("spike", (0, 10), 0, 1.0), ("spike", (0, 10), 1, math.exp(-1)),
    ("semi_ellipse", (0, 2), 1, 1.0), ("semi_ellipse", (0, 2), 0.4, 0.8),
    ("semi_ellipse", (0, 2), 2.5, 0.0),
    ("arc", (0, 5), 1, 0.6), ("arc", (0, 5), 6, 1.0), ("arc", (0, 5), -1, 0.0), ("arc", (5, 0), 4, 0.6),
    ("gaussian_product", (1, 1, 2, 1), 1.5, 1.0), ("gaussian_product", (1, 1, 2, 1), 0, math.exp(-0.5)),
    ("gaussian_product", (1, 1, 2, 2), 4, math.exp(-0.5)),
    ("sigmoid_difference", (0, 1, 1, 0), 7, 0.0), ("sigmoid_difference", (0, 2, 2, 1), 0.5,
                                                    abs(1 / (1 + math.exp(-1)) - 1 / (1 + math.exp(1)))),
    ("sigmoid_product", (0, 1, -1, 0), 0, 0.25),
]


def kernel_value(shape, params, xs):
    return np.asarray(km.SHAPE_FUNCTIONS[shape](jnp.asarray(xs, jnp.float64),
                                                jnp.asarray(params, jnp.float64)))


@pytest.mark.parametrize(("shape", "params", "x", "mu"), HAND)
def test_hand_values(shape, params, x, mu):
    assert rm.membership(shape, params, x) == pytest.approx(mu, abs=1e-15)
    assert extended_shapes.VALUE[shape](x, *params) == pytest.approx(mu, abs=1e-15)
    assert float(kernel_value(shape, params, [x])[0]) == pytest.approx(mu, abs=1e-15)


def test_every_family_is_in_all_three_registries():
    assert set(EXTENDED_SHAPES) == set(extended_shapes.VALUE)
    assert set(EXTENDED_SHAPES) <= set(rm.MEMBERSHIP) & set(km.SHAPE_FUNCTIONS)


@settings(max_examples=examples(25), deadline=None)
@given(st.sampled_from(EXTENDED_SHAPES).flatmap(lambda s: universes().flatmap(
    lambda u: st.tuples(membership_terms("t", u, s), st.lists(
        st.floats(u.lo - 2, u.hi + 2, allow_nan=False), min_size=24, max_size=24)))))
def test_kernel_reference_and_checker_agree(example):
    term, xs = example
    # A subnormal literal is a checker error (number-underflow), and the kernel reads a
    # subnormal x as 0 (semantics.md §1.2): compare at the numbers each side actually sees.
    assume(all(v == 0 or abs(v) >= SMALLEST_NORMAL for v in term.params))
    xs = [0.0 if abs(v) < SMALLEST_NORMAL else v for v in xs]
    xs = xs + [term.params[0], term.params[-1]]  # edges, where a family switches branch
    k = kernel_value(term.shape, term.params, xs)  # one length: no recompiling per example
    r = np.array([rm.membership(term.shape, term.params, x) for x in xs])
    d = np.array([extended_shapes.VALUE[term.shape](x, *term.params) for x in xs])
    assert ((k >= 0) & (k <= 1)).all(), (term, xs, k)
    # sqrt(1 - t^2) and sqrt(r^2 - d^2) / r differ by up to ~sqrt(eps) where they reach 0
    tol = 1e-7 if term.shape in ("semi_ellipse", "arc") else 1e-12
    np.testing.assert_allclose(k, r, atol=tol, err_msg=str(term))
    np.testing.assert_allclose(d, r, atol=tol, err_msg=str(term))


@pytest.mark.parametrize("shape", ["semi_ellipse", "arc", "ramp", "concave", "rectangle"])
@pytest.mark.parametrize("scale", [1e-262, 1e-200, 1.0])
def test_tiny_valid_spans_agree(shape, scale):
    """start != end is all the checker asks, so a span whose square underflows (a found
    case: arc(1.16e-262, 0)) is a valid term: kernel, reference and checker agree on it."""
    params = (scale, 0.0)
    xs = [scale * f for f in (-0.5, 0.0, 0.1, 0.43, 0.5, 0.9, 1.0, 1.5)]
    k = kernel_value(shape, params, xs)
    r = np.array([rm.membership(shape, params, x) for x in xs])
    d = np.array([extended_shapes.VALUE[shape](x, *params) for x in xs])
    np.testing.assert_allclose(k, r, atol=1e-12)
    np.testing.assert_allclose(d, r, atol=1e-12)


def test_degenerate_parameters_are_positioned_errors():
    text = """ruleset r
input x in [0, 1] { a = ramp(0.5, 0.5)  b = binary(0.5, 2)
  c = cosine(0.5, 0)  d = gaussian_product(0, -1, 1, 1) }
output y in [0, 1] default 0 { z = triangle(0, 0.5, 1) }
block b { rule: if x is a then y is z }"""
    errors = [d for d in check(parse(text)) if d.severity == "error"]
    assert sorted((d.code, d.span.line) for d in errors) == \
        [("degenerate-term", 2)] * 2 + [("degenerate-term", 3)] * 2
    assert {d.message.split(":")[0] for d in errors} == {
        "term 'a'", "term 'b'", "term 'c'", "term 'd'"}
    assert "direction 1 (x >= start) or -1 (x <= start)" in next(
        d.message for d in errors if "'b'" in d.message)


def test_a_family_wholly_zero_on_the_universe_is_a_zero_term():
    text = ("ruleset r\ninput x in [0, 1] { a = rectangle(2, 3) }\n"
            "output y in [0, 1] default 0 { z = triangle(0, 0.5, 1) }\n"
            "block b { rule: if x is a then y is z }")
    assert "zero-term" in {d.code for d in check(parse(text))}


# --- every family as an input term and as an output term, one compiled kernel ---------------

FAMILY_TERMS = {
    "ramp": "ramp(0.2, 0.7)", "rectangle": "rectangle(0.3, 0.6)", "binary": "binary(0.4, -1)",
    "cosine": "cosine(0.5, 0.6)", "concave": "concave(0.7, 0.2)", "spike": "spike(0.6, 0.5)",
    "semi_ellipse": "semi_ellipse(0.1, 0.8)", "arc": "arc(0.9, 0.3)",
    "gaussian_product": "gaussian_product(0.3, 0.1, 0.6, 0.2)",
    "sigmoid_difference": "sigmoid_difference(0.2, 20, 20, 0.6)",
    "sigmoid_product": "sigmoid_product(0.3, 25, -25, 0.8)",
}


def family_ruleset():
    terms = "  ".join(f"{s} = {t}" for s, t in FAMILY_TERMS.items())
    rules = [f"rule: if x is {s} then y is {s} and w is {s}" for s in FAMILY_TERMS]
    text = "\n".join([
        "ruleset families", "operators { resolution = 400 }",
        f"input x in [0, 1] {{ {terms} }}",
        f"output y in [0, 1] default 0 {{ {terms} }}",
        f"output w in [0, 1] default 0 defuzzifier bisector {{ {terms} }}",
        "block b {", *rules, "}"])
    return parse_checked(text)


@pytest.fixture(scope="module")
def families():
    rs = family_ruleset()
    return rs, compile_ruleset(rs, dtype="float64")


@settings(max_examples=examples(10), deadline=None)
@given(st.lists(st.floats(-0.2, 1.2, allow_nan=False), min_size=8, max_size=8))
def test_family_ruleset_kernel_matches_reference(families, xs):
    rs, kernel = families
    x = np.asarray(xs, np.float64)[:, None]  # one batch size: one compile
    _, y, _ = kernel.step_traced(kernel.init_state(len(x)), x)
    y = kernel.named(y)
    for row, v in enumerate(xs):
        _, out, _ = ref.evaluate(rs, {"x": v})
        for name in ("y", "w"):
            assert float(np.asarray(y[name])[row]) == pytest.approx(out[name], abs=1e-9), (name, v)


@pytest.mark.parametrize("implication", ["einstein", "hamacher"])
def test_any_t_norm_implies_on_the_grid(implication):
    rs = parse_checked(f"""ruleset t
operators {{ implication = {implication}  resolution = 300 }}
input x in [0, 1] {{ a = triangle(0, 0.3, 0.7)  b = ramp(0.4, 1) }}
output y in [0, 1] default 0 {{ p = triangle(0, 0.2, 0.6)  q = trapezoid(0.3, 0.6, 0.8, 1) }}
block k {{ rule: if x is a then y is p
  rule: if x is b then y is q }}""")
    kernel = compile_ruleset(rs, dtype="float64")
    assert kernel.static.outputs[0].kind == "grid"  # exact only for min and product
    xs = np.linspace(0.05, 0.95, 8)
    _, y, _ = kernel.step_traced(kernel.init_state(len(xs)), xs[:, None])
    y = kernel.named(y)
    want = [ref.evaluate(rs, {"x": float(v)})[1]["y"] for v in xs]
    np.testing.assert_allclose(np.asarray(y["y"]), want, atol=1e-9)
    product = parse_checked(rs_text := format_ruleset(rs).replace(implication, "product"))
    assert compile_ruleset(product, dtype="float64").static.outputs[0].kind == "exact", rs_text


def test_a_subnormal_input_is_read_as_0_by_kernel_and_reference():
    """XLA's CPU code reads subnormal operands as 0; the reference's clamp step does the
    same (semantics.md §1.2), so a step family agrees at x = -5e-324 (a found case)."""
    rs = parse_checked("ruleset r\ninput x in [-1, 1] { a = rectangle(0, 1)  b = ramp(-1, 0) }\n"
                       "output y in [0, 1] default 0 { z = triangle(0, 0.5, 1) }\n"
                       "block k { rule: if x is a then y is z\n rule: if x is b then y is z }")
    kernel = compile_ruleset(rs, dtype="float64")
    xs = np.array([[-5e-324], [-1e-310], [5e-324], [0.0]])
    _, y, trace = kernel.step_traced(kernel.init_state(len(xs)), xs)
    y = kernel.named(y)
    for row, (v,) in enumerate(xs):
        _, want, want_trace = ref.evaluate(rs, {"x": float(v)})
        assert float(np.asarray(y["y"])[row]) == pytest.approx(want["y"], abs=1e-12)
        np.testing.assert_array_equal(np.asarray(trace.rules)[row], want_trace["rules"])
