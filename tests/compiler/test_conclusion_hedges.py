"""Hedges on conclusions (semantics.md §5): `then y is very z` concludes z at very(α), α the
rule's strength after its weight; language round trip, checker, kernel and reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from digfuzz.compiler import compile_ruleset
from digfuzz.compiler import reference as ref
from digfuzz.dsl import check, format_ruleset, parse, parse_checked
from tests.profile import examples

TEXT = """ruleset h
input x in [0, 1] { lo = triangle(0, 0, 1)  hi = triangle(0, 1, 1) }
output s in [0, 10] default 5 { a = constant(2)  b = constant(8) }
output m in [0, 1] default nan { l = triangle(0, 0, 0.6)  r = triangle(0.4, 1, 1) }
output g in [0, 1] default 0 { l = gaussian(0.2, 0.2)  r = gaussian(0.8, 0.2) }
block k {
  rule: if x is lo then s is very a and m is somewhat l and g is seldom l with 0.8
  rule: if x is hi then s is b and m is not extremely r and g is very very r
}
"""


@pytest.fixture(scope="module")
def hedged():
    rs = parse_checked(TEXT)
    return rs, compile_ruleset(rs, dtype="float64")


def test_the_formatter_writes_the_hedges_back():
    rs = parse(TEXT)
    assert rs.rules[0].conclusions[0].hedges == ("very",)
    assert rs.rules[1].conclusions[1].hedges == ("not", "extremely")
    text = format_ruleset(rs)
    assert "m is not extremely r" in text and "g is very very r" in text
    assert parse(text) == rs


def test_a_sugeno_weight_is_the_hedged_strength(hedged):
    rs, kernel = hedged
    x = 0.3  # lo 0.7, hi 0.3; rule 1 has weight 0.8
    w_a, w_b = (0.8 * 0.7) ** 2, 0.3
    want = (2 * w_a + 8 * w_b) / (w_a + w_b)
    _, out, _ = ref.evaluate(rs, {"x": x})
    assert out["s"] == pytest.approx(want, abs=1e-12)
    _, y, _ = kernel.step_traced(kernel.init_state(1), np.asarray([[x]]))
    y = kernel.named(y)
    assert float(np.asarray(y["s"])[0]) == pytest.approx(want, abs=1e-12)


def test_not_on_a_conclusion_fires_where_the_rule_does_not(hedged):
    rs, kernel = hedged
    # x = 0: hi is 0, so `m is not extremely r` concludes r at 1 while rule 1 clips l at 1
    _, out, trace = ref.evaluate(rs, {"x": 0.0})
    assert trace["rules"][1] == 0.0 and trace["status"][1] == 0
    assert 0.0 < out["m"] < 1.0


@settings(max_examples=examples(15), deadline=None)
@given(st.lists(st.floats(-0.2, 1.2, allow_nan=False), min_size=6, max_size=6))
def test_kernel_matches_the_reference(hedged, xs):
    rs, kernel = hedged
    _, y, trace = kernel.step_traced(kernel.init_state(len(xs)), np.asarray(xs)[:, None])
    y = kernel.named(y)
    for i, v in enumerate(xs):
        _, out, _ = ref.evaluate(rs, {"x": v})
        for name, want in out.items():
            got = float(np.asarray(y[name])[i])
            assert (math.isnan(got) and math.isnan(want)) or got == pytest.approx(want, abs=1e-9)


def test_a_hedge_on_a_fact_conclusion_is_refused_at_its_place():
    text = """ruleset f
input x in [0, 1] { lo = triangle(0, 0, 1) }
fact near
output y in [0, 1] default 0 { a = triangle(0, 0, 1) }
block k {
  rule: if x is lo then near is very a
  rule: if near then y is a
}
"""
    diags = [d for d in check(parse(text)) if d.severity == "error"]
    assert [d.code for d in diags] == ["term-on-fact"]
    assert "hedge" in diags[0].message and diags[0].span.line == 6


UNBOUNDED = """ruleset u
operators { and = product  or = unbounded_sum }
input x in [0, 1] { t = triangle(0, 0.5, 1) }
output y in [0, 1] default 0.5 { a = constant(0)  b = constant(1) }
output w in [0, 1] default 0.5 { a = constant(0)  b = constant(1) }
block k {
  rule: if (x is any or x is any) and x is any then y is seldom a and w is somewhat not a
  rule: if x is t then y is b and w is b
}
"""


@pytest.mark.parametrize("x, y, w", [(0.0, 0.0, 0.5), (0.25, 1 / 3, 1.0), (0.5, 0.5, 1.0)])
def test_a_hedge_reads_a_strength_above_one_as_one_in_kernel_and_reference(x, y, w):
    # or = unbounded_sum gives rule 1 the strength 2: seldom(2) has no real value (fuzzylite:
    # NaN), so a hedge reads its degree clipped to [0, 1] (semantics.md §3): seldom 1 = 1 on
    # y's a, somewhat(not 1) = 0 on w's a (at x = 0 nothing else fires: w's default); found by the
    # FLL round trip's property
    rs = parse_checked(UNBOUNDED)
    _, out, trace = ref.evaluate(rs, {"x": x})
    assert trace["rules"][0] == 2.0
    assert out == pytest.approx({"y": y, "w": w}, abs=1e-15)
    got = compile_ruleset(rs, dtype="float64")(np.array([[x]]))
    assert float(got["y"][0]) == pytest.approx(y, abs=1e-15)
    assert float(got["w"][0]) == pytest.approx(w, abs=1e-15)
