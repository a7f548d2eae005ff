"""format -> parse is the identity on whole valid ASTs, and formatting is idempotent."""

from __future__ import annotations

from hypothesis import given, settings

from digfuzz.dsl import check, format_ruleset, parse
from digfuzz.rulesets import path as shipped
from tests.strategies import rulesets


@settings(max_examples=100)
@given(rulesets())
def test_format_then_parse_is_identity(ruleset):
    text = format_ruleset(ruleset)
    assert parse(text) == ruleset
    assert format_ruleset(parse(text)) == text


@settings(max_examples=30)
@given(rulesets())
def test_generated_rulesets_check_without_errors(ruleset):
    errors = [d for d in check(parse(format_ruleset(ruleset))) if d.severity == "error"]
    assert errors == []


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
