"""`.fz -> fll|fis|fcl -> .fz` gives the same IR and the same outputs bit for bit, over
generated rulesets each format can hold (docs/interchange.md)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from digfuzz.compiler import lower, named_tables
from digfuzz.compiler import reference as ref
from digfuzz.compiler.static import SUGENO, Static
from digfuzz.dsl import check
from digfuzz.dsl.parser import parse
from digfuzz.interchange import export_ruleset, import_text
from digfuzz.interchange.portable import prepare
from tests.interchange.strategies import portable_rulesets
from tests.profile import examples


def read_ops(ir) -> Static:
    """The IR with the operators no part of it reads left out: a format cannot carry a
    Mamdani aggregation or an implication of a ruleset that has only Sugeno outputs."""
    static = ir.static
    if all(out.kind == SUGENO for out in static.outputs):
        static = replace(static, ops=replace(static.ops, aggregation=None, implication=None))
    return static


def same_ir(a, b) -> bool:
    tables_a, tables_b = named_tables(a.params), named_tables(b.params)
    if read_ops(a) != read_ops(b) or [n for n, _ in tables_a] != [n for n, _ in tables_b]:
        return False
    return all(np.array_equal(t, u) for (_, t), (_, u) in zip(tables_a, tables_b))


def checker_clean(rs) -> bool:
    return not [d for d in check(rs) if d.severity == "error"]


@pytest.mark.parametrize("fmt", ["fll", "fis", "fcl"])
@settings(max_examples=examples(25), deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(data=st.data())
def test_export_then_import_keeps_the_ir_and_the_outputs(fmt, data):
    rs = data.draw(portable_rulesets(fmt))
    assume(checker_clean(rs))
    imported = import_text(export_ruleset(rs, fmt), f"r.{fmt}", fmt)
    assert same_ir(lower(prepare(rs, fmt.upper(), False)), lower(imported.ruleset))
    # the .fz text parses back to the imported ruleset
    assert parse(imported.text, "r.fz") == imported.ruleset
    fractions = data.draw(st.lists(st.floats(0, 1), min_size=len(rs.inputs),
                                   max_size=len(rs.inputs)))
    row = {v.name: v.universe.lo + f * (v.universe.hi - v.universe.lo)
           for v, f in zip(rs.inputs, fractions)}
    assert ref.evaluate(rs, row)[1] == ref.evaluate(imported.ruleset, row)[1]
