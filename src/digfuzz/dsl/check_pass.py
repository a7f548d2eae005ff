"""The checker: one pass over a parsed RuleSet that reports every problem it finds.

(Named check_pass, not check: a submodule called `check` would shadow the
`digfuzz.dsl.check` function once imported.)

Declarations first (names, operators, universes, terms), then rules (references,
conclusions, counters, chaining cycles), then usage warnings; the grid analysis
(never-firing rules, coverage) runs only when everything before it is error-free,
since it evaluates the terms. Numbers no kernel can use as written are check_numbers'.
Units, and the contract with a machine when one is known, are check_contract's; they run
last, so that a missing binding never hides a coverage warning.
Every Diagnostic has a stable `code`; docs/language.md lists them all with an example
message. `check` keeps the first MAX_PER_CODE of each code and sums up the rest in one
diagnostic (a file with 2000 unused labels prints 12, not 2000); `check_all` keeps all.
"""

from __future__ import annotations

from collections import Counter

from ..errors import Diagnostic, DiagnosticSink, SemanticError
from . import ast
from .check_contract import check_machine, check_units
from .check_formulas import check_formulas
from .check_coverage import GridAnalysis
from .check_numbers import check_float32, check_output_range, check_subnormal
from .check_props import check_expects
from .check_rules import check_blocks, check_cycles, check_usage
from .check_terms import (
    check_finite, check_operators, check_output, check_sugeno_aggregation, check_termsets,
    check_tsukamoto, check_universe, declare_names, output_kind, variable_terms,
)
from .limits import MAX_DEPTH

MAX_PER_CODE = 10  # diagnostics shown per (severity, code); the rest become one summary


def check(ruleset: ast.RuleSet, machine=None) -> list[Diagnostic]:
    """Every problem, in source order, at most MAX_PER_CODE of one code (group_repeated).
    ``machine`` (a profile name or a contract.MachineProfile) checks the contract with that
    machine; without it, with the machine of the ruleset's `machine` line, if any."""
    return group_repeated(check_all(ruleset, machine))


def check_depth(ruleset: ast.RuleSet, sink: DiagnosticSink) -> None:
    """`not`/`and`/`or` nesting within MAX_DEPTH (an explicit stack). The parser refuses
    deeper text already (limits.check_depth); this holds ASTs built in Python to the same
    bound, so the recursive walks after the checker (grid analysis, lowering, explain)
    stay shallow."""
    exprs = [(r.premise, r.span) for r in ruleset.rules]
    exprs += [(c.reset, c.span) for c in ruleset.counters if c.reset is not None]
    exprs += [(e.premise, e.span) for e in ruleset.expects if e.premise is not None]
    for expr, span in exprs:
        stack = [(expr, 0)]
        while stack:
            node, depth = stack.pop()
            if isinstance(node, (ast.Not, ast.And, ast.Or)):
                depth += 1
                if depth > MAX_DEPTH:
                    sink.error("limit-depth", f"expression nested more than {MAX_DEPTH} levels "
                               "deep", node.span if node.span.line > 0 else span)
                    break
                stack.extend((e, depth) for e in (
                    (node.operand,) if isinstance(node, ast.Not) else node.operands))


def check_all(ruleset: ast.RuleSet, machine=None) -> list[Diagnostic]:
    """Every diagnostic, in source order, none grouped."""
    sink = DiagnosticSink()
    check_depth(ruleset, sink)
    if sink.errors:
        return list(sink.items)
    check_finite(ruleset, sink)
    check_subnormal(ruleset, sink)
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
        check_output_range(var, kind, sink)
        check_tsukamoto(var, scope.terms[var.name], sink)
    check_sugeno_aggregation(ruleset, scope.kinds, sink)
    check_formulas(ruleset, sink)
    check_float32(ruleset, sink, scope.kinds)
    used: set = set()
    check_blocks(ruleset, scope, sink, used)
    check_cycles(ruleset, scope, sink)
    check_usage(ruleset, scope, sink, used)
    check_expects(ruleset, scope, sink)
    if not sink.errors:
        analysis = GridAnalysis(ruleset, scope)
        analysis.never_fires(sink)
        if not sink.errors:
            analysis.coverage(sink)
    sink.items += check_units(ruleset)
    sink.items += check_machine(ruleset, machine)
    return sorted(sink.items, key=lambda d: (d.span.file, d.span.line, d.span.col))


def group_repeated(diagnostics: list[Diagnostic], keep: int = MAX_PER_CODE) -> list[Diagnostic]:
    """The first `keep` diagnostics of each (severity, code), then, at the place of the
    first one left out, one summary of the same severity (code `more-diagnostics`):
    "… and 1990 more 'unused-term' warnings". 2000 unused labels print 11 diagnostics,
    not 2000 (each with its source line)."""
    total = Counter((d.severity, d.code) for d in diagnostics)
    seen: Counter = Counter()
    out = []
    for d in diagnostics:
        key = (d.severity, d.code)
        seen[key] += 1
        if seen[key] <= keep:
            out.append(d)
        elif seen[key] == keep + 1:
            more = total[key] - keep
            plural = "s" if more > 1 else ""
            out.append(Diagnostic(d.severity, f"… and {more} more '{d.code}' {d.severity}{plural}",
                                  d.span, "not shown: fix the ones above and check again",
                                  "more-diagnostics"))
    return out


def raise_on_errors(diagnostics: list[Diagnostic], sources: dict[str, str]) -> None:
    """Raise one SemanticError carrying every error (warnings never raise)."""
    errors = [d for d in diagnostics if d.severity == "error"]
    if errors:
        files = {d.span.file for d in errors}
        source = sources.get(files.pop()) if len(files) == 1 else None
        raise SemanticError(errors, source)
