"""`function("...")` terms: the kernel's jax evaluation (formula_ops.py) against the
reference's plain-Python one on drawn formulas and inputs, and a compiled Sugeno ruleset
with formula terms, kernel against reference."""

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
from digfuzz.compiler.formula_ops import eval_formula
from digfuzz.compiler.lower import encode_formula
from digfuzz.compiler.reference_formula import evaluate_node
from digfuzz.dsl import parse_checked
from digfuzz.dsl.formula import FUNCTIONS, parse_formula
from tests.profile import examples

NAMES = ("a", "b")
ROWS = 16
# Functions whose value moves by at most a few ulps for a few ulps of input (the kernel and
# the reference may round differently inside libm); the rest are drawn too, on fewer inputs.
LEAVES = st.sampled_from(NAMES) | st.sampled_from(("0.5", "2", "3", "0.25", "10"))


def formulas():
    def extend(inner):
        binary = st.tuples(inner, st.sampled_from("+-*/"), inner).map(lambda t: f"({t[0]} {t[1]} {t[2]})")
        neg = inner.map(lambda t: f"-{t}")
        call = st.sampled_from(sorted(FUNCTIONS)).flatmap(lambda f: st.lists(
            inner, min_size=FUNCTIONS[f], max_size=FUNCTIONS[f]).map(lambda a: f"{f}({', '.join(a)})"))
        return binary | neg | call
    return st.recursive(LEAVES, extend, max_leaves=6)


def close(k: float, r: float) -> bool:
    if math.isnan(r) or math.isnan(k):
        return math.isnan(r) and math.isnan(k)
    if math.isinf(r) or math.isinf(k):
        return k == r or abs(k) > 1e300 or abs(r) > 1e300
    return abs(k - r) <= 1e-9 * max(1.0, abs(r))


# XLA on CPU reads subnormal numbers as 0 (0 / 5e-324 is nan there): none are drawn.
VALUE = st.floats(-3, 3, allow_subnormal=False)


@settings(max_examples=examples(30), deadline=None)
@given(formulas(), st.lists(st.tuples(VALUE, VALUE), min_size=ROWS, max_size=ROWS))
def test_kernel_and_reference_evaluate_formulas_alike(text, rows):
    node = parse_formula(text)
    x = np.asarray(rows, np.float64)
    encoded = encode_formula(node, {n: i for i, n in enumerate(NAMES)})
    k = np.asarray(jax.jit(lambda v: eval_formula(encoded, v))(jnp.asarray(x)))  # one compile
    for i, (a, b) in enumerate(rows):
        r = evaluate_node(node, {"a": a, "b": b})
        # A comparison (lt, eq, ...) or a step (floor, round) of a value two libms round
        # apart may flip: in a formula that has one, the reference a hair to either side counts.
        sides = [r] + ([evaluate_node(node, {"a": a * s, "b": b * s}) for s in (1 - 1e-12, 1 + 1e-12)]
                       if _discontinuous(text) else [])
        assert any(close(float(k[i]), v) for v in sides), (text, a, b, k[i], r)


def _discontinuous(text: str) -> bool:
    return any(f"{f}(" in text for f in ("floor", "ceil", "round", "fmod", "eq", "neq", "lt",
                                          "le", "gt", "ge", "tan"))


EDGES = [  # (formula, (a, b), value): IEEE 754 results, C's round
    ("1 / 0", (0, 0), math.inf), ("-1 / 0", (0, 0), -math.inf), ("0 / 0", (0, 0), math.nan),
    ("log(a)", (0, 0), -math.inf), ("sqrt(a)", (-1, 0), math.nan), ("round(a)", (-2.5, 0), -3.0),
    ("(-8) ^ (1 / 3)", (0, 0), math.nan), ("lt(a, b) + 2 * ge(a, b)", (1, 1), 2.0),
    ("fmod(a, 0)", (1, 0), math.nan), ("fabs(a - b)", (1, 3), 2.0),
]


def test_ieee_edge_values():
    nodes = [parse_formula(text) for text, _, _ in EDGES]
    encoded = [encode_formula(n, {"a": 0, "b": 1}) for n in nodes]
    rows = jnp.asarray([row for _, row, _ in EDGES], jnp.float64)

    @jax.jit
    def each(x):  # formula k on row k, all in one compile
        return jnp.stack([eval_formula(e, x[k:k + 1])[0] for k, e in enumerate(encoded)])

    kernel = np.asarray(each(rows))
    for (text, row, want), node, k in zip(EDGES, nodes, kernel):
        r = evaluate_node(node, dict(zip(NAMES, map(float, row))))
        for got in (float(k), r):
            assert (math.isnan(got) and math.isnan(want)) or got == want, (text, k, r)


RULESET = """ruleset f
input a in [-2, 3] { lo = left_shoulder(-2, 1)  hi = right_shoulder(0, 3) }
input b in [0, 4] { mid = triangle(0, 2, 4) }
output y in [-50, 50] default nan {
  s = function("sin(a) * b ^ 2 - fabs(a) / (1 + b)")
  g = function("max(a, b) * lt(a, 1) + exp(-a)")
  c = constant(3)
}
output w in [-50, 50] default 0 defuzzifier weighted_sum {
  s = function("a * b - 1")  c = linear(1, 2, -1)
}
block k {
  rule: if a is lo then y is s and w is s
  rule: if a is hi or b is mid then y is g
  rule: if b is mid then y is c and w is c
}
"""


@pytest.fixture(scope="module")
def ruleset_and_kernel():
    rs = parse_checked(RULESET)
    return rs, compile_ruleset(rs, dtype="float64")


@settings(max_examples=examples(10), deadline=None)
@given(st.lists(st.tuples(st.floats(-3, 4), st.floats(-1, 5)), min_size=8, max_size=8))
def test_a_ruleset_with_formula_terms_matches_the_reference(ruleset_and_kernel, rows):
    rs, kernel = ruleset_and_kernel
    _, y, _ = kernel.step_traced(kernel.init_state(len(rows)), np.asarray(rows, np.float64))
    y = kernel.named(y)
    for i, (a, b) in enumerate(rows):
        _, out, _ = ref.evaluate(rs, {"a": a, "b": b})
        for name in ("y", "w"):
            got, want = float(np.asarray(y[name])[i]), out[name]
            assert (math.isnan(got) and math.isnan(want)) or got == pytest.approx(want, abs=1e-9)
