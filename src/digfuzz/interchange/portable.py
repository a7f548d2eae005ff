"""A checked ruleset made ready for a format that knows only variables, terms and rules:
term sets expanded, and (with `strip_runtime`) what the machine side adds taken off.

Without `strip_runtime`, every construct a foreign format lacks (machine, sensor and drives
bindings, sensor scales, roles, facts, events, counters, properties) is an error naming it.
With it, the kernel's outputs are kept exactly: bindings, scales and roles do not reach
the kernel (it computes in universe units), facts are written into the premises that read
them where that is exact, event conclusions and the rules that conclude only events go, and
a counter that an output's rule reads is an error (its count is state no format holds).
"""

from __future__ import annotations

import dataclasses

from ..dsl import ast
from ..dsl.expand import expand
from ..errors import Diagnostic
from ..span import NO_SPAN, Span
from .common import InterchangeError, fail

MAX_INLINED_ATOMS = 10_000  # premise leaves after writing facts into premises


def runtime_constructs(rs: ast.RuleSet) -> list[tuple[str, Span]]:
    """(what, where) of every construct that is not a plain fuzzy system."""
    found: list[tuple[str, Span]] = []
    if rs.machine is not None:
        found.append((f"machine binding 'machine {rs.machine.name}'", rs.machine.span))
    for r in rs.roles:
        found.append((f"role '{r.role} = {r.target}'", r.span))
    for v in rs.inputs:
        if v.sensor:
            found.append((f"sensor binding 'sensor {v.sensor}' of input '{v.name}'", v.sensor_span))
        if v.scale is not None:
            found.append((f"sensor scale 'from [...]' of input '{v.name}'", v.scale.span))
    for v in rs.outputs:
        if v.drives:
            found.append((f"channel binding 'drives {v.drives}' of output '{v.name}'", v.drives_span))
        if v.scale is not None:
            found.append((f"scale 'from [...]' of output '{v.name}'", v.scale.span))
    found += [(f"fact '{f.name}'", f.span) for f in rs.facts]
    found += [(f"event '{e.name}'", e.span) for e in rs.events]
    found += [(f"counter '{c.name}'", c.span) for c in rs.counters]
    found += [(f"property '{e.label}'", e.span) for e in rs.expects]
    return found


def refuse_runtime(rs: ast.RuleSet, fmt: str) -> None:
    found = runtime_constructs(rs)
    if found:
        hint = "--strip-runtime exports the fuzzy part (docs/interchange.md)"
        raise InterchangeError([Diagnostic("error", f"{fmt} has no {what}", span or NO_SPAN, hint,
                                           "export-unsupported") for what, span in found])


def _substitute(expr: ast.Expr, facts: dict[str, ast.Expr]) -> ast.Expr:
    """expr with every fact premise replaced by its definition (definitions are fact-free)."""
    if isinstance(expr, ast.FactRef):
        return facts[expr.name]
    if isinstance(expr, ast.Not):
        return ast.Not(_substitute(expr.operand, facts), expr.span)
    if isinstance(expr, (ast.And, ast.Or)):
        return type(expr)(tuple(_substitute(e, facts) for e in expr.operands), expr.span)
    return expr


def _reads(expr: ast.Expr, kind) -> list:
    out, stack = [], [expr]
    while stack:
        node = stack.pop()
        if isinstance(node, kind):
            out.append(node)
        elif isinstance(node, ast.Not):
            stack.append(node.operand)
        elif isinstance(node, (ast.And, ast.Or)):
            stack.extend(node.operands)
    return out


def _size(expr: ast.Expr) -> int:
    return len(_reads(expr, (ast.Is, ast.FactRef, ast.CounterCmp)))


def inline_facts(rs: ast.RuleSet) -> dict[str, ast.Expr]:
    """Each fact as a premise of inputs alone, where that gives the same degree bit for bit:
    its rules have weight 1 and it has one rule, or the aggregation is the `or` operator
    (S_agg of premises = their disjunction)."""
    written = {s.key: s.value for s in rs.operators}
    same_fold = written.get("aggregation", "max") == written.get("or", "max")
    rules_of: dict[str, list[ast.Rule]] = {f.name: [] for f in rs.facts}
    for r in rs.rules:
        for c in r.conclusions:
            if c.target in rules_of:
                rules_of[c.target].append(r)
    defined: dict[str, ast.Expr] = {}
    pending = dict(rules_of)
    while pending:
        ready = [f for f, rules in pending.items()
                 if all(d.name in defined for r in rules for d in _reads(r.premise, ast.FactRef))]
        if not ready:  # the checker refuses fact cycles; a ruleset built in code may not
            raise fail("export-unsupported", "facts conclude each other in a cycle")
        for f in ready:
            rules = pending.pop(f)
            decl = next(d for d in rs.facts if d.name == f)
            if not rules:
                raise fail("export-unsupported", f"fact '{f}' is concluded by no rule, so it is "
                           "always 0: no format can say so", decl.span)
            for r in rules:
                if r.weight is not None and r.weight != 1.0:
                    raise fail("export-unsupported", f"fact '{f}' is concluded with weight "
                               f"{r.weight} by rule {r.label}: a weighted fact cannot be written "
                               "into the premises that read it", r.span)
            if len(rules) > 1 and not same_fold:
                raise fail("export-unsupported", f"fact '{f}' is concluded by {len(rules)} rules "
                           "and the aggregation is not the 'or' operator: it is no disjunction "
                           "of their premises", decl.span)
            premises = [_substitute(r.premise, defined) for r in rules]
            defined[f] = premises[0] if len(premises) == 1 else ast.Or(tuple(premises), decl.span)
            if _size(defined[f]) > MAX_INLINED_ATOMS:
                raise fail("export-unsupported", f"fact '{f}' written into premises would take "
                           f"more than {MAX_INLINED_ATOMS} terms", decl.span)
    return defined


