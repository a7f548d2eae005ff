"""Lowering produces a valid IR; every invariant of IR.validate() can fail."""

from __future__ import annotations

import copy
from dataclasses import replace

import jax
import numpy as np
import pytest

from digfuzz.compiler import lower
from digfuzz.compiler.inspect import ir_text
from digfuzz.compiler.ir import IR
from digfuzz.compiler.static import (And, Counter, FactIs, Is, Not, Or, Static, from_json,
                                     to_json)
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
    np.testing.assert_array_equal(ir.params.in_terms[0][2], [0.5, 1.0, 1.0])
    np.testing.assert_array_equal(ir.params.weights, [1.0, 1.0, 0.5])
    np.testing.assert_array_equal(ir.params.event_thr, [0.3])
    st = ir.static
    assert st.premises[1] == Is(2, ("very",))
    assert st.counters == (Counter(2, Not(FactIs(0))),) and st.event_rules == ((2,),)
    assert st.levels == ((1, 2), (0,)) and st.order == (1, 2, 0)
    assert st.facts_after == ((0,), ())
    out = st.outputs[0]
    assert out.kind == "exact" and out.conclusions == ((0, 2),)
    assert out.aggregation == st.ops.aggregation == "max"
    assert out.pairs == ((0, 1), (1, 2))  # only neighbours of a partition overlap


def test_ir_text_names_everything(chained):
    text = ir_text(chained)
    for needle in ("a.L", "fact 0 'f'", "event 0 'e'", "counter 0 'c'", "crossing pairs"):
        assert needle in text


def broken(ir, edit):
    bad = copy.deepcopy(ir)
    edited = edit(bad)  # a new IR (static edits) or None (params edited in place)
    return edited if isinstance(edited, IR) else bad


def static(**fields):
    """An edit replacing fields of the IR's Static."""
    return lambda ir: replace(ir, static=replace(ir.static, **fields))


def premise(r, node):
    return lambda ir: static(premises=ir.static.premises[:r] + (node,)
                             + ir.static.premises[r + 1:])(ir)


def output(**fields):
    return lambda ir: static(outputs=(replace(ir.static.outputs[0], **fields),))(ir)


def tables(**fields):
    """An edit replacing tables of the IR's Params."""
    return lambda ir: replace(ir, params=ir.params._replace(**fields))


def output_tables(**fields):
    """An edit replacing tables of the first output's OutputParams."""
    return lambda ir: tables(outputs=(ir.params.outputs[0]._replace(**fields),))(ir)


BREAKS = {
    "term index": premise(1, Is(99, ("very",))),
    "hedge": premise(1, Is(2, ("loudly",))),
    "fact index": premise(0, FactIs(5)),
    "op code": premise(0, ("xor", [])),
    "empty or": premise(0, Or(())),
    "deep fact index": premise(0, And((Is(0), Not(Or((Is(1), FactIs(7))))))),
    "operator": lambda ir: static(ops=replace(ir.static.ops, conjunction="maybe"))(ir),
    "weights shape": tables(weights=np.ones(2)),
    "non-finite": lambda ir: ir.params.weights.__setitem__(0, np.nan),
    "universe": lambda ir: ir.params.in_hi.__setitem__(0, -1.0),
    "unsorted": lambda ir: ir.params.outputs[0].xs.__setitem__(0, [0.5, 0.0, 1.0]),
    "membership": lambda ir: ir.params.outputs[0].ys.__setitem__((0, 1), 2.0),
    "input tables": tables(in_terms=()),
    "input table rows": lambda ir: tables(in_terms=(ir.params.in_terms[0][:2],))(ir),
    "output tables": tables(outputs=()),
    "exact table missing": output_tables(yr=None),
    "exact table shape": lambda ir: output_tables(ys=ir.params.outputs[0].ys[:, :2])(ir),
    "table of another kind": output_tables(coef=np.zeros((3, 3))),
    "not an OutputParams": tables(outputs=({"xs": None},)),
    "cycle": static(levels=((0, 1, 2),)),
    "order": static(order=(0, 1, 2)),
    "missing rule": static(levels=((1,), (0,))),
    "conclusion": output(conclusions=((7, 0),)),
    "defuzzifier": output(defuzzifier="weighted_sum"),
    "aggregation": output(aggregation="most"),
    "kind": output(kind="fuzzy"),
    "combine": output(combine="mean"),
    "counter": static(counters=(Counter(9, Not(FactIs(0))),)),
    "counter reset": static(counters=(Counter(2, Not(FactIs(3))),)),
    "pair": output(pairs=((0, 0),)),
    "group": lambda ir: static(in_groups=(replace(ir.static.in_groups[0], inputs=(5, 0, 0)),)
                               + ir.static.in_groups[1:])(ir),
    "rearm missing": tables(counter_rearm=None),
    "gap shape": tables(counter_gap=np.zeros(2)),
    "gap negative": lambda ir: ir.params.counter_gap.__setitem__(0, -1.0),
    "gap fraction": lambda ir: ir.params.counter_gap.__setitem__(0, 2.5),
    "gap too long": lambda ir: ir.params.counter_gap.__setitem__(0, 1e7 + 1),
    "gap non-finite": lambda ir: ir.params.counter_gap.__setitem__(0, np.inf),
}


