"""Each limit gives a clear positioned DslSyntaxError, never RecursionError or MemoryError."""

from __future__ import annotations

import pytest

from digfuzz.dsl import limits, parse
from digfuzz.errors import DslSyntaxError

HEAD = ("ruleset r\ninput x in [0, 1] { L = triangle(0, 1, 1) }\n"
        "output y in [0, 1] default 0 { M = triangle(0, 0.5, 1) }\n")


def rules_file(n: int) -> str:
    body = "".join(f"  rule {k}: if x is L then y is M\n" for k in range(1, n + 1))
    return HEAD + "block b {\n" + body + "}\n"


def test_ten_thousand_nested_parentheses_hit_the_depth_limit():
    deep = "(" * 10_000 + "x is L" + ")" * 10_000
    with pytest.raises(DslSyntaxError) as info:
        parse(HEAD + f"block b {{ rule 1: if {deep} then y is M }}\n")
    d = info.value.first
    assert d.code == "limit-depth" and d.span.line == 4 and "64" in d.message


def test_deep_not_chain_hits_the_depth_limit():
    with pytest.raises(DslSyntaxError) as info:
        parse(HEAD + "block b { rule: if " + "not " * 5000 + "x is L then y is M }\n")
    assert info.value.first.code == "limit-depth"


def test_nesting_at_the_limit_parses():
    ok = "(" * (limits.MAX_DEPTH - 1) + "x is L" + ")" * (limits.MAX_DEPTH - 1)
    ruleset = parse(HEAD + f"block b {{ rule 1: if {ok} then y is M }}\n")
    assert len(ruleset.rules) == 1


def test_oversized_file_is_refused_before_parsing():
    text = HEAD + "#" + "x" * limits.MAX_FILE_BYTES + "\n"
    with pytest.raises(DslSyntaxError) as info:
        parse(text)
    assert info.value.first.code == "limit-size"


def test_too_many_rules(monkeypatch):
    monkeypatch.setattr(limits, "MAX_RULES", 50)  # the cap's logic, at a test-sized cap
    with pytest.raises(DslSyntaxError) as info:
        parse(rules_file(51))
    d = info.value.first
    assert d.code == "limit-rules" and d.span.line == 5 + 50
    assert len(parse(rules_file(50)).rules) == 50


def test_a_large_valid_file_parses():
    ruleset = parse(rules_file(3000))
    assert len(ruleset.rules) == 3000 and ruleset.rules[-1].number == 3000


def test_long_name():
    name = "a" * (limits.MAX_NAME_LENGTH + 1)
    with pytest.raises(DslSyntaxError) as info:
        parse(f"ruleset {name}\n")
    assert info.value.first.code == "limit-name" and info.value.first.span.col == 9


def test_bidi_control_anywhere_is_refused_with_position():
    with pytest.raises(DslSyntaxError) as info:
        parse('ruleset r "fine\u2066"\n')
    d = info.value.first
    assert d.code == "bidi-control" and (d.span.line, d.span.col) == (1, 16)


def test_keywords_are_never_names():
    from digfuzz.dsl.format import KEYWORDS

    for kw in sorted(KEYWORDS):
        with pytest.raises(DslSyntaxError):
            parse(f"ruleset {kw}\n")
        with pytest.raises(DslSyntaxError):
            parse(HEAD + f"fact {kw}\n")


def test_unicode_names_are_kept_and_compatibility_characters_refused():
    assert parse("ruleset r\ninput Δp3 in [0, 1]\n").inputs[0].name == "Δp3"
    with pytest.raises(DslSyntaxError) as info:  # NFKC would make the 'fi' ligature 'fi'
        parse("ruleset \ufb01le\n")
    d = info.value.first
    assert (d.code, d.span.line, d.span.col) == ("compat-character", 1, 9)
    assert "'file'" in d.hint


def test_non_integer_rule_number():
    with pytest.raises(DslSyntaxError) as info:
        parse(HEAD + "block b { rule 1.5: if x is L then y is M }\n")
    assert info.value.first.code == "not-an-integer"


def test_a_huge_counter_gap_is_a_positioned_error_not_a_crash():
    from digfuzz.dsl import check

    text = HEAD + "counter c counts rule 1 gap " + "9" * 5000 + " ticks\n" + rules_file(1)[len(HEAD):]
    diags = [d for d in check(parse(text)) if d.severity == "error"]
    assert [(d.code, d.span.line, d.span.col) for d in diags] == [("non-finite", 4, 29)]
    text = text.replace("9" * 5000, "9" * 30)  # long, but a finite float: over the limit
    diags = [d for d in check(parse(text)) if d.severity == "error"]
    assert [(d.code, d.span.line, d.span.col) for d in diags] == [("bad-gap", 4, 29)]
