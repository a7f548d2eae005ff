"""Checks of blocks, rules, premises, conclusions and counters; chaining cycles; usage."""

from __future__ import annotations

import math
from itertools import pairwise

from ..errors import DiagnosticSink
from . import ast
from .check_activation import check_activation
from .check_terms import Scope
from .names import closest_keyword, did_you_mean
from .vocabulary import HEDGES, MAX_GAP_TICKS


def swallowed_declaration(name: str, scope: Scope) -> str | None:
    """A hint where `name` follows a typo of `fact`/`event` among the labels of a uniform
    term set: `uniform` takes every name after it, so `fcat hot` on the next line is two
    labels, not a declaration."""
    for ts in scope.termsets.values():
        labels = ts.partition.labels if ts.partition else ()
        for before, label in pairwise(labels):
            keyword = closest_keyword(before, ("fact", "event")) if label == name else None
            if keyword is not None:
                return (f"'{before} {name}' reads as two labels of term set '{ts.name}' (line "
                        f"{ts.span.line}): did you mean '{keyword} {name}'?")
    return None


def other_kind(name: str, scope: Scope) -> str | None:
    """How a premise uses `name`, declared as something it was not used as."""
    if name in scope.inputs:
        return f"'{name}' is an input: write '{name} is TERM'"
    if name in scope.outputs:
        return f"'{name}' is an output: premises read inputs, facts and counters"
    if name in scope.facts:
        return f"'{name}' is a fact: a fact is used alone, 'if {name} then ...'"
    if name in scope.counters:
        return f"'{name}' is a counter: compare it, e.g. '{name} >= 3'"
    if name in scope.events:
        return f"'{name}' is an event: events are raised, not read"
    return None


def hedge_hint(node: ast.Is) -> str | None:
    """`x is vry then`: the term looks like a hedge, which needs a term after it."""
    hedge = closest_keyword(node.term, HEDGES) if node.term else None
    return (f"'{node.term}' looks like the hedge '{hedge}', which comes before a term: "
            f"'{node.var} is {hedge} TERM'") if hedge else None


def check_expr(expr, scope: Scope, sink: DiagnosticSink, used: set[tuple[str, str | None]]) -> None:
    for node in ast.walk(expr):
        if isinstance(node, ast.Is):
            if node.var not in scope.inputs:
                if node.var in scope.outputs:
                    sink.error("output-in-premise", f"output '{node.var}' cannot be a premise",
                               node.span, "premises read inputs, facts and counters")
                elif node.var in scope.facts:
                    sink.error("term-on-fact", f"'{node.var}' is a fact and takes no term",
                               node.span, f"a fact is used alone: 'if {node.var} then ...'")
                else:
                    hint = other_kind(node.var, scope) or did_you_mean(node.var, scope.inputs)
                    sink.error("unknown-variable", f"unknown input '{node.var}'", node.span, hint)
                continue
            used.add((node.var, node.term))
            if node.term is not None and node.term not in scope.terms.get(node.var, {}):
                sink.error("unknown-term", f"'{node.var}' has no term '{node.term}'", node.span,
                           did_you_mean(node.term, scope.terms.get(node.var, {}))
                           or hedge_hint(node))
        elif isinstance(node, ast.FactRef):
            used.add((node.name, None))
            if node.name not in scope.facts:
                names = {**scope.variables, **scope.facts, **scope.counters}  # only on error
                hint = (other_kind(node.name, scope) or did_you_mean(node.name, names)
                        or swallowed_declaration(node.name, scope))
                sink.error("unknown-fact", f"unknown fact '{node.name}'", node.span, hint)
        elif isinstance(node, ast.CounterCmp):
            if node.counter not in scope.counters:
                sink.error("unknown-counter", f"unknown counter '{node.counter}'", node.span,
                           other_kind(node.counter, scope)
                           or did_you_mean(node.counter, scope.counters))


