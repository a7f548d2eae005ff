"""The checker: one pass over a parsed RuleSet that reports every problem it finds.

(Named check_pass, not check: a submodule called `check` would shadow the
`digfuzz.dsl.check` function once imported.)

Declarations first (names, operators, universes, terms), then rules (references,
conclusions, counters, chaining cycles), then usage warnings; the grid analysis
(never-firing rules, coverage) runs only when everything before it is error-free,
since it evaluates the terms. Every Diagnostic has a stable `code`; docs/language.md
lists them all with an example message.
"""

from __future__ import annotations

from ..errors import Diagnostic, DiagnosticSink, SemanticError
from . import ast
from .check_coverage import check_coverage, check_never_fires
from .check_rules import check_blocks, check_cycles, check_usage
from .check_terms import (
    check_finite, check_operators, check_output, check_termsets, check_universe,
    declare_names, output_kind, variable_terms,
)


def check(ruleset: ast.RuleSet) -> list[Diagnostic]:
    sink = DiagnosticSink()
    check_finite(ruleset, sink)
    scope = declare_names(ruleset, sink)
    check_operators(ruleset, sink)
    n_inputs = len(ruleset.inputs)
    check_termsets(ruleset, n_inputs, sink)
    settings = {s.key: s.value for s in ruleset.operators}
    for var in ruleset.inputs + ruleset.outputs:
        check_universe(var, sink)
        scope.terms[var.name] = variable_terms(var, scope, n_inputs, sink)
    for var in ruleset.outputs:
        kind = output_kind(var, scope.terms[var.name], sink)
        scope.kinds[var.name] = kind
        check_output(var, kind, settings.get("defuzzifier"), sink)
    used: set = set()
    check_blocks(ruleset, scope, sink, used)
    check_cycles(ruleset, scope, sink)
    check_usage(ruleset, scope, sink, used)
    if not sink.errors:
        check_never_fires(ruleset, scope, sink)
    if not sink.errors:
        check_coverage(ruleset, scope, sink)
    return sorted(sink.items, key=lambda d: (d.span.file, d.span.line, d.span.col))


def raise_on_errors(diagnostics: list[Diagnostic], sources: dict[str, str]) -> None:
    """Raise one SemanticError carrying every error (warnings never raise)."""
    errors = [d for d in diagnostics if d.severity == "error"]
    if errors:
        files = {d.span.file for d in errors}
        source = sources.get(files.pop()) if len(files) == 1 else None
        raise SemanticError(errors, source)
