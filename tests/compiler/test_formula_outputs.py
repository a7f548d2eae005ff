"""A function term's formula that reads outputs declared before its own (docs/language.md,
"Function terms"; semantics.md §5.2): the checker's positioned refusal of itself and of a
later output, and the kernel against the reference over ticks with state carried, where the
read outputs are Mamdani, Sugeno, held and NaN by default."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from digfuzz.compiler import compile_ruleset
from digfuzz.compiler import reference as ref
from digfuzz.dsl import parse_checked
from digfuzz.errors import DslError
from tests.profile import examples

RULESET = """ruleset chain
input a in [-2, 3] { lo = left_shoulder(-2, 1)  hi = right_shoulder(0, 3) }
input b in [0, 4] { mid = triangle(0, 2, 4) }
output m in [0, 10] default 5 { low = triangle(0, 2, 5)  high = triangle(5, 8, 10) }
output h in [-5, 5] default hold { c = constant(3)  d = linear(1, 2, -1) }
output n in [-50, 50] default nan { s = function("h * a - m / (1 + b)") }
output w in [-100, 100] default 0 defuzzifier weighted_sum {
  u = function("fabs(n - h) + m")  k = constant(-1)
}
block k {
  rule: if a is lo then m is low and h is c
  rule: if b is mid then m is high and h is d and w is k
  rule: if a is hi then n is s and w is u
}
"""
NAMES = ("m", "h", "n", "w")


@pytest.fixture(scope="module")
def ruleset_and_kernel():
    rs = parse_checked(RULESET)
    return rs, compile_ruleset(rs, dtype="float64")


def same(got: float, want: float) -> bool:
    if math.isnan(got) or math.isnan(want):
        return math.isnan(got) and math.isnan(want)
    return got == pytest.approx(want, abs=1e-9, rel=1e-9)


# Inputs on a 1/64 grid: no degree is subnormal (XLA on CPU reads those as 0, the reference
# does not), and rows land on the terms' corners and outside the universes.
GRID = 64
TICK = st.tuples(st.integers(-3 * GRID, 4 * GRID), st.integers(-GRID, 5 * GRID)).map(
    lambda t: (t[0] / GRID, t[1] / GRID))


@settings(max_examples=examples(10), deadline=None)
@given(st.lists(st.lists(TICK, min_size=3, max_size=3), min_size=4, max_size=4))
def test_kernel_and_reference_agree_over_ticks(ruleset_and_kernel, ticks):
    """Each tick a batch of 3 rows, the state carried: `h` holds where no rule fires, and the
    formulas of `n` and `w` read this tick's `m`, `h` (held or not) and `n`."""
    rs, kernel = ruleset_and_kernel
    state = kernel.init_state(3)
    ref_states = [None] * 3
    for rows in ticks:
        state, y, _ = kernel.step_traced(state, np.asarray(rows, np.float64))
        y = kernel.named(y)
        for i, (a, b) in enumerate(rows):
            ref_states[i], out, _ = ref.evaluate(rs, {"a": a, "b": b}, ref_states[i])
            for name in NAMES:
                got = float(np.asarray(y[name])[i])
                assert same(got, out[name]), (name, a, b, got, out[name])


def test_a_formula_reads_this_ticks_value_of_an_earlier_output(ruleset_and_kernel):
    """At a = 3, b = 0 only `a is hi` fires: h holds its previous value (3 after the first
    tick, where a is lo), m falls to its default 5, n = h * a - m / (1 + b)."""
    _, kernel = ruleset_and_kernel
    state = kernel.init_state(1)
    state, _, _ = kernel.step_traced(state, np.asarray([[-2.0, 0.0]]))
    _, y, _ = kernel.step_traced(state, np.asarray([[3.0, 0.0]]))
    y = kernel.named(y)
    assert float(np.asarray(y["h"])[0]) == 3.0
    assert float(np.asarray(y["m"])[0]) == 5.0
    assert float(np.asarray(y["n"])[0]) == pytest.approx(3.0 * 3.0 - 5.0)
    assert float(np.asarray(y["w"])[0]) == pytest.approx(abs(4.0 - 3.0) + 5.0)


def test_a_nan_output_read_by_a_formula_makes_the_reading_output_nan(ruleset_and_kernel):
    """a = -2: `a is hi` is 0, so n has no value (default nan); at b = 2 k fires for w and
    u, which reads n, has weight 0: 0 * NaN is NaN, so w is NaN on both sides, not k's -1."""
    rs, kernel = ruleset_and_kernel
    _, y, _ = kernel.step_traced(kernel.init_state(1), np.asarray([[-2.0, 2.0]]))
    y = kernel.named(y)
    _, out, _ = ref.evaluate(rs, {"a": -2.0, "b": 2.0})
    assert math.isnan(float(np.asarray(y["n"])[0])) and math.isnan(out["n"])
    assert math.isnan(float(np.asarray(y["w"])[0])) and math.isnan(out["w"])