def check_conclusion(c: ast.Conclusion, scope: Scope, sink: DiagnosticSink) -> None:
    if c.target in scope.outputs:
        if c.term is None:
            sink.error("missing-term", f"conclusion on output '{c.target}' needs a term", c.span,
                       f"write '{c.target} is TERM'")
        elif c.term not in scope.terms.get(c.target, {}):
            sink.error("unknown-term", f"'{c.target}' has no term '{c.term}'", c.span,
                       did_you_mean(c.term, scope.terms.get(c.target, {})))
    elif c.target in scope.facts or c.target in scope.events:
        if c.term is not None:
            what = "term or hedge" if c.hedges else "term"
            sink.error("term-on-fact", f"'{c.target}' is a fact or event and takes no {what}",
                       c.span, f"write just '{c.target}'")
    elif c.target in scope.inputs:
        sink.error("input-as-conclusion", f"input '{c.target}' cannot be concluded", c.span)
    else:
        code = "unknown-variable" if c.term is not None else "unknown-fact"
        kind = "output" if c.term is not None else "fact or event"
        pool = scope.outputs if c.term is not None else {**scope.facts, **scope.events}
        hint = (f"'{c.target}' is a counter: it counts a rule, no rule concludes it"
                if c.target in scope.counters else did_you_mean(c.target, pool)
                or (swallowed_declaration(c.target, scope) if c.term is None else None))
        sink.error(code, f"unknown {kind} '{c.target}'", c.span, hint)


def check_blocks(ruleset: ast.RuleSet, scope: Scope, sink: DiagnosticSink, used) -> None:
    blocks, numbers, names = set(), {}, {}
    for block in ruleset.blocks:
        if block.name in blocks:
            sink.error("duplicate-block", f"block '{block.name}' is declared twice", block.span)
        blocks.add(block.name)
        check_activation(block, ruleset, sink)
        for rule in block.rules:
            for key, table in ((rule.number, numbers), (rule.name, names)):
                if key is None:
                    continue
                if key in table:
                    sink.error("duplicate-rule", f"rule '{key}' is defined twice (first at "
                               f"line {table[key].span.line})", rule.span)
                else:
                    table[key] = rule
            if rule.weight is not None and math.isfinite(rule.weight) and \
                    not 0 <= rule.weight <= 1:
                sink.error("bad-weight", f"weight {rule.weight} of rule {rule.label} is outside "
                           "[0, 1]", rule.span)
            check_expr(rule.premise, scope, sink, used)
            for c in rule.conclusions:
                check_conclusion(c, scope, sink)
    for counter in ruleset.counters:
        table = numbers if isinstance(counter.rule, int) else names
        if counter.rule not in table:
            sink.error("unknown-rule", f"counter '{counter.name}' counts rule {counter.rule}, which "
                       "does not exist", counter.span, did_you_mean(str(counter.rule), map(str, table)))
        if math.isfinite(counter.threshold) and not 0 < counter.threshold <= 1:
            sink.error("bad-threshold", f"threshold {counter.threshold} of '{counter.name}' is "
                       "outside (0, 1]", counter.span)
        rearm = counter.rearm
        if rearm is not None and math.isfinite(rearm) and math.isfinite(counter.threshold) and \
                not 0 <= rearm <= counter.threshold:
            sink.error("bad-rearm", f"re-arm level {rearm} of '{counter.name}' is outside "
                       f"[0, {counter.threshold}]", counter.span,
                       "the counter re-arms when the rule falls below it: 0 <= rearm <= above")
        check_gap(counter, sink)
        check_repeat(counter, sink)
        if counter.reset is not None:
            check_expr(counter.reset, scope, sink, used)
    for event in ruleset.events:
        if math.isfinite(event.threshold) and not 0 < event.threshold <= 1:
            sink.error("bad-threshold", f"threshold {event.threshold} of '{event.name}' is outside "
                       "(0, 1]", event.span)


def check_gap(counter: ast.CounterDecl, sink: DiagnosticSink) -> None:
    """`gap N ticks`: N a whole number in [0, MAX_GAP_TICKS] (non-finite: check_finite's)."""
    _check_ticks(counter, "gap", 0, sink, "the gap counts kernel calls, e.g. 'gap 50 ticks'")


