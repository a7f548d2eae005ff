"""Lowering produces a valid IR; every invariant of IR.validate() can fail."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from digfuzz.compiler import lower
from digfuzz.compiler.inspect import ir_text
from digfuzz.dsl import ast as A
from digfuzz.errors import CompileError
from tests.compiler.test_kernel import grid_table, rule, ruleset


@pytest.fixture(scope="module")
def chained():
    return lower(ruleset(
        [rule(A.FactRef("f"), ("y", "L"), number=1),
         rule(A.Is("a", "L", ("very",)), "f", number=2),
         rule(A.Is("b", "S"), "e", number=3, weight=0.5)],
        facts=(A.FactDecl("f"),), events=(A.EventDecl("e", 0.3),),
        counters=(A.CounterDecl("c", 3, 0.5, A.Not(A.FactRef("f"))),)))


def test_lowering_tables(chained):
    ir = chained
    assert ir.input_names == ("a", "b") and ir.output_names == ("y",)
    assert ir.input_term_names == ("a.S", "a.M", "a.L", "b.S", "b.M", "b.L")
    np.testing.assert_array_equal(ir.params["in_p0"][2], [0.5, 1.0, 1.0])
    np.testing.assert_array_equal(ir.params["weights"], [1.0, 1.0, 0.5])
    np.testing.assert_array_equal(ir.params["event_thr"], [0.3])
    st = ir.static
    assert st["exprs"][1] == ["is", 2, ["very"]]
    assert st["exprs"][3] == ["not", ["fact", 0]]  # the counter's reset, after the rules
    assert st["levels"] == [[1, 2], [0]] and st["order"] == [1, 2, 0]
    assert st["facts_after"] == [[0], []]
    assert st["counters"] == [[2, 3]] and st["event_rules"] == [[2]]
    out = st["outputs"][0]
    assert out["kind"] == "exact" and out["conclusions"] == [[0, 2]]
    assert out["pairs"] == [[0, 1], [1, 2]]  # only neighbours of a partition overlap


def test_ir_text_names_everything(chained):
    text = ir_text(chained)
    for needle in ("a.L", "fact 0 'f'", "event 0 'e'", "counter 0 'c'", "crossing pairs"):
        assert needle in text


def broken(ir, edit):
    bad = copy.deepcopy(ir)
    edit(bad)
    return bad


BREAKS = {
    "term index": lambda ir: ir.static["exprs"][1].__setitem__(1, 99),
    "hedge": lambda ir: ir.static["exprs"][1].__setitem__(2, ["loudly"]),
    "fact index": lambda ir: ir.static["exprs"][0].__setitem__(1, 5),
    "op code": lambda ir: ir.static["exprs"].__setitem__(0, ["xor", []]),
    "operator": lambda ir: ir.static["ops"].__setitem__("and", "maybe"),
    "weights shape": lambda ir: ir.params.__setitem__("weights", np.ones(2)),
    "non-finite": lambda ir: ir.params["weights"].__setitem__(0, np.nan),
    "universe": lambda ir: ir.params["in_hi"].__setitem__(0, -1.0),
    "unsorted": lambda ir: ir.params["o0_x"].__setitem__(0, [0.5, 0.0, 1.0]),
    "membership": lambda ir: ir.params["o0_y"].__setitem__((0, 1), 2.0),
    "cycle": lambda ir: ir.static.__setitem__("levels", [[0, 1, 2]]),
    "order": lambda ir: ir.static.__setitem__("order", [0, 1, 2]),
    "missing rule": lambda ir: ir.static.__setitem__("levels", [[1], [0]]),
    "conclusion": lambda ir: ir.static["outputs"][0].__setitem__("conclusions", [[7, 0]]),
    "defuzzifier": lambda ir: ir.static["outputs"][0].__setitem__("defuzzifier", "weighted_sum"),
    "counter": lambda ir: ir.static["counters"][0].__setitem__(0, 9),
    "pair": lambda ir: ir.static["outputs"][0].__setitem__("pairs", [[0, 0]]),
    "group": lambda ir: ir.static["in_groups"][0][2].__setitem__(0, 5),
    "gap shape": lambda ir: ir.params.__setitem__("counter_gap", np.zeros(2)),
    "gap negative": lambda ir: ir.params["counter_gap"].__setitem__(0, -1.0),
    "gap fraction": lambda ir: ir.params["counter_gap"].__setitem__(0, 2.5),
    "gap too long": lambda ir: ir.params["counter_gap"].__setitem__(0, 1e7 + 1),
    "gap non-finite": lambda ir: ir.params["counter_gap"].__setitem__(0, np.inf),
}


def test_counter_gap_is_a_parameter_and_explain_prints_rearm_and_gap(chained):
    np.testing.assert_array_equal(chained.params["counter_gap"], [0.0])  # no clause: 0
    assert "counter 0 'c' counts r2 above 0.5 rearm below 0.5 gap 0 ticks, reset when" in \
        ir_text(chained)
    counter = A.CounterDecl("c", 3, 0.6, A.Not(A.FactRef("f")), rearm=0.2, gap=40)
    ir = lower(ruleset(
        [rule(A.FactRef("f"), ("y", "L"), number=1), rule(A.Is("a", "L"), "f", number=3)],
        facts=(A.FactDecl("f"),), counters=(counter,)))
    np.testing.assert_array_equal(ir.params["counter_gap"], [40.0])
    assert "counts r1 above 0.6 rearm below 0.2 gap 40 ticks, reset when not fact[0:f]" in \
        ir_text(ir)


@pytest.mark.parametrize("what", sorted(BREAKS))
def test_each_invariant_fails(chained, what):
    chained.validate()  # the original is fine
    with pytest.raises(CompileError) as err:
        broken(chained, BREAKS[what]).validate()
    assert err.value.first.code == "invalid-ir"


def test_unknown_names_are_compile_errors():
    with pytest.raises(CompileError):
        lower(ruleset([rule(A.Is("a", "HUGE"), ("y", "L"))]))
    with pytest.raises(CompileError):
        lower(ruleset([rule(A.Is("a", "S"), ("nowhere", None))]))


def test_missing_default_is_a_compile_error():
    outs = (A.OutputVar("y", A.Range(-1, 1), default=None, uses=("lvl",)),)
    with pytest.raises(CompileError) as err:
        lower(ruleset([rule(A.Is("a", "S"), ("y", "L"))], outputs=outs))
    assert err.value.first.code == "missing-default"


def test_grid_table_lowers_to_one_structure():
    ir = lower(grid_table())
    assert len(ir.static["levels"]) == 1 and ir.n_rules == 9
    assert {e[0] for e in ir.static["exprs"]} == {"and"}
