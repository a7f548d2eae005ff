"""Counter hysteresis (semantics.md §6): a counted rule re-arms only below `rearm below R`,
and R = T (no rearm) is exactly the old rising-edge count. Reference and kernel alike."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from digfuzz.compiler import compile_ruleset
from digfuzz.compiler import reference as ref
from digfuzz.dsl import parse_checked
from tests.strategies import rows_to_array

# rule 1's strength is μ_L(x) = x on [0, 1] (a right shoulder), so x is the counted strength.
TEXT = """ruleset r
input x in [0, 1] { L = right_shoulder(0, 1) }
input z in [0, 1] { H = right_shoulder(0, 1) }
output y in [0, 1] default 0 { up = right_shoulder(0, 1) }
counter n counts rule 1 above 0.5{rearm} reset when z is H
block b {{
  rule 1: if x is L then y is up
  rule 2: if n >= 2 then y is up
}}
"""


def ruleset(rearm: str = ""):
    return parse_checked(TEXT.replace("{rearm}", rearm).replace("{{", "{").replace("}}", "}"))


def reference_counts(rs, xs, zs=None):
    state, counts = None, []
    for k, x in enumerate(xs):
        state, _, trace = ref.evaluate(rs, {"x": x, "z": 0.0 if zs is None else zs[k]}, state)
        counts.append(trace["counters"][0])
    return counts, state


def kernel_counts(rs, xs, zs=None, faulted=()):
    k = compile_ruleset(rs, "float64")
    state, counts = k.init_state(1), []
    for i, x in enumerate(xs):
        x = float("nan") if i in faulted else x
        rows = [{"x": x, "z": 0.0 if zs is None else zs[i]}]
        state, _, _ = k.step_traced(state, rows_to_array(rs, rows))
        counts.append(int(np.asarray(state.counts)[0, 0]))
    return counts, state


# noisy contact: the strength wobbles around T = 0.5 without going below 0.1, then leaves
NOISY = [0.0, 0.6, 0.4, 0.55, 0.3, 0.7, 0.2, 0.05, 0.6, 0.45, 0.52, 0.0, 0.9]


def test_rearm_counts_one_crossing_per_excursion_below_r():
    counts, state = reference_counts(ruleset(" rearm below 0.1"), NOISY)
    assert counts == [0, 1, 1, 1, 1, 1, 1, 1, 2, 2, 2, 2, 3]
    without, _ = reference_counts(ruleset(), NOISY)
    assert without == [0, 1, 1, 2, 2, 3, 3, 3, 4, 4, 5, 5, 6]  # one count per wobble
    assert state["counts"] == [3]


@pytest.mark.parametrize("rearm", ["", " rearm below 0.1", " rearm below 0", " rearm below 0.5"])
def test_kernel_matches_reference_over_a_tick_sequence(rearm):
    rs = ruleset(rearm)
    assert kernel_counts(rs, NOISY)[0] == reference_counts(rs, NOISY)[0]


def test_rearm_equal_to_threshold_is_the_rising_edge_count():
    """`rearm below T` and no rearm agree with `p < T <= α` tick by tick, state included."""
    rng = np.random.default_rng(7)
    xs = list(rng.choice([0.0, 0.3, 0.49, 0.5, 0.51, 0.8, 1.0], size=60))
    plain, explicit = ruleset(), ruleset(" rearm below 0.5")
    prev, expected = 0.0, []
    for x in xs:  # the pre-hysteresis definition, written out
        expected.append((expected[-1] if expected else 0) + int(prev < 0.5 <= x))
        prev = x
    for rs in (plain, explicit):
        counts, state = reference_counts(rs, xs)
        assert counts == expected and state["prev"] == [xs[-1]]
        k_counts, k_state = kernel_counts(rs, xs)
        assert k_counts == expected
        assert float(np.asarray(k_state.prev)[0, 0]) == xs[-1]


def test_rearm_zero_never_rearms_unless_the_rule_is_exactly_zero():
    xs = [0.6, 0.01, 0.7, 0.0, 0.7]
    assert reference_counts(ruleset(" rearm below 0.0"), xs)[0] == [1, 1, 1, 1, 1]
    assert kernel_counts(ruleset(" rearm below 0.0"), xs)[0] == [1, 1, 1, 1, 1]


def test_reset_zeroes_the_count_but_keeps_the_armed_flag():
    xs, zs = [0.6, 0.6, 0.3, 0.05, 0.8], [0, 0.9, 0, 0, 0]
    rs = ruleset(" rearm below 0.1")
    assert reference_counts(rs, xs, zs)[0] == [1, 0, 0, 0, 1]
    assert kernel_counts(rs, xs, zs)[0] == [1, 0, 0, 0, 1]


def test_a_faulted_row_leaves_the_armed_flag_unchanged():
    xs = [0.6, 0.05, 0.8]  # the 0.05 (which would re-arm) is replaced by a NaN row
    counts, _ = kernel_counts(ruleset(" rearm below 0.1"), xs, faulted={1})
    assert counts == [1, 1, 1]
    state, out = None, []
    for x in [0.6, float("nan"), 0.8]:
        state, _, trace = ref.evaluate(ruleset(" rearm below 0.1"), {"x": x, "z": 0.0}, state)
        out.append(trace["counters"][0])
    assert out == [1, 1, 1]


def test_rearm_survives_lowering_as_a_parameter():
    from digfuzz.compiler import lower

    ir = lower(ruleset(" rearm below 0.1"))
    assert ir.params.counter_rearm.tolist() == [0.1]
    assert lower(ruleset()).params.counter_rearm.tolist() == [0.5]
    assert dataclasses.is_dataclass(ruleset().counters[0]) and ruleset().counters[0].rearm is None
