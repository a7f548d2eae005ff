"""Every semantic diagnostic code, each from a minimal file, at its line and column."""

from __future__ import annotations

import pytest

from digfuzz.dsl import check, parse, parse_checked
from digfuzz.errors import SemanticError

HEAD = """ruleset r
terms lv = uniform S M L
input x in [0, 1] uses lv
output y in [-1, 1] default 0 uses lv
"""  # four lines; the snippets below start on line 5
OK_RULE = "block b {\n  rule 1: if x is L then y is M\n}\n"

# code -> (text after HEAD, line, col of the diagnostic)
ERRORS = {
    "bad-resolution": ("operators { resolution = 1 }\n" + OK_RULE, 5, 13),
    "bad-rearm": ("counter c counts rule 1 above 0.5 rearm below 0.7\n" + OK_RULE, 5, 1),
    "bad-gap": ("counter c counts rule 1 gap 2.5 ticks\n" + OK_RULE, 5, 29),
    "bad-repeat": ("counter c counts rule 1 repeat 0 ticks\n" + OK_RULE, 5, 32),
    "bad-threshold": ("event e above 1.5\nblock b {\n  rule 1: if x is L then y is M and e\n}\n", 5, 1),
    "bad-weight": ("block b {\n  rule 1: if x is L then y is M with 2\n}\n", 6, 3),
    "default-outside-universe": ("output z in [0, 1] default 3 uses lv\n" + OK_RULE, 5, 1),
    "defuzzifier-mismatch": ("output z in [0, 1] default 0 defuzzifier weighted_average uses lv\n"
                             + OK_RULE, 5, 1),
    "duplicate-block": (OK_RULE + "block b {\n  rule 2: if x is S then y is S\n}\n", 8, 1),
    "duplicate-name": ("fact x\n" + OK_RULE, 5, 1),
    "duplicate-operator": ("operators { and = min and = product }\n" + OK_RULE, 5, 23),
    "duplicate-rule": ("block b {\n  rule 1: if x is L then y is M\n  rule 1: if x is S then y is S\n}\n",
                       7, 3),
    "duplicate-term": ("input z in [0, 1] uses lv { M = triangle(0, 0.5, 1) }\n" + OK_RULE, 5, 29),
    "duplicate-termset": ("terms lv = uniform A B\n" + OK_RULE, 5, 1),
    "empty-scale": ("input z in [0, 1] from [2, 2] uses lv\n" + OK_RULE, 5, 24),
    "empty-universe": ("input z in [1, 0] uses lv\n" + OK_RULE, 5, 12),
    "fact-cycle": ("fact f\nblock b {\n  rule 1: if f then f\n  rule 2: if f then y is M\n}\n", 5, 1),
    "input-as-conclusion": ("block b {\n  rule 1: if x is L then x is M\n}\n", 6, 26),
    "linear-arity": ("output z in [0, 1] default 0 { k = linear(1) }\n" + OK_RULE, 5, 32),
    "missing-default": ("output z in [0, 1] uses lv\n" + OK_RULE, 5, 1),
    "missing-term": ("block b {\n  rule 1: if x is L then y\n}\n", 6, 26),
    "mixed-output-kinds": ("output z in [0, 1] default 0 { a = constant(1)  b = triangle(0, 0.5, 1) }\n"
                           + OK_RULE, 5, 1),
    "never-concluded": ("fact f\nblock b {\n  rule 1: if f then y is M\n}\n", 5, 1),
    "never-fires": ("block b {\n  rule 1: if x is S and x is L then y is M\n}\n", 6, 3),
    "non-finite": ("input z in [0, 1] { a = gaussian(0.5, 1e999) }\n" + OK_RULE, 5, 21),
    "output-in-premise": ("block b {\n  rule 1: if y is L then y is M\n}\n", 6, 14),
    "sugeno-on-input": ("input z in [0, 1] { a = constant(1) }\n" + OK_RULE, 5, 21),
    "term-on-fact": ("fact f\nblock b {\n  rule 1: if x is L then f is M\n  rule 2: if f then y is M\n}\n",
                     7, 26),
    "term-outside-universe": ("input z in [0, 1] { a = trapezoid(2, 3, 4, 5) }\n" + OK_RULE, 5, 21),
    "uniform-too-few": ("terms one = uniform A\n" + OK_RULE, 5, 13),
    "unknown-counter": ("block b {\n  rule 1: if c > 1 then y is M\n}\n", 6, 14),
    "unknown-defuzzifier": ("operators { defuzzifier = centriod }\n" + OK_RULE, 5, 13),
    "unknown-operator": ("operators { or = maks }\n" + OK_RULE, 5, 13),
    "unknown-operator-key": ("operators { agregation = max }\n" + OK_RULE, 5, 13),
    "unknown-fact": ("block b {\n  rule 1: if stuck then y is M\n}\n", 6, 14),
    "unknown-rule": ("counter c counts rule nine\n" + OK_RULE, 5, 1),
    "unknown-shape": ("input z in [0, 1] { a = gausian(0.5, 0.1) }\n" + OK_RULE, 5, 21),
    "unknown-term": ("block b {\n  rule 1: if x is LR then y is M\n}\n", 6, 14),
    "unknown-termset": ("input z in [0, 1] uses levels\n" + OK_RULE, 5, 1),
    "unknown-variable": ("block b {\n  rule 1: if z is L then y is M\n}\n", 6, 14),
    "wrong-arity": ("input z in [0, 1] { a = gaussian(0.5) }\n" + OK_RULE, 5, 21),
    "degenerate-term": ("input z in [0, 1] { a = gaussian(0.5, -1) }\n" + OK_RULE, 5, 21),
}