def test_counter_gap_is_a_parameter_and_explain_prints_rearm_and_gap(chained):
    np.testing.assert_array_equal(chained.params.counter_gap, [0.0])  # no clause: 0
    assert "counter 0 'c' counts r2 above 0.5 rearm below 0.5 gap 0 ticks, reset when" in \
        ir_text(chained)
    counter = A.CounterDecl("c", 3, 0.6, A.Not(A.FactRef("f")), rearm=0.2, gap=40)
    ir = lower(ruleset(
        [rule(A.FactRef("f"), ("y", "L"), number=1), rule(A.Is("a", "L"), "f", number=3)],
        facts=(A.FactDecl("f"),), counters=(counter,)))
    np.testing.assert_array_equal(ir.params.counter_gap, [40.0])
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
    assert len(ir.static.levels) == 1 and ir.n_rules == 9
    assert {type(p) for p in ir.static.premises} == {And}


def test_static_is_hashable_and_equal_for_two_lowerings(chained):
    again = lower(ruleset(
        [rule(A.FactRef("f"), ("y", "L"), number=1),
         rule(A.Is("a", "L", ("very",)), "f", number=2),
         rule(A.Is("b", "S"), "e", number=3, weight=0.5)],
        facts=(A.FactDecl("f"),), events=(A.EventDecl("e", 0.3),),
        counters=(A.CounterDecl("c", 3, 0.5, A.Not(A.FactRef("f"))),)))
    assert again.static is not chained.static
    assert again.static == chained.static and hash(again.static) == hash(chained.static)
    assert {chained.static: 1}[again.static] == 1
    assert again.static != lower(grid_table()).static
    assert from_json(to_json(chained.static)) == chained.static  # what a module embeds
    rules = jax.jit(lambda st, x: x * st.n_rules, static_argnums=0)  # a static jit argument
    assert float(rules(chained.static, 2.0)) == float(rules(again.static, 2.0)) == 6.0
    assert rules._cache_size() == 1  # equal structures share one trace
    with pytest.raises(AttributeError):
        chained.static.outputs[0].kind = "grid"  # frozen


def test_an_ir_of_the_old_dict_layout_is_a_compile_error(chained):
    old = {"ops": {"and": "min"}, "exprs": [["is", 0, []]], "n_rules": 1, "outputs": []}
    with pytest.raises(CompileError) as err:
        replace(chained, static=old)
    assert err.value.first.code == "invalid-ir" and "older layout" in err.value.first.message
    assert isinstance(chained.static, Static)
    with pytest.raises(CompileError):
        IR(chained.name, old, chained.params, chained.input_names, chained.output_names,
           chained.input_term_names, chained.output_term_names, chained.rule_labels)
    with pytest.raises(CompileError) as err:  # the string-keyed tables of the older layout
        replace(chained, params={"in_lo": chained.params.in_lo})
    assert err.value.first.code == "invalid-ir" and "compiler.params.Params" in \
        err.value.first.message