def plain(v: ast.InputVar | ast.OutputVar):
    """The variable without its binding and sensor scale (the kernel reads neither)."""
    binding = {"sensor": None} if isinstance(v, ast.InputVar) else {"drives": None}
    return dataclasses.replace(v, scale=None, unit=None, **binding)


def strip_runtime(rs: ast.RuleSet) -> ast.RuleSet:
    facts = inline_facts(rs)
    drop = {f.name for f in rs.facts} | {e.name for e in rs.events}
    blocks = []
    for b in rs.blocks:
        rules = []
        for r in b.rules:
            kept = tuple(c for c in r.conclusions if c.target not in drop)
            if not kept:
                continue
            for cmp in _reads(r.premise, ast.CounterCmp):
                raise fail("export-unsupported", f"rule {r.label} concludes an output and reads "
                           f"counter '{cmp.counter}', whose count is state no format holds",
                           cmp.span)
            rules.append(dataclasses.replace(r, premise=_substitute(r.premise, facts),
                                             conclusions=kept))
        blocks.append(dataclasses.replace(b, rules=tuple(rules)))
    return dataclasses.replace(
        rs, machine=None, roles=(), facts=(), events=(), counters=(), expects=(),
        inputs=tuple(plain(v) for v in rs.inputs), outputs=tuple(plain(v) for v in rs.outputs),
        blocks=tuple(b for b in blocks if b.rules))


_DUAL = {("min", "max")}  # De Morgan holds bit for bit: 1 - max(a, b) == min(1 - a, 1 - b)


def negation_normal(expr: ast.Expr, and_op: str, or_op: str, fmt: str) -> ast.Expr:
    """`not` only on terms (as the hedge `not`), which every format can write."""
    if isinstance(expr, ast.Not):
        inner = expr.operand
        if isinstance(inner, ast.Is):
            return dataclasses.replace(inner, hedges=("not",) + inner.hedges)
        if isinstance(inner, ast.Not):
            return _negate_twice(inner, and_op, or_op, fmt, expr.span)
        if isinstance(inner, (ast.And, ast.Or)):
            if (and_op, or_op) not in _DUAL:
                raise fail("export-unsupported", f"{fmt} negates terms only, and 'not (...)' over "
                           f"'{'and' if isinstance(inner, ast.And) else 'or'}' is exact to rewrite "
                           f"only with and = min, or = max (here {and_op}, {or_op})", expr.span)
            flipped = ast.Or if isinstance(inner, ast.And) else ast.And
            return flipped(tuple(negation_normal(ast.Not(e, expr.span), and_op, or_op, fmt)
                                 for e in inner.operands), inner.span)
        return expr
    if isinstance(expr, (ast.And, ast.Or)):
        return type(expr)(tuple(negation_normal(e, and_op, or_op, fmt) for e in expr.operands),
                          expr.span)
    return expr


def _negate_twice(inner: ast.Not, and_op, or_op, fmt, span) -> ast.Expr:
    """not not e: exact only on a term (two `not` hedges compute 1 - (1 - mu) as digfuzz does)."""
    body = negation_normal(inner, and_op, or_op, fmt)
    if isinstance(body, ast.Is):
        return dataclasses.replace(body, hedges=("not",) + body.hedges)
    raise fail("export-unsupported", f"{fmt} negates terms only: 'not not (...)' over a compound "
               "premise", span)


ACTIVATION_FORMATS = ("FLL",)  # the formats with activation methods other than general


def refuse_activation(rs: ast.RuleSet, fmt: str) -> None:
    found = [b for b in rs.blocks if b.activation is not None
             and b.activation.method != "general"] if fmt not in ACTIVATION_FORMATS else []
    if found:
        raise InterchangeError([Diagnostic(
            "error", f"{fmt} has no activation method: block '{b.name}' has activation "
            f"{b.activation.method}", b.activation.span or NO_SPAN,
            "every rule of a block is triggered there (fuzzylite's General)", "export-unsupported")
            for b in found])


def prepare(rs: ast.RuleSet, fmt: str, strip: bool) -> ast.RuleSet:
    """The ruleset a writer of `fmt` consumes: expanded, plain, premises in negation normal form."""
    rs = expand(rs)
    refuse_activation(rs, fmt)
    rs = strip_runtime(rs) if strip else (refuse_runtime(rs, fmt) or rs)
    written = {s.key: s.value for s in rs.operators}
    and_op, or_op = str(written.get("and", "min")), str(written.get("or", "max"))
    blocks = tuple(dataclasses.replace(b, rules=tuple(
        dataclasses.replace(r, premise=negation_normal(r.premise, and_op, or_op, fmt))
        for r in b.rules)) for b in rs.blocks)
    return dataclasses.replace(rs, blocks=blocks)