WARNINGS = {
    "uncovered": ("block b {\n  rule 1: if x is L then y is M\n}\n", 4, 1),
    "unused-fact": ("fact f\nblock b {\n  rule 1: if x is L then f and y is M\n  rule 2: if x is any "
                    "then y is M\n}\n", 5, 1),
    "unused-input": ("input z in [0, 1] uses lv\nblock b {\n  rule 1: if x is any then y is M\n}\n",
                     5, 1),
    "unused-output": ("output z in [0, 1] default 0 uses lv\nblock b {\n  rule 1: if x is any then "
                      "y is M\n}\n", 5, 1),
    "unused-term": ("input z in [0, 1] { a = triangle(0, 0.5, 1)  b = triangle(0, 0.5, 1) }\n"
                    "block b {\n  rule 1: if x is any and z is a then y is M\n}\n", 5, 46),
    "unused-termset": ("terms spare = uniform A B\nblock b {\n  rule 1: if x is any then y is M\n}\n",
                       5, 1),
}


def diagnostics_of(body: str):
    return check(parse(HEAD + body, "t.fz"))


@pytest.mark.parametrize("code", sorted(ERRORS))
def test_error_code(code):
    body, line, col = ERRORS[code]
    found = [d for d in diagnostics_of(body) if d.code == code]
    assert found, [d.render() for d in diagnostics_of(body)]
    assert found[0].severity == "error"
    assert (found[0].span.line, found[0].span.col) == (line, col)


@pytest.mark.parametrize("code", sorted(WARNINGS))
def test_warning_code(code):
    body, line, col = WARNINGS[code]
    diags = diagnostics_of(body)
    # HEAD's own term set may draw warnings too (its unused labels): look at our line
    found = [d for d in diags if d.code == code and d.span.line == line]
    assert found, [d.render() for d in diags]
    assert found[0].severity == "warning"
    assert (found[0].span.line, found[0].span.col) == (line, col)
    assert not [d for d in diags if d.severity == "error"]


def test_did_you_mean_names_the_close_term():
    (d,) = [d for d in diagnostics_of(ERRORS["unknown-term"][0]) if d.code == "unknown-term"]
    assert d.hint == "did you mean 'L'?"