def check_repeat(counter: ast.CounterDecl, sink: DiagnosticSink) -> None:
    """`repeat N ticks`: N a whole number in [1, MAX_GAP_TICKS] (non-finite: check_finite's)."""
    _check_ticks(counter, "repeat", 1, sink,
                 "a rule held on counts again every N kernel calls, e.g. 'repeat 200 ticks'")


def _check_ticks(counter: ast.CounterDecl, clause: str, lo: int, sink: DiagnosticSink,
                 hint: str) -> None:
    n = getattr(counter, clause)
    if n is None or (isinstance(n, float) and not math.isfinite(n)):
        return
    if not isinstance(n, int) or not lo <= n <= MAX_GAP_TICKS:
        sink.error(f"bad-{clause}", f"{clause} {n} of '{counter.name}' is not a whole number of "
                   f"ticks in [{lo}, {MAX_GAP_TICKS}]", getattr(counter, f"{clause}_span"), hint)


def fact_graph(ruleset: ast.RuleSet, scope: Scope) -> dict[str, set[str]]:
    """fact -> facts its concluding rules read (an edge means 'needs')."""
    graph: dict[str, set[str]] = {f: set() for f in scope.facts}
    for rule in ruleset.rules:
        reads = ast.facts_read(rule.premise)
        for c in rule.conclusions:
            if c.target in graph:
                graph[c.target] |= reads & graph.keys()
    return graph


def check_cycles(ruleset: ast.RuleSet, scope: Scope, sink: DiagnosticSink) -> None:
    """Report each chaining cycle once, as a path, at the first fact of the cycle."""
    graph = fact_graph(ruleset, scope)
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    reported: set[frozenset] = set()
    for root in graph:
        if state.get(root):
            continue
        path, stack = [], [(root, iter(sorted(graph[root])))]
        state[root] = 1
        path.append(root)
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                stack.pop()
                path.pop()
                state[node] = 2
            elif state.get(child) == 1:
                cycle = path[path.index(child):] + [child]
                if frozenset(cycle) not in reported:
                    reported.add(frozenset(cycle))
                    sink.error("fact-cycle", "facts conclude each other in a cycle: "
                               + " -> ".join(cycle), scope.facts[child].span,
                               "a fact must not depend on itself; use a counter for memory")
            elif not state.get(child):
                state[child] = 1
                path.append(child)
                stack.append((child, iter(sorted(graph[child]))))


def check_usage(ruleset: ast.RuleSet, scope: Scope, sink: DiagnosticSink, used) -> None:
    concluded = {c.target for r in ruleset.rules for c in r.conclusions}
    concluded_terms = {(c.target, c.term) for r in ruleset.rules for c in r.conclusions}
    for name, decl in {**scope.facts, **scope.events}.items():
        if name not in concluded:
            kind = "fact" if name in scope.facts else "event"
            sink.error("never-concluded", f"{kind} '{name}' is never concluded by a rule", decl.span,
                       f"add a rule 'if ... then {name}', or remove it")
    used_vars = {v for v, _ in used}
    for name, decl in scope.facts.items():
        if name not in used_vars:
            sink.warning("unused-fact", f"fact '{name}' is never used in a premise", decl.span)
    for name, var in scope.inputs.items():
        if name not in used_vars:
            sink.warning("unused-input", f"input '{name}' is never used", var.span)
    for var in list(scope.inputs.values()) + list(scope.outputs.values()):
        pairs = used if var.name in scope.inputs else concluded_terms
        for term in var.terms:
            if (var.name, term.name) not in pairs:
                sink.warning("unused-term", f"term '{term.name}' of '{var.name}' is never used",
                             term.span)
    for ts in ruleset.termsets:
        users = [v for v in scope.variables.values() if ts.name in v.uses]
        labels = (ts.partition.labels if ts.partition else ()) + tuple(t.name for t in ts.terms)
        for label in dict.fromkeys(labels):
            if not any((v.name, label) in used or (v.name, label) in concluded_terms for v in users):
                sink.warning("unused-term", f"term '{label}' of term set '{ts.name}' is never used",
                             ts.span)
        if not users:
            sink.warning("unused-termset", f"term set '{ts.name}' is used by no variable", ts.span)
