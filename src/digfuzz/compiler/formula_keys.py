"""Membership terms (`membership("...")`, docs/language.md §2) as the compiler carries them:
each one's shape becomes its formula key (formula_ops.FORMULA_KEY, then its encoded tree as
JSON) with one position parameter, 0. Every table, group and registry keyed on shapes then
carries the formula unchanged: the kernel's groups (one per distinct formula), its local
coordinates (the parameter is shifted like any position, so the formula still reads the
absolute value) and the reference's registry (reference_math.MEMBERSHIP)."""

from __future__ import annotations

import dataclasses
import json

from ..dsl import ast
from ..dsl.formula import MEMBERSHIP_VARIABLE, Node, parse_formula
from .formula_ops import FORMULA_KEY

MEMBERSHIP_SHAPE = "membership"


def encode(node: Node) -> list:
    """[op, value, args] with the variable as MEMBERSHIP_VARIABLE (formula_ops' layout)."""
    value = MEMBERSHIP_VARIABLE if node.op == "var" else node.value
    return [node.op, value, [encode(a) for a in node.args]]


def formula_key(formula: str) -> str:
    return FORMULA_KEY + json.dumps(encode(parse_formula(formula)), separators=(",", ":"))


def keyed(term: ast.Term) -> ast.Term:
    if term.shape != MEMBERSHIP_SHAPE or term.formula is None:
        return term
    return dataclasses.replace(term, shape=formula_key(term.formula), params=(0.0,))


def with_formula_keys(rs: ast.RuleSet) -> ast.RuleSet:
    """An expanded ruleset with every membership term under its formula key."""
    def var(v):
        return dataclasses.replace(v, terms=tuple(keyed(t) for t in v.terms))
    if not any(t.shape == MEMBERSHIP_SHAPE for v in rs.inputs + rs.outputs for t in v.terms):
        return rs
    return dataclasses.replace(rs, inputs=tuple(var(v) for v in rs.inputs),
                               outputs=tuple(var(v) for v in rs.outputs))
