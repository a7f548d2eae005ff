"""Checks of `function("...")` terms: their formulas' syntax, at the character, and the
names and calls they hold."""

from __future__ import annotations

from ..errors import DiagnosticSink
from ..span import Span
from . import ast
from .formula import FormulaError, parse_formula, problems


def formula_error_span(term: ast.Term, offset: int) -> Span:
    """The character `offset` of the formula, where the literal has no escapes; else the
    whole literal."""
    where = term.formula_span
    if where.line <= 0 or term.formula is None or \
            where.end_col - where.col != len(term.formula) + 2 or where.end_line != where.line:
        return where if where.line > 0 else term.span
    col = where.col + 1 + offset
    return Span(where.file, where.line, col, where.line, col + 1)


def check_formulas(ruleset: ast.RuleSet, sink: DiagnosticSink) -> None:
    names = {v.name for v in ruleset.inputs}
    outputs = frozenset(v.name for v in ruleset.outputs)
    terms = [t for v in ruleset.outputs for t in v.terms] + \
        [t for ts in ruleset.termsets for t in ts.terms]
    for term in terms:
        if term.formula is None or term.shape != "function":
            continue
        try:
            found = problems(parse_formula(term.formula), names, outputs)
        except FormulaError as e:
            found = [e]
        for e in found:
            sink.error("bad-formula", f"term '{term.name}': {e.message}",
                       formula_error_span(term, e.offset), e.hint)
