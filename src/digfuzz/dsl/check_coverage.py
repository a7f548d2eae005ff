"""Grid analysis: rules that can never fire, and input regions where no rule of an output fires.

Method (docs/language.md, "Coverage"): each input gets sample points: its universe ends,
every term parameter that lies inside the universe (breakpoints, centres) and the
midpoints between consecutive ones. A premise is evaluated at every combination of its
inputs' points as an *interval* of degrees: inputs are exact, while facts and counters
"may hold" (a fact is anywhere in [0, 1], a counter any count >= 0), so the upper end is
the most the premise can reach. `and`/`or` use min/max (any t-norm is <= min, so this is
an upper bound for every `and` operator). A rule fires somewhere iff its upper degree
is > 0 at some point; a rule `with 0` is switched off on purpose, so it is not
reported, but it covers nothing. For piecewise-linear terms the points include
every breakpoint and the midpoint of every piece, so "never fires" on the full grid is
exact. When a full grid would exceed MAX_POINTS, a fixed-seed sample of MAX_POINTS grid
combinations is used instead: coverage is then a sample, and "never fires" is not reported.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import DiagnosticSink
from . import ast
from .check_rules import walk
from .check_terms import Scope

MAX_POINTS = 20_000


def membership(term: ast.Term, x: np.ndarray) -> np.ndarray:
    """mu(x) of an input term, as docs/semantics.md §2 defines it."""
    p = term.params
    with np.errstate(all="ignore"):
        if term.shape == "triangle":
            a, b, c = p
            up = np.where(b > a, (x - a) / (b - a if b > a else 1), 1.0)
            down = np.where(c > b, (c - x) / (c - b if c > b else 1), 1.0)
            return np.where((x < a) | (x > c), 0.0, np.where(x <= b, up, down)).clip(0, 1)
        if term.shape == "trapezoid":
            a, b, c, d = p
            up = (x - a) / (b - a) if b > a else np.ones_like(x)
            down = (d - x) / (d - c) if d > c else np.ones_like(x)
            return np.where((x < a) | (x > d), 0.0, np.minimum(np.minimum(up, down), 1)).clip(0, 1)
        if term.shape == "left_shoulder":
            return ((p[1] - x) / (p[1] - p[0])).clip(0, 1)
        if term.shape == "right_shoulder":
            return ((x - p[0]) / (p[1] - p[0])).clip(0, 1)
        if term.shape == "points":
            return np.interp(x, p[0::2], p[1::2])
        if term.shape == "singleton":
            return (x == p[0]).astype(float)
        if term.shape == "gaussian":
            return np.exp(-((x - p[0]) ** 2) / (2 * p[1] ** 2))
        if term.shape == "bell":
            return 1 / (1 + np.abs((x - p[2]) / p[0]) ** (2 * p[1]))
        if term.shape == "sigmoid":
            return 1 / (1 + np.exp(-p[0] * (x - p[1])))
        if term.shape in ("s_shape", "z_shape"):
            s = s_shape(p[0], p[1], x)
            return s if term.shape == "s_shape" else 1 - s
        if term.shape == "pi_shape":
            return s_shape(p[0], p[1], x) * (1 - s_shape(p[2], p[3], x))
    raise ValueError(f"no membership for {term.shape}")


def s_shape(a: float, b: float, x: np.ndarray) -> np.ndarray:
    t = ((x - a) / (b - a)).clip(0, 1)
    return np.where(t <= 0.5, 2 * t**2, 1 - 2 * (1 - t) ** 2)


HEDGE_FN = {
    "very": lambda m: m**2,
    "somewhat": np.sqrt,
    "extremely": lambda m: np.where(m <= 0.5, 2 * m**2, 1 - 2 * (1 - m) ** 2),
    "seldom": lambda m: np.where(m <= 0.5, np.sqrt(m / 2), 1 - np.sqrt((1 - m) / 2)),
}


def counter_bounds(node: ast.CounterCmp) -> tuple[float, float]:
    """(1 if true for every count >= 0, 1 if true for some count >= 0)."""
    v, op = node.value, node.op
    always = {">=": v <= 0, ">": v < 0, "<=": False, "<": False, "==": False}[op]
    some = {">=": True, ">": True, "<=": v >= 0, "<": v > 0, "==": v >= 0}[op]
    return float(always), float(some)


def bounds(expr, scope: Scope, grid: dict[str, np.ndarray], n: int):
    """(lower, upper) degree arrays of an expression over the grid."""
    if isinstance(expr, ast.Is):
        mu = np.ones(n) if expr.term is None else membership(scope.terms[expr.var][expr.term],
                                                              grid[expr.var])
        lo = hi = mu
        for hedge in reversed(expr.hedges):
            lo, hi = (1 - hi, 1 - lo) if hedge == "not" else (HEDGE_FN[hedge](lo), HEDGE_FN[hedge](hi))
        return lo, hi
    if isinstance(expr, ast.FactRef):
        return np.zeros(n), np.ones(n)
    if isinstance(expr, ast.CounterCmp):
        lo, hi = counter_bounds(expr)
        return np.full(n, lo), np.full(n, hi)
    if isinstance(expr, ast.Not):
        lo, hi = bounds(expr.operand, scope, grid, n)
        return 1 - hi, 1 - lo
    parts = [bounds(e, scope, grid, n) for e in expr.operands]
    fold = np.minimum if isinstance(expr, ast.And) else np.maximum
    lo, hi = parts[0]
    for plo, phi in parts[1:]:
        lo, hi = fold(lo, plo), fold(hi, phi)
    return lo, hi


def axis_points(var: ast.InputVar, terms: dict[str, ast.Term]) -> np.ndarray:
    lo, hi = var.universe.lo, var.universe.hi
    marks = {lo, hi}
    for term in terms.values():
        marks.update(v for v in term.params if lo <= v <= hi)
    pts = np.array(sorted(marks))
    mids = (pts[:-1] + pts[1:]) / 2
    return np.unique(np.concatenate([pts, mids]))


def make_grid(names: list[str], scope: Scope) -> tuple[dict[str, np.ndarray], int, bool]:
    """(grid, number of points, whether it is the full product)."""
    axes = [axis_points(scope.inputs[v], scope.terms[v]) for v in names]
    total = math.prod(len(a) for a in axes)
    if total <= MAX_POINTS:
        mesh = np.meshgrid(*axes, indexing="ij") if axes else []
        return {v: m.ravel() for v, m in zip(names, mesh)}, max(total, 1), True
    rng = np.random.default_rng(0)
    return {v: a[rng.integers(0, len(a), MAX_POINTS)] for v, a in zip(names, axes)}, MAX_POINTS, False


def premise_inputs(exprs, scope: Scope) -> list[str]:
    found = {n.var for e in exprs for n in walk(e) if isinstance(n, ast.Is)}
    return [v for v in scope.inputs if v in found]


def can_fire(rule: ast.Rule, scope: Scope, grid, n: int, weighted: bool = True) -> np.ndarray:
    if weighted and rule.weight is not None and rule.weight <= 0:
        return np.zeros(n, dtype=bool)
    return bounds(rule.premise, scope, grid, n)[1] > 0


def check_never_fires(ruleset: ast.RuleSet, scope: Scope, sink: DiagnosticSink) -> None:
    for rule in ruleset.rules:
        grid, n, full = make_grid(premise_inputs([rule.premise], scope), scope)
        if full and not can_fire(rule, scope, grid, n, weighted=False).any():
            sink.error("never-fires", f"rule {rule.label} can never fire", rule.span,
                       "its premise is 0 for every input (e.g. 'is not any', two disjoint terms "
                       "of one variable joined by 'and')")


def check_coverage(ruleset: ast.RuleSet, scope: Scope, sink: DiagnosticSink) -> None:
    for out in ruleset.outputs:
        rules = [r for r in ruleset.rules if any(c.target == out.name for c in r.conclusions)]
        if not rules:
            sink.warning("unused-output", f"no rule concludes output '{out.name}'", out.span,
                         "it always takes its default")
            continue
        names = premise_inputs([r.premise for r in rules], scope)
        grid, n, full = make_grid(names, scope)
        fired = np.zeros(n, dtype=bool)
        for rule in rules:
            fired |= can_fire(rule, scope, grid, n)
        missing = np.flatnonzero(~fired)
        if missing.size:
            k = missing[0]
            point = ", ".join(f"{v}={grid[v][k]:.6g}" for v in names)
            sink.warning("uncovered", f"no rule for '{out.name}' fires at {missing.size} of {n} "
                         f"{'grid' if full else 'sampled'} points, e.g. {point}", out.span,
                         f"there '{out.name}' takes its default")
