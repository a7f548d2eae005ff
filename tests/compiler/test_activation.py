"""Activation methods per block (semantics.md §4.1, fuzzylite's): the language round trip,
the checker's refusals, hand cases for each method, the kernel's per-block selection against
the reference's (hypothesis, ties and zeros included), and a compiled ruleset against the
reference."""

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
from digfuzz.compiler.kernel_core import triggered_in_block
from digfuzz.dsl import ast, check, format_ruleset, parse, parse_checked
from digfuzz.dsl.vocabulary import ACTIVATION_COMPARISONS
from tests.profile import examples

EPS = 2.0 ** -52
TINY = float(np.finfo(np.float64).tiny)


def act(method, **fields):
    return ast.Activation(method, **fields)


def chosen(a, degrees):
    return ref._triggered(a, dict(enumerate(degrees)))


# --- hand cases: which rules each method triggers -----------------------------------------

D = [0.0, 0.6, 0.3, 0.6, 0.1, 0.8]


@pytest.mark.parametrize("a, want", [
    (act("first"), {1: 0.6}),  # n 1, above 0: the first rule with a positive strength
    (act("first", count=2, above=0.35), {1: 0.6, 3: 0.6}),
    (act("last"), {5: 0.8}),
    (act("last", count=3, above=0.2), {5: 0.8, 3: 0.6, 2: 0.3}),
    (act("highest"), {5: 0.8}),
    (act("highest", count=2), {5: 0.8, 1: 0.6}),  # a tie: the earlier rule
    (act("highest", count=9), {1: 0.6, 2: 0.3, 3: 0.6, 4: 0.1, 5: 0.8}),  # never degree 0
    (act("lowest", count=2), {4: 0.1, 2: 0.3}),  # 0 is not the lowest: it never triggers
    (act("threshold"), {1: 0.6, 2: 0.3, 3: 0.6, 4: 0.1, 5: 0.8}),  # default > 0
    (act("threshold", comparison="<=", value=0.3), {0: 0.0, 2: 0.3, 4: 0.1}),  # 0 triggers
    (act("threshold", comparison="==", value=0.6), {1: 0.6, 3: 0.6}),
    (act("threshold", comparison="!=", value=0.6), {0: 0.0, 2: 0.3, 4: 0.1, 5: 0.8}),
])
def test_each_method_triggers_the_rules_fuzzylite_does(a, want):
    assert chosen(a, D) == pytest.approx(want)


def test_proportional_divides_by_the_sum_of_positive_strengths():
    got = chosen(act("proportional"), D)
    assert set(got) == {1, 2, 3, 4, 5}
    assert got[5] == pytest.approx(0.8 / 2.4) and math.fsum(got.values()) == pytest.approx(1.0)
    assert chosen(act("proportional"), [0.0, 0.0]) == {}


# --- kernel against reference, one block ----------------------------------------------------

RULES, BATCH = 5, 8  # one block shape, so each method compiles once
METHODS = st.one_of(
    st.builds(lambda m, n, t: act(m, count=n, above=t), st.sampled_from(["first", "last"]),
              st.integers(1, RULES + 1), st.sampled_from([0.0, 0.25, 0.5, 1.0])),
    st.builds(lambda m, n: act(m, count=n), st.sampled_from(["highest", "lowest"]),
              st.integers(1, RULES + 1)),
    st.just(act("proportional")),
    st.builds(lambda c, v: act("threshold", comparison=c, value=v),
              st.sampled_from(ACTIVATION_COMPARISONS), st.sampled_from([0.0, 0.25, 0.5, 1.0])),
)
# XLA on CPU flushes subnormal numbers to 0: a strength below 2^-1022 is none in the kernel
DEGREE = st.one_of(st.sampled_from([0.0, 0.25, 0.5, 1.0]), st.floats(0, 1, allow_subnormal=False))

block_step = jax.jit(triggered_in_block, static_argnums=(0, 2, 4))


def kernel_block(a, rows):
    """The kernel's selection on rows (N, B) of degrees: (strengths, triggered), (N, B); the
    batch is padded to BATCH rows of zeros, which no other row may notice."""
    d = np.zeros((RULES, BATCH))
    d[:, :len(rows)] = np.asarray(rows, dtype=np.float64).T
    thr = a.value if a.method == "threshold" else a.above
    s, on = block_step(a.method, jnp.asarray(d), a.count or 1, jnp.float64(thr or 0.0),
                       a.comparison or ">")
    return np.asarray(s).T, np.asarray(on).T


@settings(max_examples=examples(80), deadline=None)
@given(METHODS, st.lists(st.lists(DEGREE, min_size=RULES, max_size=RULES), min_size=1,
                         max_size=BATCH))
def test_the_kernel_triggers_what_the_reference_does(a, rows):
    s, on = kernel_block(a, rows)
    for k, row in enumerate(rows):  # each row on its own, whatever else is in the batch
        want = chosen(a, row)
        assert set(np.flatnonzero(on[k])) == set(want)
        for i, v in want.items():
            # selection is exact; proportional divides by a sum of B terms: B ulps of the
            # result, and a result below the smallest normal float flushes to 0 (XLA on CPU)
            assert abs(s[k, i] - v) <= len(row) * EPS * v + TINY
        assert np.all(s[k][~on[k]] == 0)