def test_one_pass_reports_every_error():
    body = ("input z in [1, 0] uses nope\nblock b {\n  rule 1: if q is L then y is MM with 3\n}\n")
    codes = {d.code for d in diagnostics_of(body)}
    assert {"empty-universe", "unknown-termset", "unknown-variable", "unknown-term",
            "bad-weight"} <= codes


def test_parse_checked_raises_with_all_errors_and_ignores_warnings():
    with pytest.raises(SemanticError) as info:
        parse_checked(HEAD + "block b {\n  rule 1: if q is L then y is MM\n}\n", "t.fz")
    assert [d.code for d in info.value.diagnostics] == ["unknown-variable", "unknown-term"]
    ruleset = parse_checked(HEAD + "block b {\n  rule 1: if x is L then y is M\n}\n", "t.fz")
    assert ruleset.name == "r"  # only an `uncovered` warning: no raise


def test_coverage_reports_a_real_uncovered_point():
    (d,) = [d for d in diagnostics_of(WARNINGS["uncovered"][0]) if d.code == "uncovered"]
    # x is L = triangle(0.5, 1, 1) on the grid 0, .25, .5, .75, 1: zero at the first three
    assert d.message == "no rule for 'y' fires at 3 of 5 grid points, e.g. x=0"


def test_counter_that_can_never_hold_never_fires():
    body = ("fact f\ncounter c counts rule 1\nblock b {\n  rule 1: if x is L then f\n"
            "  rule 2: if c < 0 and f then y is M\n}\n")
    assert "never-fires" in {d.code for d in diagnostics_of(body)}


def test_weight_zero_switches_a_rule_off_without_error():
    body = "block b {\n  rule 1: if x is any then y is M with 0\n}\n"
    codes = {d.code for d in diagnostics_of(body)}
    assert "never-fires" not in codes and "uncovered" in codes


@pytest.mark.parametrize("premise, hint", [
    ("x", "'x' is an input: write 'x is TERM'"),
    ("c", "'c' is a counter: compare it, e.g. 'c >= 3'"),
    ("e", "'e' is an event: events are raised, not read"),
])
def test_bare_name_of_the_wrong_kind_explains_itself(premise, hint):
    body = (f"event e\ncounter c counts rule 1\nblock b {{\n  rule 1: if x is L then e\n"
            f"  rule 2: if {premise} then y is M\n}}\n")
    (d,) = [d for d in diagnostics_of(body) if d.code == "unknown-fact"]
    assert d.hint == hint


def test_unresolved_include_says_where_includes_are_resolved():
    text = HEAD.replace("terms lv = uniform S M L\n", 'include "lib.fz"\n') + OK_RULE
    (d,) = [d for d in check(parse(text)) if d.code == "unknown-termset"][:1]
    assert "load()" in d.hint


@pytest.mark.parametrize("gap, ok", [
    ("0", True), ("1", True), ("+7", True), ("10000000", True),
    ("-1", False), ("0.5", False), ("3.0", False), ("1e3", False), ("10000001", False),
    ("123456789012345678901234", False),
])
def test_counter_gap_must_be_a_whole_number_of_ticks_up_to_the_limit(gap, ok):
    text = f"counter c counts rule 1 gap {gap} ticks reset when x is S\n" + OK_RULE
    found = [d for d in diagnostics_of(text) if d.code == "bad-gap"]
    assert not found if ok else [(d.span.line, d.span.col) for d in found] == [(5, 29)]
    if not ok:
        assert f"gap {parse(HEAD + text).counters[0].gap} of 'c'" in found[0].message
        assert "[0, 10000000]" in found[0].message


def test_a_non_finite_gap_is_reported_once_as_non_finite():
    diags = diagnostics_of("counter c counts rule 1 gap 1e999 ticks\n" + OK_RULE)
    assert [(d.code, d.span.col) for d in diags if d.severity == "error"] == [("non-finite", 29)]
