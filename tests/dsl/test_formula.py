"""The formula language of `function("...")` terms: its grammar (precedence, calls),
positioned errors for malformed formulas and unknown names, and the canonical form."""

from __future__ import annotations

import pytest

from digfuzz.dsl import check, format_ruleset, parse, parse_checked
from digfuzz.dsl.formula import FormulaError, Node, parse_formula
from digfuzz.errors import DslError


def shape(node: Node):
    """The tree as nested tuples of ops and leaves, for comparing structure."""
    if node.op in ("num", "var"):
        return node.value
    head = node.value if node.op == "call" else node.op
    return (head, *(shape(a) for a in node.args))


@pytest.mark.parametrize(("text", "tree"), [
    ("1 + 2 * x", ("add", 1.0, ("mul", 2.0, "x"))),
    ("1 - 2 - 3", ("sub", ("sub", 1.0, 2.0), 3.0)),
    ("8 / 4 / 2", ("div", ("div", 8.0, 4.0), 2.0)),
    ("-2 ^ 2", ("neg", ("pow", 2.0, 2.0))),
    ("2 ^ 3 ^ 2", ("pow", 2.0, ("pow", 3.0, 2.0))),
    ("2 ^ -x", ("pow", 2.0, ("neg", "x"))),
    ("(1 + x) * 3", ("mul", ("add", 1.0, "x"), 3.0)),
    ("sin(x) / x", ("div", ("sin", "x"), "x")),
    ("max(a, 2.5e-1) + -b", ("add", ("max", "a", 0.25), ("neg", "b"))),
    ("x", "x"), ("4", 4.0), ("+x", "x"),
])
def test_precedence_and_associativity(text, tree):
    assert shape(parse_formula(text)) == tree


@pytest.mark.parametrize(("text", "offset", "what"), [
    ("1 + * 2", 4, "unexpected '*'"),
    ("(1 + x", 6, "unexpected end of the formula"),
    ("x $ 2", 2, "unexpected character '$'"),
    ("", 0, "empty formula"),
    ("2 x", 2, "unexpected 'x'"),
    ("x" * 401, 400, "over the limit"),
])
def test_malformed_formulas_say_where(text, offset, what):
    with pytest.raises(FormulaError) as e:
        parse_formula(text)
    assert e.value.offset == offset and what in e.value.message


TEXT = """ruleset r
input x in [0, 1] { a = triangle(0, 0.5, 1) }
output y in [-2, 2] default 0 { f = function("FORMULA") }
block b { rule: if x is a then y is f }
"""
COL = TEXT.splitlines()[2].index('"') + 2  # 1-based column of the formula's first character


def test_a_syntax_error_points_at_the_character_in_the_file():
    found = [d for d in check(parse(TEXT.replace("FORMULA", "2 * (x + "))) if d.severity == "error"]
    assert [(d.code, d.span.line, d.span.col) for d in found] == [("bad-formula", 3, COL + 9)]
    with pytest.raises(DslError):
        parse_checked(TEXT.replace("FORMULA", "2 * (x + "))


@pytest.mark.parametrize(("formula", "offset", "what"), [
    ("2 * q", 4, "unknown input 'q'"),
    ("sinus(x)", 0, "unknown function 'sinus'"),
    ("1 + max(x)", 4, "max takes 2 arguments, got 1"),
])
def test_unknown_names_and_arities_are_checker_errors_at_their_place(formula, offset, what):
    found = [d for d in check(parse(TEXT.replace("FORMULA", formula))) if d.severity == "error"]
    assert [(d.code, d.span.line, d.span.col) for d in found] == [("bad-formula", 3, COL + offset)]
    assert what in found[0].message


def test_function_terms_are_output_values_only():
    text = TEXT.replace('a = triangle(0, 0.5, 1)', 'a = function("x")')
    assert "sugeno-on-input" in {d.code for d in check(parse(text))}
    assert "wrong-arity" in {d.code for d in check(parse(TEXT.replace('"FORMULA"', "1")))}
    assert "wrong-arity" in {d.code for d in check(parse(
        TEXT.replace('a = triangle(0, 0.5, 1)', 'a = triangle("x")')))}


def test_canonical_form_keeps_the_formula():
    rs = parse(TEXT.replace("FORMULA", "sin(x)/x + 2^-x"))
    text = format_ruleset(rs)
    assert 'f = function("sin(x)/x + 2^-x")' in text
    assert parse(text) == rs