# --- the language -------------------------------------------------------------------------

TEXT = """ruleset a
input x in [0, 1] { lo = triangle(0, 0, 1)  mid = triangle(0, 0.5, 1)  hi = triangle(0, 1, 1) }
output s in [0, 10] default nan { a = constant(2)  b = constant(5)  c = constant(8) }
output m in [0, 1] default 0 { l = triangle(0, 0, 0.6)  r = triangle(0.4, 1, 1) }
block top activation highest 2 {
  rule: if x is lo then s is a and m is l
  rule: if x is mid then s is b
  rule: if x is hi then s is c and m is r
}
block pro activation proportional {
  rule: if x is lo then m is l
  rule: if x is very hi then m is r
}
block few activation last 1 above 0.2 {
  rule: if x is mid then s is b
  rule: if x is hi then s is very c
}
block cut activation threshold <= 0.5 {
  rule: if x is lo then m is not r
}
"""


def test_the_formatter_writes_the_clause_back():
    rs = parse(TEXT)
    assert [b.activation.method for b in rs.blocks] == ["highest", "proportional", "last",
                                                       "threshold"]
    text = format_ruleset(rs)
    assert "block few activation last 1 above 0.2 {" in text
    assert "block cut activation threshold <= 0.5 {" in text
    assert parse(text) == rs
    assert not [d for d in check(rs) if d.severity == "error"]


def errors(text):
    return [(d.code, d.span.line) for d in check(parse(text)) if d.severity == "error"]


HEAD = """ruleset e
input x in [0, 1] { lo = triangle(0, 0, 1) }
output y in [0, 1] default 0 { a = triangle(0, 0, 1) }
fact f
"""


@pytest.mark.parametrize("header, code", [
    ("activation higest 2", "unknown-activation"),
    ("activation highest 0", "bad-activation"),
    ("activation highest 1.5", "bad-activation"),
    ("activation proportional 2", "bad-activation"),
    ("activation highest 1 above 0.5", "bad-activation"),
    ("activation first 1 above 1.5", "bad-activation"),
    ("activation first > 0.5", "bad-activation"),
])
def test_bad_values_are_errors_at_the_clause(header, code):
    text = HEAD + f"block b {header} {{\n  rule: if x is lo then y is a\n}}\nblock g {{\n" \
        "  rule: if f then y is a\n  rule: if x is lo then f\n}\n"
    assert errors(text) == [(code, 5)]


def test_facts_events_and_counted_rules_need_the_general_activation():
    text = HEAD + """counter n counts rule 1
block b activation first {
  rule 1: if x is lo then y is a
  rule 2: if x is lo then f
}
block g {
  rule: if f then y is a
}
"""
    assert sorted(errors(text)) == [("activation-runtime", 5), ("activation-runtime", 8)]


# --- a compiled ruleset ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def activated():
    rs = parse_checked(TEXT)
    return rs, compile_ruleset(rs, dtype="float64")


@settings(max_examples=examples(15), deadline=None)
@given(st.lists(st.one_of(st.floats(-0.2, 1.2, allow_nan=False),
                          st.sampled_from([0.0, 0.25, 0.5, 0.75, 1.0])), min_size=6, max_size=6))
def test_a_compiled_ruleset_matches_the_reference(activated, xs):
    rs, kernel = activated
    _, y, trace = kernel.step_traced(kernel.init_state(len(xs)), np.asarray(xs)[:, None])
    y = kernel.named(y)
    for i, v in enumerate(xs):
        _, out, r_trace = ref.evaluate(rs, {"x": v})
        assert np.asarray(trace.rules)[i] == pytest.approx(r_trace["rules"], abs=1e-12)
        for name, want in out.items():
            got = float(np.asarray(y[name])[i])
            assert (math.isnan(got) and math.isnan(want)) or got == pytest.approx(want, abs=1e-9)


def test_only_the_triggered_rules_conclude(activated):
    rs, _ = activated
    # x = 0.25: lo 0.75, mid 0.5, hi 0.25; `highest 2` drops rule 3 (s is c)
    _, out, trace = ref.evaluate(rs, {"x": 0.25})
    assert trace["rules"][:3] == pytest.approx([0.75, 0.5, 0.0])
    # `last 1 above 0.2`: very hi is not a conclusion hedge, hi (0.25) is the last above 0.2
    assert trace["rules"][5:7] == pytest.approx([0.0, 0.25])
    w = {2: 0.75, 5: 0.5, 8: 0.25 ** 2}  # s: a from top, b from top, very c from few
    assert out["s"] == pytest.approx(sum(k * v for k, v in w.items()) / sum(w.values()))


def test_explain_shows_the_methods_and_hedged_rows():
    from digfuzz.compiler.inspect import ir_text

    text = ir_text(parse_checked(TEXT))
    assert "activation highest of rules [0, 1, 2]: count 2" in text
    assert "activation threshold of rules [7]: count 1, threshold 0.5 (<=)" in text
    assert "conclusion row 8 = very r6" in text and "conclusion row 9 = not r7" in text
