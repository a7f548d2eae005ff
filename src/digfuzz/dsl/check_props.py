"""Checks of properties (`expect ...`, docs/language.md §9): every name they use is the kind
the claim needs, with a did-you-mean and the name's position; numbers make sense.

Properties never count as uses of what they name (an input read only by a property is still
`unused-input`), so these checks use a set of their own for check_expr's bookkeeping.
"""

from __future__ import annotations

import math

from ..errors import DiagnosticSink
from . import ast
from .check_rules import check_expr, other_kind
from .check_terms import Scope
from .names import did_you_mean
from .vocabulary import MAX_GAP_TICKS

# What each kind of claim names: (field, kind of declaration, the scope table's attribute).
_TARGETS = {"bound": "outputs", "range": "outputs", "monotone": "outputs", "slope": "outputs",
            "never": "events", "after": "events"}
_SINGULAR = {"outputs": "output", "inputs": "input", "events": "event", "counters": "counter"}
_CODES = {"outputs": "unknown-variable", "inputs": "unknown-variable", "events": "unknown-event",
          "counters": "unknown-counter"}


def _name(name: str, span, table: str, scope: Scope, sink: DiagnosticSink, what: str) -> bool:
    """Whether `name` is declared in scope.`table`; else an error at `span`."""
    pool = getattr(scope, table)
    if name in pool:
        return True
    kind = _SINGULAR[table]
    hint = did_you_mean(name, pool) or other_kind(name, scope)
    if hint is None and kind == "output" and name in scope.inputs:
        hint = f"'{name}' is an input: {what} an output"
    sink.error(_CODES[table], f"unknown {kind} '{name}' in a property", span,
               hint or f"{what} {'an' if kind[0] in 'aeiou' else 'a'} {kind}")
    return False


def check_expects(ruleset: ast.RuleSet, scope: Scope, sink: DiagnosticSink) -> None:
    names: dict[str, ast.Expect] = {}
    for e in ruleset.expects:
        if e.name is not None:
            if e.name in names:
                sink.error("duplicate-property", f"property '{e.name}' is declared twice (first "
                           f"at line {names[e.name].span.line})", e.span)
            else:
                names[e.name] = e
        table = _TARGETS[e.kind]
        _name(e.target, e.target_span, table, scope, sink,
              "the claim is about" if table == "outputs" else "the claim names")
        if e.wrt is not None:
            _name(e.wrt, e.wrt_span, "inputs", scope, sink, "the claim varies")
        if e.counter is not None:
            _name(e.counter, e.counter_span, "counters", scope, sink, "'after N NAME' counts with")
        if e.premise is not None:
            check_expr(e.premise, scope, sink, set())
        _numbers(e, sink)


def _what(e: ast.Expect) -> str:
    return f"property '{e.name}'" if e.name else f"the property at line {e.span.line}"


def _numbers(e: ast.Expect, sink: DiagnosticSink) -> None:
    if e.value is not None and not math.isfinite(e.value):
        sink.error("non-finite", f"the bound of {_what(e)} is not a finite number",
                   e.span, "numbers must be finite (1e308 is the largest)")
    if e.kind == "bound" and e.op == "==":
        sink.error("bad-comparison", f"{_what(e)} compares an output with '=='",
                   e.span, "an output is a real number: bound it with < <= > >=, or use "
                   "'in [lo, hi]'")
    if e.kind == "slope":
        if e.op not in ("<=", "<"):
            sink.error("bad-comparison", f"{_what(e)} bounds a slope with '{e.op}'",
                       e.span, "a slope bound reads |dY/dX| <= K")
        elif e.value is not None and math.isfinite(e.value) and e.value < 0:
            sink.error("bad-bound", f"slope bound {e.value} of {_what(e)} is negative",
                       e.span, "|dY/dX| is never below 0")
    if e.kind == "range" and e.range is not None and e.range.lo > e.range.hi:
        sink.error("empty-range", f"range [{e.range.lo}, {e.range.hi}] of {_what(e)} "
                   "is empty", e.range.span, "write the lower end first")
    if e.kind == "after":
        if e.count is not None and e.count < 1:
            sink.error("bad-count", f"{_what(e)} waits for {e.count} counts",
                       e.counter_span, "'after N NAME' needs N >= 1")
        if e.ticks is not None and not 1 <= e.ticks <= MAX_GAP_TICKS:
            sink.error("bad-ticks", f"'within {e.ticks} ticks' of {_what(e)} is not in "
                       f"[1, {MAX_GAP_TICKS}]", e.span)
