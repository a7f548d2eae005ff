"""`membership("...")` terms: a membership function written as a formula of x, its
variable's value, clamped to [0, 1] (NaN read as 0), on inputs and on Mamdani outputs (the
resolution grid). Hand values in the kernel, the reference and the checker; the kernel
against the reference on drawn formulas and on a compiled ruleset; the checker's positioned
errors and its range warning; FLL in and out, FIS and FCL refusing by name; fuzzylite's
terms/function example against pyfuzzylite where it is installed."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from digfuzz.compiler import compile_ruleset
from digfuzz.compiler import reference as ref
from digfuzz.compiler import reference_math as rm
from digfuzz.compiler.formula_keys import formula_key
from digfuzz.compiler.membership import SHAPE_FUNCTIONS
from digfuzz.dsl import check, format_ruleset, parse, parse_checked
from digfuzz.dsl.formula import FUNCTIONS
from digfuzz.dsl.formula_values import membership_degree
from digfuzz.interchange import export_ruleset, import_text
from digfuzz.interchange.common import InterchangeError
from tests.profile import examples

HAND = [  # (formula, x, degree): the value, clamped; NaN reads 0
    ("x", 0.25, 0.25), ("2 * x", 0.75, 1.0), ("x - 1", 0.5, 0.0), ("0 / 0", 0.3, 0.0),
    ("1 / 0", 0.3, 1.0), ("lt(x, 0.333) * x / 0.333 + eq(x, 0.333)", 0.333, 1.0),
    ("lt(x, 0.333) * x / 0.333 + eq(x, 0.333)", 0.1665, 0.5),
    ("gt(x, 0.5) + le(x, 0.2) * 0.5", 0.1, 0.5), ("exp(-(x - 0.3)^2 / 0.02)", 0.3, 1.0),
    ("sqrt(x)", -1.0, 0.0),
]


def kernel_degrees(formula, xs, origin=0.0):
    fn = SHAPE_FUNCTIONS[formula_key(formula)]
    p = jnp.full((1, 1), 0.0 - origin, jnp.float64)  # the position parameter, shifted
    return np.asarray(fn(jnp.asarray(xs, jnp.float64) - origin, p))


@pytest.mark.parametrize(("formula", "x", "mu"), HAND)
def test_hand_values(formula, x, mu):
    assert membership_degree(formula, x) == pytest.approx(mu, abs=1e-15)
    assert rm.membership(formula_key(formula), (0.0,), x) == pytest.approx(mu, abs=1e-15)
    assert float(kernel_degrees(formula, [x])[0]) == pytest.approx(mu, abs=1e-15)


def test_local_coordinates_still_read_the_absolute_value():
    xs = np.array([2.1, 2.5, 2.9])
    np.testing.assert_allclose(kernel_degrees("(x - 2) * 2", xs, origin=2.0),
                               [0.2, 1.0, 1.0], atol=1e-12)


LEAVES = st.just("x") | st.sampled_from(("0.5", "2", "0.25", "3"))


def formulas():
    def extend(inner):
        binary = st.tuples(inner, st.sampled_from("+-*/"), inner).map(
            lambda t: f"({t[0]} {t[1]} {t[2]})")
        call = st.sampled_from(("min", "max", "abs", "exp", "lt", "gt", "le", "ge", "sqrt")
                               ).flatmap(lambda f: st.lists(
                                   inner, min_size=FUNCTIONS[f], max_size=FUNCTIONS[f]).map(
                                   lambda a: f"{f}({', '.join(a)})"))
        return binary | call
    return st.recursive(LEAVES, extend, max_leaves=5)


ROWS = 16


@settings(max_examples=examples(15), deadline=None)
@given(formulas(), st.lists(st.floats(-2, 2, allow_subnormal=False), min_size=ROWS,
                            max_size=ROWS))
def test_kernel_and_reference_degrees_agree_and_lie_in_0_1(formula, xs):
    key = formula_key(formula)
    fn = SHAPE_FUNCTIONS[key]
    k = np.asarray(jax.jit(lambda v: fn(v, jnp.zeros((1,), v.dtype)))(
        jnp.asarray(xs, jnp.float64)))  # one length: one compile per formula
    assert ((k >= 0) & (k <= 1)).all()
    for i, x in enumerate(xs):
        r = rm.membership(key, (0.0,), x)
        # a comparison of a value two libms round apart may flip: a hair to either side counts
        sides = [r] + [rm.membership(key, (0.0,), x * s) for s in (1 - 1e-12, 1 + 1e-12)]
        assert any(abs(float(k[i]) - v) <= 1e-9 for v in sides), (formula, x, k[i], r)
        assert r == membership_degree(formula, x)


RULESET = """ruleset m
operators { resolution = 150 }
input x in [0, 1] {
  tri = membership("lt(x, 0.5) * 2 * x + ge(x, 0.5) * (2 - 2 * x)")
  high = membership("1.5 * x - 0.25")
  low = triangle(0, 0, 0.6)
}
output y in [-1, 1] default 0 {
  bump = membership("exp(-(x - 0.3)^2 / 0.02)")
  right = membership("gt(x, 0.2) * (x - 0.2) / 0.8")
  flat = triangle(-1, -1, 0)
}
output w in [2, 3] default 2 defuzzifier bisector {
  ramp = membership("(x - 2) * 2")
  top = triangle(2, 3, 3)
}
block k {
  rule: if x is tri then y is bump and w is top
  rule: if x is high then y is right and w is ramp
  rule: if x is low then y is flat
}
"""


@pytest.fixture(scope="module")
def compiled():
    rs = parse_checked(RULESET)
    return rs, compile_ruleset(rs, dtype="float64")


def test_membership_outputs_are_on_the_grid(compiled):
    assert [o.kind for o in compiled[1].static.outputs] == ["grid", "grid"]


# Inputs within 1e-290 of 0 (but not 0) are left out: tri's strength 2x then makes grid
# areas 2x * (1 / 150) below float64's smallest normal, which the kernel flushes to 0 and the
# reference keeps (semantics.md §1.2). At 1e-290 they are 1e-292, far above 2.2e-308.
NOT_NEAR_ZERO = st.floats(-0.2, 1.2, allow_subnormal=False).filter(lambda v: v == 0 or abs(v) >= 1e-290)


@settings(max_examples=examples(6), deadline=None)
@given(st.lists(NOT_NEAR_ZERO, min_size=8, max_size=8))
def test_ruleset_kernel_matches_reference(compiled, xs):
    rs, kernel = compiled
    x = np.asarray(xs, np.float64)[:, None]
    _, y, _ = kernel.step_traced(kernel.init_state(len(x)), x)
    y = kernel.named(y)
    for row, v in enumerate(xs):
        _, out, _ = ref.evaluate(rs, {"x": v})
        for name in ("y", "w"):
            assert float(np.asarray(y[name])[row]) == pytest.approx(out[name], abs=1e-9), (name, v)


@pytest.mark.parametrize(("x", "want"), [
    (0.25, [0.5, 0.125, 1 - 0.25 / 0.6]),  # high: 1.5 * 0.25 - 0.25
    (0.1, [0.2, 0.0, 1 - 0.1 / 0.6]),  # high: -0.1, clamped to 0
    (0.9, [0.2, 1.0, 0.0]),  # high: 1.1, clamped to 1
])
def test_rule_degrees_by_hand(compiled, x, want):
    rs = compiled[0]
    assert ref.evaluate(rs, {"x": x})[2]["rules"] == pytest.approx(want, abs=1e-12)


def diagnostics(text):
    return [(d.code, d.severity, d.span.line, d.span.col) for d in check(parse(text, "t.fz"))
            if d.code in ("bad-formula", "membership-range", "sugeno-on-input", "wrong-arity")]


def test_a_membership_formula_reading_another_name_is_an_error_at_the_name():
    text = ('ruleset r\ninput x in [0, 1] { a = membership("x + y * 0.5") }\n'
            'output y in [0, 1] default 0 { p = triangle(0, 1, 1) }\n'
            'block b { rule: if x is a then y is p }\n')
    assert diagnostics(text) == [("bad-formula", "error", 2, 41)]
    (d,) = [d for d in check(parse(text, "t.fz")) if d.code == "bad-formula"]
    assert "reads only x" in d.message and "not 'y'" in d.message


def test_a_formula_leaving_0_1_draws_a_warning_and_function_on_an_input_a_hint():
    text = ('ruleset r\ninput x in [0, 2] { a = membership("x")  b = function("x") }\n'
            'output y in [0, 1] default 0 { p = triangle(0, 1, 1) }\n'
            'block b { rule: if x is a then y is p }\n')
    assert sorted(diagnostics(text)) == [("membership-range", "warning", 2, 21),
                                         ("sugeno-on-input", "error", 2, 42)]
    hint = next(d.hint for d in check(parse(text, "t.fz")) if d.code == "sugeno-on-input")
    assert 'membership("...")' in hint


def test_membership_takes_a_formula_string():
    text = ('ruleset r\ninput x in [0, 1] { a = membership(0.5) }\n'
            'output y in [0, 1] default 0 { p = triangle(0, 1, 1) }\n'
            'block b { rule: if x is a then y is p }\n')
    assert diagnostics(text) == [("wrong-arity", "error", 2, 21)]


def test_the_text_formats_back_to_itself(compiled):
    rs = compiled[0]
    assert parse_checked(format_ruleset(rs)) == parse_checked(format_ruleset(
        parse_checked(format_ruleset(rs))))


def test_fll_writes_and_reads_membership_terms_back(compiled):
    rs = compiled[0]
    text = export_ruleset(rs, "fll")
    assert '  term: bump Function exp(-(x - 0.3)^2 / 0.02)' in text
    back = import_text(text, "m.fll", "fll").ruleset
    shapes = {(v.name, t.name): t.shape for v in back.inputs + back.outputs for t in v.terms}
    assert shapes[("x", "tri")] == shapes[("y", "bump")] == "membership"
    for v in (0.1, 0.45, 0.8):
        assert ref.evaluate(back, {"x": v})[1] == ref.evaluate(rs, {"x": v})[1]


@pytest.mark.parametrize("fmt", ["fis", "fcl"])
def test_fis_and_fcl_refuse_membership_terms_by_name(fmt):
    rs = parse_checked('ruleset r\ninput x in [0, 1] { a = triangle(0, 0, 1) }\n'
                       'output y in [0, 1] default 0.5 { p = membership("x * x") }\n'
                       'block b { rule: if x is a then y is p }\n')
    with pytest.raises(InterchangeError) as e:
        export_ruleset(rs, fmt)
    messages = " ".join(d.message for d in e.value.diagnostics)
    assert f"{fmt.upper()} has no membership shape" in messages


def test_fuzzylites_function_example_matches_pyfuzzylite():
    fl = pytest.importorskip("fuzzylite")
    from pathlib import Path

    path = Path(fl.__file__).parent / "examples" / "terms" / "function.fll"
    text = path.read_text()
    rs = import_text(text, "function.fll", "fll").ruleset
    engine = fl.FllImporter().from_string(text)
    xs = np.linspace(0, 1, 41)
    engine.input_variables[0].value = xs
    engine.process()
    want = np.asarray(engine.output_variables[0].value)
    kernel = compile_ruleset(rs, dtype="float64")
    _, y, _ = kernel.step_traced(kernel.init_state(len(xs)), xs[:, None])
    y = kernel.named(y)
    got = np.asarray(y["steer"])
    both = ~np.isnan(want)
    assert np.array_equal(np.isnan(got), ~both)
    np.testing.assert_allclose(got[both], want[both], atol=1e-8)
    assert math.isfinite(float(np.max(got[both])))