INPUTS, EARLIER = ("a", "b"), ("y0", "y1")
LEAF = st.sampled_from(INPUTS + EARLIER) | st.sampled_from(("0.5", "2", "3"))
FORMULA = st.recursive(LEAF, lambda inner: st.tuples(inner, st.sampled_from("+-*/"), inner).map(
    lambda t: f"({t[0]} {t[1]} {t[2]})") | inner.map(lambda t: f"fabs({t})"), max_leaves=5)
VALUES = st.lists(st.integers(-3 * GRID, 3 * GRID).map(lambda k: k / GRID), min_size=4,
                  max_size=4)


@settings(max_examples=examples(10), deadline=None)
@given(FORMULA, st.lists(VALUES, min_size=4, max_size=4))
def test_drawn_formulas_of_inputs_and_earlier_outputs_evaluate_alike(text, rows):
    """The kernel's ["out", j] nodes read the j-th earlier output's column, the reference
    the output by name; the two agree on every drawn formula and row (NaN with NaN)."""
    import jax
    import jax.numpy as jnp

    from digfuzz.compiler.formula_ops import eval_formula
    from digfuzz.compiler.lower import encode_formula
    from digfuzz.compiler.reference_formula import evaluate_node
    from digfuzz.dsl.formula import parse_formula

    node = parse_formula(text)
    encoded = encode_formula(node, {n: i for i, n in enumerate(INPUTS)},
                             {n: j for j, n in enumerate(EARLIER)})
    table = np.asarray(rows, np.float64)
    x, outs = jnp.asarray(table[:, :2]), tuple(jnp.asarray(table[:, k]) for k in (2, 3))
    got = np.asarray(jax.jit(lambda v, o: eval_formula(encoded, v, o))(x, outs))
    for i, row in enumerate(rows):
        want = evaluate_node(node, dict(zip(INPUTS + EARLIER, row)))
        assert same(float(got[i]), want), (text, row, float(got[i]), want)


def refusal(text: str):
    with pytest.raises(DslError) as info:
        parse_checked(text)
    return [d for d in info.value.diagnostics if d.code == "bad-formula"]


TWO = """ruleset r
input a in [0, 1] { lo = triangle(0, 0, 1) }
output z in [-5, 5] default nan { s = function("FORMULA") }
output y in [-5, 5] default 0 { c = constant(1) }
block k { rule: if a is lo then y is c and z is s }
"""
FORMULA_COL = TWO.splitlines()[2].index('"') + 2  # 1-based column of the formula's first char


@pytest.mark.parametrize("formula, offset, words", [
    ("a + y", 4, ("the formula of output 'z' reads the output 'y', declared after 'z'",)),
    ("2 * z", 4, ("the formula of output 'z' reads 'z' itself",)),
])
def test_reading_itself_or_a_later_output_is_refused_at_the_name(formula, offset, words):
    [d] = refusal(TWO.replace("FORMULA", formula))
    assert d.span.line == 3 and d.span.col == FORMULA_COL + offset
    for w in words:
        assert w in d.message
    assert "declared before" in d.hint


def test_the_same_formula_reads_the_output_once_it_is_declared_first():
    text = TWO.replace("FORMULA", "a + y")
    lines = text.splitlines()
    lines[2], lines[3] = lines[3], lines[2]  # y before z
    rs = parse_checked("\n".join(lines) + "\n")
    _, out, _ = ref.evaluate(rs, {"a": 0.25})
    assert out["z"] == pytest.approx(0.25 + 1.0)


def test_the_standalone_module_reads_earlier_outputs_like_the_kernel(ruleset_and_kernel,
                                                                     tmp_path):
    import importlib.util

    from digfuzz.compiler.lower import lower
    from digfuzz.compiler.module import write_module

    rs, kernel = ruleset_and_kernel
    path = write_module(lower(rs), tmp_path / "chain.py", dtype="float64")
    spec = importlib.util.spec_from_file_location("chain", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    x = np.asarray([[3.0, 0.0], [-1.0, 2.0], [0.5, 1.0], [2.0, 3.5]])
    got, want = module.evaluate(x), kernel(x)
    for name in NAMES:
        np.testing.assert_array_equal(np.asarray(got[name]), np.asarray(want[name]))
