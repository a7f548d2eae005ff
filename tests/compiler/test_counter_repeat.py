"""Counter repeat (semantics.md §6): a rule held at or above T, not re-armed since its last
count, counts again every M ticks; a re-arm or a reset ends the repeat. Reference and kernel
alike (the helpers of test_counter_gap run both and assert them equal), against sequences
worked out by hand."""

from __future__ import annotations

from dataclasses import replace

import pytest

from digfuzz.compiler import ir as ir_mod
from digfuzz.compiler import lower
from digfuzz.compiler.inspect import ir_text
from digfuzz.dsl import format_ruleset, parse, parse_checked
from digfuzz.errors import SemanticError
from tests.compiler.test_counter_gap import TEXT, both, ruleset


def test_a_held_rule_counts_again_every_m_ticks():
    counts, since = both(" repeat 3 ticks", [0.9] * 8)
    assert counts == [1, 1, 1, 2, 2, 2, 3, 3]
    assert since == [0, 1, 2, 0, 1, 2, 0, 1]


def test_without_repeat_a_held_rule_counts_once():
    counts, _ = both("", [0.9] * 8)
    assert counts == [1] * 8


def test_a_dip_below_t_but_not_below_the_rearm_level_keeps_the_hold():
    # rearm below 0.2: 0.4 is under T = 0.5 but does not re-arm; back at 0.9 after 3 ticks
    # the repeat counts (no new edge is needed), a dip counts nothing by itself
    counts, _ = both(" rearm below 0.2 repeat 3 ticks", [0.9, 0.4, 0.4, 0.9, 0.9])
    assert counts == [1, 1, 1, 2, 2]


def test_a_rearm_ends_the_repeat_and_the_next_edge_counts_as_an_edge():
    counts, since = both(" repeat 3 ticks", [0.9, 0.9, 0.1, 0.9, 0.9, 0.9, 0.9])
    assert counts == [1, 1, 1, 2, 2, 2, 3]
    assert since == [0, 1, 2, 0, 1, 2, 0]


def test_repeat_and_gap_together():
    # gap 4: the edge at tick 3 is consumed uncounted; the hold after it repeats from the
    # last count (tick 0), so it counts at tick 5 (5 ticks after it, >= repeat 5)
    counts, _ = both(" gap 4 ticks repeat 5 ticks", [0.9, 0.1, 0.1, 0.9, 0.9, 0.9, 0.9])
    assert counts == [1, 1, 1, 1, 1, 2, 2]


def test_a_reset_ends_the_repeat():
    counts, since = both(" repeat 1 ticks", [0.9, 0.9, 0.9, 0.9, 0.9], zs=[0, 0, 1, 0, 0])
    assert counts == [1, 2, 0, 0, 0]
    assert since == [0, 0, None, None, None]


@pytest.mark.parametrize("n", ["0", "2.5", "10000001"])
def test_bad_repeat_is_refused_at_its_number(n):
    text = TEXT.replace("{clauses}", f" repeat {n} ticks")
    line = text.splitlines()[4]
    with pytest.raises(SemanticError) as e:
        parse_checked(text, "r.fz")
    d = next(d for d in e.value.diagnostics if d.code == "bad-repeat")
    assert (d.span.line, d.span.col) == (5, line.index(f"repeat {n}") + len("repeat ") + 1)
    assert f"repeat {n} of 'n' is not a whole number of ticks in [1, 10000000]" in d.message


def test_repeat_round_trips_and_is_inspectable():
    rs = ruleset(" rearm below 0.2 gap 4 ticks repeat 200 ticks")
    text = format_ruleset(rs)
    assert "counter n counts rule 1 rearm below 0.2 gap 4 ticks repeat 200 ticks reset when" in text
    assert format_ruleset(parse(text)) == text
    ir = lower(rs)
    assert ir.params.counter_repeat.tolist() == [200.0]
    assert "gap 4 ticks repeat 200 ticks" in ir_text(ir)


def test_ir_validate_refuses_a_fractional_repeat():
    ir = lower(ruleset(" repeat 3 ticks"))
    ir = replace(ir, params=ir.params._replace(counter_repeat=ir.params.counter_repeat + 0.5))
    assert any("counter_repeat must hold whole numbers" in p for p in ir_mod._problems(ir))
