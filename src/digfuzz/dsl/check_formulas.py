"""Checks of `function("...")` and `membership("...")` terms: their formulas' syntax, at
the character, and the names and calls they hold; a membership formula that leaves [0, 1]
on its universe draws a warning (its degrees are clamped)."""

from __future__ import annotations

import math

from ..errors import DiagnosticSink
from ..span import Span
from . import ast
from .check_numbers import usable_universe
from .formula import FormulaError, OutputReads, parse_formula, problems
from .formula_values import membership_value

MEMBERSHIP_SAMPLES = 257  # points across the universe a membership formula is tried on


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
    owned = [(t, v, OutputReads()) for v in ruleset.inputs for t in v.terms]
    owned += [(t, v, OutputReads(v.name, frozenset(o.name for o in ruleset.outputs[:k])))
              for k, v in enumerate(ruleset.outputs) for t in v.terms]
    owned += [(t, None, OutputReads()) for ts in ruleset.termsets for t in ts.terms]
    for term, var, reads in owned:
        if term.formula is None or term.shape not in ("function", "membership"):
            continue
        membership = term.shape == "membership"
        try:
            found = problems(parse_formula(term.formula), names, outputs, membership, reads)
        except FormulaError as e:
            found = [e]
        for e in found:
            sink.error("bad-formula", f"term '{term.name}': {e.message}",
                       formula_error_span(term, e.offset), e.hint)
        if membership and not found and var is not None and usable_universe(var.universe):
            check_membership_range(term, var, sink)


def check_membership_range(term: ast.Term, var, sink: DiagnosticSink) -> None:
    """Where the formula's value on MEMBERSHIP_SAMPLES points of the universe leaves [0, 1]
    (or is NaN): a warning naming the first such point; its degree there is clamped."""
    lo, hi = var.universe.lo, var.universe.hi
    for k in range(MEMBERSHIP_SAMPLES):
        x = lo + (hi - lo) * k / (MEMBERSHIP_SAMPLES - 1)
        v = membership_value(term.formula, x)
        if math.isnan(v) or not 0.0 <= v <= 1.0:
            sink.warning("membership-range", f"term '{term.name}' of '{var.name}' is {v!r} at "
                         f"x = {x!r}, outside [0, 1]: its degrees are clamped to [0, 1] (NaN "
                         "to 0)", term.span, "write a formula whose values lie in [0, 1]")
            return
