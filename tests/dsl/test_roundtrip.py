"""format -> parse is the identity on whole valid ASTs, and formatting is idempotent."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from digfuzz.dsl import check, format_ruleset, parse
from digfuzz.errors import DslSyntaxError
from digfuzz.rulesets import path as shipped
from tests.profile import examples
from tests.strategies import rulesets

# Rulesets with no bindings, with any the syntax allows, and bound to a machine.
ANY_BINDINGS = st.sampled_from((None, "any", "lab", "20t")).flatmap(
    lambda b: rulesets(bindings=b))


@settings(max_examples=examples(100))
@given(ANY_BINDINGS)
def test_format_then_parse_is_identity(ruleset):
    text = format_ruleset(ruleset)
    assert parse(text) == ruleset
    assert format_ruleset(parse(text)) == text


@settings(max_examples=examples(30))
@given(rulesets())
def test_generated_rulesets_check_without_errors(ruleset):
    errors = [d for d in check(parse(format_ruleset(ruleset))) if d.severity == "error"]
    assert errors == []


@settings(max_examples=examples(30))
@given(st.sampled_from(("lab", "20t")).flatmap(lambda m: rulesets(bindings=m)))
def test_generated_bound_rulesets_pass_their_contract(ruleset):
    diagnostics = check(parse(format_ruleset(ruleset)))
    assert [d for d in diagnostics if d.severity == "error"] == []
    assert not any(d.code == "scale-coverage" for d in diagnostics)


def test_shipped_ruleset_round_trips():
    text = shipped("arm_digging").read_text(encoding="utf-8")
    ruleset = parse(text)
    assert parse(format_ruleset(ruleset)) == ruleset


def test_nested_connectives_keep_their_shape():
    text = ("ruleset r\ninput x in [0, 1] { A = triangle(0, 0.5, 1) }\n"
            "output y in [0, 1] default 0 { B = triangle(0, 0.5, 1) }\n"
            "block b { rule: if (x is A and x is A) and not (x is A or x is any) then y is B }\n")
    ruleset = parse(text)
    again = parse(format_ruleset(ruleset))
    assert again == ruleset
    premise = again.blocks[0].rules[0].premise
    assert len(premise.operands) == 2 and len(premise.operands[0].operands) == 2


def test_descriptions_with_escapes_round_trip():
    text = 'ruleset r "a \\"q\\" \\\\ \\n \\u202e end"\n'
    ruleset = parse(text)
    assert ruleset.description == 'a "q" \\ \n \u202e end'
    assert parse(format_ruleset(ruleset)) == ruleset


COUNTER_HEAD = ("ruleset r\ninput x in [0, 1] { L = triangle(0, 1, 1) }\n"
                "output y in [0, 1] default 0 { M = triangle(0, 0.5, 1) }\n")
COUNTER_RULE = "\nblock b {\n  rule 1: if x is L then y is M\n}\n"


@pytest.mark.parametrize("clauses, gap", [
    (" above 0.4 rearm below 0.1 gap 25 ticks reset when x is L", 25),
    (" gap 0 ticks", 0),  # written out, so kept: 0 and no clause are equal only in effect
    (" gap 10000000 ticks reset when x is L", 10_000_000),
    ("", None),
])
def test_counter_gap_round_trips_in_canonical_order(clauses, gap):
    line = f"counter c counts rule 1{clauses}"
    ruleset = parse(COUNTER_HEAD + "\n" + line + "\n" + COUNTER_RULE)
    (counter,) = ruleset.counters
    assert counter.gap == gap and type(counter.gap) is type(gap)  # an int, never 25.0
    text = format_ruleset(ruleset)
    assert line in text.splitlines()
    assert parse(text) == ruleset and format_ruleset(parse(text)) == text


def test_counter_gap_clause_takes_its_unit_and_its_place():
    for bad, expected in [("gap 3", "'ticks'"), ("gap 3 tick", "'ticks'"),
                          ("gap ticks", "a number"), ("gap 3 ticks rearm below 0.1", "'reset'")]:
        with pytest.raises(DslSyntaxError) as info:
            parse(COUNTER_HEAD + f"counter c counts rule 1 {bad}\n" + COUNTER_RULE)
        assert expected in info.value.first.message, (bad, info.value.first.message)
    for keyword in ("gap", "ticks"):
        with pytest.raises(DslSyntaxError):
            parse(COUNTER_HEAD + f"fact {keyword}\n")
