"""fuzzylite's chained engines: a premise `Power is LOW` where Power is an output reads the
degree of LOW in Power's set aggregated so far in this evaluation (the rules before it, in
block order; the output's aggregation over their degrees after weight and conclusion
hedges). That comes in as a digfuzz fact, `Power_is_LOW`, which every rule concluding
`Power is LOW` also concludes, so it has the same degree wherever every such rule comes
before the first rule reading it; where one comes after (or a rule reads its own
conclusion), fuzzylite's answer depends on the order and the read is refused by name."""

from __future__ import annotations

import dataclasses

from ..dsl import ast
from ..errors import Diagnostic
from .build import is_sugeno
from .common import fail


def _taken(rs: ast.RuleSet) -> set[str]:
    names = {rs.name} | {b.name for b in rs.blocks} | {f.name for f in rs.facts}
    for v in rs.inputs + rs.outputs:
        names |= {v.name} | {t.name for t in v.terms}
    return names | {e.name for e in rs.events} | {c.name for c in rs.counters}


def _fresh(base: str, taken: set[str]) -> str:
    name, k = base, 2
    while name in taken:
        name, k = f"{base}_{k}", k + 1
    taken.add(name)
    return name


def _reads(rs: ast.RuleSet, outputs) -> dict[tuple[str, str], tuple[int, ast.Is]]:
    """(output, term) -> (index of the first rule reading it, that premise), in rule order."""
    found: dict[tuple[str, str | None], tuple[int, ast.Is]] = {}
    for i, rule in enumerate(rs.rules):
        for node in ast.walk(rule.premise):
            if isinstance(node, ast.Is) and node.var in outputs:
                found.setdefault((node.var, node.term), (i, node))
    return found


def _refuse(what: str, message: str, span, source: str):
    return fail("unsupported", message, span, f"unsupported: {what}", source)


def _check_read(key, first, node: ast.Is, rs: ast.RuleSet, outputs, source: str) -> None:
    out, term = key
    var = outputs[out]
    if term is None or term not in {t.name for t in var.terms}:
        raise _refuse("an output read by a rule (a chained engine)", f"'{out} is "
                      f"{term or 'any'}' in a premise: a chained read names a term of the output",
                      node.span, source)
    if any(h != "not" for h in node.hedges):
        raise _refuse("a hedge on an output read by a rule", f"'{out} is "
                      f"{' '.join(node.hedges)} {term}': the degree of an output's term comes "
                      "in as a fact, which takes no hedge but 'not'", node.span, source)
    written = {s.key for s in rs.operators}
    if is_sugeno(var.terms) and "aggregation" not in written:
        raise _refuse("a Sugeno output read by a rule", f"'{out} is {term}': the rules of the "
                      f"Sugeno output '{out}' add up, and digfuzz's facts take the Mamdani "
                      "aggregation", node.span, source)
    methods = [b.activation.method if b.activation else "general"
               for b in rs.blocks for _ in b.rules]
    for j, rule in enumerate(rs.rules):
        for c in rule.conclusions:
            if (c.target, c.term) != key:
                continue
            if methods[j] != "general":
                raise _refuse("an output read by a rule, concluded under an activation method",
                              f"'{out} is {term}' is read by a rule and concluded here under "
                              f"activation {methods[j]}: a fact is concluded in a general block",
                              c.span, source)
            if j >= first:
                line = rs.rules[first].span.line
                raise _refuse("an output read before a rule concludes it",
                              f"rule at line {rule.span.line} concludes '{out} is {term}', "
                              f"which the rule at line {line} reads before it: fuzzylite "
                              "reads the set aggregated so far, so the order decides",
                              c.span, source)
            if c.hedges:
                raise _refuse("a hedged conclusion on an output read by a rule",
                              f"'{out} is {' '.join(c.hedges)} {term}' is read by a rule: a "
                              "fact takes no hedge", c.span, source)


def _premise(expr: ast.Expr, facts: dict[tuple[str, str], str]) -> ast.Expr:
    if isinstance(expr, ast.Is) and (expr.var, expr.term) in facts:
        node: ast.Expr = ast.FactRef(facts[(expr.var, expr.term)], expr.span)
        for _ in expr.hedges:  # only `not` (checked)
            node = ast.Not(node, expr.span)
        return node
    if isinstance(expr, ast.Not):
        return ast.Not(_premise(expr.operand, facts), expr.span)
    if isinstance(expr, (ast.And, ast.Or)):
        return type(expr)(tuple(_premise(e, facts) for e in expr.operands), expr.span)
    return expr


def _rule(rule: ast.Rule, facts: dict[tuple[str, str], str]) -> ast.Rule:
    conclusions: list[ast.Conclusion] = []
    for c in rule.conclusions:
        conclusions.append(c)
        if (c.target, c.term) in facts:
            conclusions.append(ast.Conclusion(facts[(c.target, c.term)], None, c.span))
    return dataclasses.replace(rule, premise=_premise(rule.premise, facts),
                               conclusions=tuple(conclusions))


def chain_outputs(rs: ast.RuleSet, source: str, notes: list[Diagnostic]) -> ast.RuleSet:
    """rs with every (output, term) a premise reads as a fact its concluding rules conclude."""
    outputs = {o.name: o for o in rs.outputs}
    reads = _reads(rs, outputs)
    if not reads:
        return rs
    for key, (first, node) in reads.items():
        _check_read(key, first, node, rs, outputs, source)
    taken = _taken(rs)
    facts = {key: _fresh(f"{key[0]}_is_{key[1]}", taken) for key in reads}
    for key, (_, node) in reads.items():
        notes.append(Diagnostic(
            "warning", f"'{key[0]} is {key[1]}' read by a rule (a chained engine) comes in as the "
            f"fact '{facts[key]}', concluded by every rule that concludes '{key[0]} is "
            f"{key[1]}'", node.span, None, "import-chained"))
    blocks = tuple(dataclasses.replace(b, rules=tuple(_rule(r, facts) for r in b.rules))
                   for b in rs.blocks)
    decls = tuple(ast.FactDecl(name, f"{out} is {term} (fuzzylite's chained read)", rs.span)
                  for (out, term), name in facts.items())
    return dataclasses.replace(rs, blocks=blocks, facts=rs.facts + decls)
