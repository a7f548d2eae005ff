"""Grid analysis: rules that can never fire, and input regions where no rule of an output fires.

Method (docs/language.md, "Coverage"): each input gets sample points: its universe ends,
every term parameter that lies inside the universe (breakpoints, centres) and the
midpoints between consecutive ones. A premise is evaluated at every combination of its
inputs' points as an *interval* of degrees: inputs are exact, while facts and counters
"may hold" (a fact is anywhere in [0, 1], a counter any count >= 0), so the upper end is
the most the premise can reach. `and`/`or` use min/max (any t-norm is <= min, so this is
an upper bound for every `and` operator). A rule fires somewhere iff its upper degree
is > 0 at some point; a rule `with 0` is switched off on purpose, so it is not
reported, but it covers nothing.

Step shapes (STEP_SHAPES: the piecewise-linear ones, singleton, s/z/pi) are 0, strictly
between 0 and 1, or 1 on the whole of each open interval between their parameters, and
hedges, `not`, min and max keep that. So a premise made of them has one value class on
each cell of the grid of *its own* terms' parameters (and the midpoints between), and that
small grid decides exactly where it fires: `never-fires` is exact for it, and coverage
marks each firing cell as a box of the full grid instead of evaluating the premise there.
Premises with smooth terms (gaussian, bell, sigmoid: never exactly 0 in theory, 0 in
floating point far out) are evaluated on the full grid of their inputs' points.

Bounds, so that a hostile file checks fast and never allocates a huge grid (docs/language.md
§4): a grid has at most MAX_POINTS points (beyond, a fixed-seed sample: coverage is then a
sample and "never fires" is not reported); one premise evaluation costs its number of nodes
times its points, at most MAX_RULE_WORK; all never-fires checks together, and all coverage
evaluations together, at most MAX_WORK. A rule past those bounds is not checked for
never-fires; an output whose rules would cost more gets a smaller sampled grid (at least
MIN_SAMPLE points, "sampled points" in its warning).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import DiagnosticSink
from . import ast, extended_shapes
from .formula_values import membership_degree
from .check_terms import Scope

MAX_POINTS = 20_000  # points of one grid
MAX_RULE_WORK = 2_000_000  # premise nodes x grid points of one evaluation
MAX_WORK = 10_000_000  # the same, summed over all never-fires checks; again over coverage
MAX_CELLS = 1_000_000  # cells of one group's table (the product of its inputs' axes)
MIN_SAMPLE = 100  # the fewest points an output's coverage grid is cut down to

# Shapes whose value class (0, in (0, 1), 1) is constant between consecutive parameters.
STEP_SHAPES = frozenset({"triangle", "trapezoid", "left_shoulder", "right_shoulder", "points",
                         "singleton", "s_shape", "z_shape", "pi_shape"})


# Piecewise-linear shapes with strictly increasing parameters: their y values (np.interp
# holds the end values beyond the ends, as the shapes do).
_FAST_PL = {"triangle": (0.0, 1.0, 0.0), "trapezoid": (0.0, 1.0, 1.0, 0.0),
            "left_shoulder": (1.0, 0.0), "right_shoulder": (0.0, 1.0)}


def membership(term: ast.Term, x: np.ndarray) -> np.ndarray:
    """mu(x) of an input term, as docs/semantics.md §2 defines it."""
    p = term.params
    xp = _FAST_PL.get(term.shape)
    if xp is not None and all(a < b for a, b in itertools.pairwise(p)):
        return np.interp(x, p, xp)  # one call; exact at the breakpoints, as below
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
            return np.exp(-((x - p[0]) ** 2) / (2 * p[1] * p[1]))  # p[1] ** 2 could raise
        if term.shape == "bell":
            return 1 / (1 + np.abs((x - p[2]) / p[0]) ** (2 * p[1]))
        if term.shape == "sigmoid":
            return 1 / (1 + np.exp(-p[0] * (x - p[1])))
        if term.shape in ("s_shape", "z_shape"):
            s = s_shape(p[0], p[1], x)
            return s if term.shape == "s_shape" else 1 - s
        if term.shape == "pi_shape":
            return s_shape(p[0], p[1], x) * (1 - s_shape(p[2], p[3], x))
    if term.formula is not None:  # a membership formula of x
        return np.array([membership_degree(term.formula, float(v)) for v in np.ravel(x)]
                        ).reshape(np.shape(x))
    fn = extended_shapes.VALUE.get(term.shape)
    if fn is not None:
        return np.array([fn(float(v), *p) for v in np.ravel(x)]).reshape(np.shape(x))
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
    """(lower, upper) degree arrays of an expression over the grid. `and`/`or` fold their
    operands one at a time, so memory is a few arrays per nesting level (<= 64), however
    many operands there are."""
    if isinstance(expr, ast.Is):
        if expr.term is None:
            mu = np.ones(n)
        elif isinstance(grid, Points):
            mu = grid.mu(expr.var, scope.terms[expr.var][expr.term])
        else:
            mu = membership(scope.terms[expr.var][expr.term], grid[expr.var])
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
    fold = np.minimum if isinstance(expr, ast.And) else np.maximum
    lo = hi = None
    for e in expr.operands:
        plo, phi = bounds(e, scope, grid, n)
        lo, hi = (plo, phi) if lo is None else (fold(lo, plo), fold(hi, phi))
    return lo, hi


MAX_CACHED = 4_000_000  # membership values kept for reuse (floats, all axes together)


class Points:
    """Grid points as, per input, an axis (1-D, sorted) and index arrays into it. A term's
    membership is computed once on the axis and gathered at the points, and kept (per
    analysis, up to MAX_CACHED values) for the next grid on the same axis; on an axis
    longer than the grid it is computed at the points instead."""

    def __init__(self, axes: dict, idx: dict[str, np.ndarray], n: int, cache: dict | None = None):
        self.axes, self.idx, self.n = axes, idx, n  # axes: input -> (axis, its cache key)
        self.cache = cache if cache is not None else {"size": MAX_CACHED}

    def __getitem__(self, v: str) -> np.ndarray:
        return self.axes[v][0][self.idx[v]]

    def mu(self, v: str, term: ast.Term) -> np.ndarray:
        axis, key = self.axes[v]
        if len(axis) > self.n:
            return membership(term, self[v])
        key = (key, term.name)
        values = self.cache.get(key)
        if values is None:
            values = membership(term, axis)
            if self.cache["size"] >= len(axis):
                self.cache["size"] -= len(axis)
                self.cache[key] = values
        return values[self.idx[v]]


def axis_points(var: ast.InputVar, terms) -> np.ndarray:
    """The universe ends, the parameters of `terms` (a dict or an iterable) inside the
    universe, and the midpoints between consecutive ones, sorted, without repeats."""
    axis, _ = _axis(var, terms.values() if isinstance(terms, dict) else terms)
    return np.unique(axis)


def _axis(var: ast.InputVar, terms) -> tuple[np.ndarray, np.ndarray]:
    """(points and midpoints interleaved: even positions the points, odd ones the
    midpoints; the points alone). Plain Python: most axes have a handful of points."""
    lo, hi = var.universe.lo, var.universe.hi
    marks = {lo, hi}
    for term in terms:
        marks.update(v for v in term.params if lo <= v <= hi)
    pts = sorted(marks)
    out = [pts[0]]
    for a, b in itertools.pairwise(pts):
        total = a + b
        out += [total / 2 if math.isfinite(total) else a / 2 + b / 2, b]
    return np.array(out), np.array(pts)


def make_grid(names: list[str], scope: Scope) -> tuple[dict[str, np.ndarray], int, bool]:
    """(grid, number of points, whether it is the full product) of the inputs' full axes."""
    axes = [axis_points(scope.inputs[v], scope.terms[v]) for v in names]
    idx, n, full = _grid_indices([len(a) for a in axes])
    return {v: a[i] for v, a, i in zip(names, axes, idx)}, n, full


def _grid_indices(sizes: list[int]) -> tuple[list[np.ndarray], int, bool]:
    """Index arrays into each axis: the full product when it has at most MAX_POINTS
    points, else MAX_POINTS fixed-seed draws."""
    total = math.prod(sizes)
    if total <= MAX_POINTS:
        if not sizes:
            return [], 1, True
        mesh = np.meshgrid(*(np.arange(s) for s in sizes), indexing="ij")
        return [m.ravel() for m in mesh], total, True
    rng = np.random.default_rng(0)
    return [rng.integers(0, s, MAX_POINTS) for s in sizes], MAX_POINTS, False


def premise_inputs(exprs, scope: Scope) -> list[str]:
    found = {n.var for e in exprs for n in ast.walk(e) if isinstance(n, ast.Is)}
    return [v for v in scope.inputs if v in found]


def can_fire(rule: ast.Rule, scope: Scope, grid, n: int, weighted: bool = True) -> np.ndarray:
    if weighted and rule.weight is not None and rule.weight <= 0:
        return np.zeros(n, dtype=bool)
    return bounds(rule.premise, scope, grid, n)[1] > 0


# --- premises, axes and the work budget ----------------------------------------------------


@dataclass
class Premise:
    """What the analysis needs to know about one premise before evaluating it."""

    rule: ast.Rule
    nodes: int  # the cost of one evaluation per grid point
    inputs: tuple[str, ...]  # in declaration order
    terms: dict[str, set]  # input -> the terms the premise reads of it
    step: bool  # every term is a step shape: the premise's own grid decides exactly
    own: tuple | None = None  # (index arrays into the own axes, firing cells): see own_firing
    own_axes: list | None = None  # Axes.own of each input

    @property
    def off(self) -> bool:
        return self.rule.weight is not None and self.rule.weight <= 0


def premise_of(rule: ast.Rule, scope: Scope, order: dict[str, int]) -> Premise:
    nodes, terms, step = 0, {}, True
    for node in ast.walk(rule.premise):
        nodes += 1
        if isinstance(node, ast.Is):
            names = terms.setdefault(node.var, set())
            if node.term is not None:
                names.add(node.term)
                step = step and scope.terms[node.var][node.term].shape in STEP_SHAPES
    return Premise(rule, nodes, tuple(sorted(terms, key=order.__getitem__)), terms, step)


@dataclass
class Axes:
    """Each input's full axis, and per set of its terms their own axis, computed once."""

    scope: Scope
    full: dict[str, np.ndarray] = field(default_factory=dict)
    own_cache: dict = field(default_factory=dict)
    mu_cache: dict = field(default_factory=lambda: {"size": MAX_CACHED})
    index_cache: dict = field(default_factory=dict)

    def indices(self, sizes) -> tuple[list[np.ndarray], int]:
        """Index arrays of the full product of axes of these sizes (C order), cached."""
        sizes = tuple(sizes)
        found = self.index_cache.get(sizes)
        if found is None:
            n = math.prod(sizes)
            if len(sizes) <= 1:
                found = ([np.arange(s) for s in sizes], n)
            else:
                found = (list(np.indices(sizes).reshape(len(sizes), -1)), n)
            if n <= 10_000:
                self.index_cache[sizes] = found
        return found

    def points(self, inputs, own_of=None, idx=None) -> tuple[Points, list, int]:
        """The full product of the inputs' axes (their own axes for premise own_of), or the
        points `idx` (index arrays) of their full axes."""
        if own_of is not None:
            axes = {v: (a, (v, frozenset(own_of.terms[v]))) for v, (a, _) in
                    zip(inputs, self.own_axes(own_of))}
        else:
            axes = {v: (self.axis(v), (v, None)) for v in inputs}
        if idx is None:
            idx, n = self.indices(len(axes[v][0]) for v in inputs)
        else:
            n = len(idx[0]) if idx else 1
        return Points(axes, dict(zip(inputs, idx)), n, self.mu_cache), list(idx), n

    def axis(self, v: str) -> np.ndarray:
        if v not in self.full:
            self.full[v] = axis_points(self.scope.inputs[v], self.scope.terms[v])
        return self.full[v]

    def own(self, v: str, names) -> tuple[np.ndarray, np.ndarray]:
        """(own axis with midpoints, positions of its points in the full axis)."""
        key = (v, frozenset(names))
        if key not in self.own_cache:
            axis, pts = _axis(self.scope.inputs[v], (self.scope.terms[v][t] for t in names))
            self.own_cache[key] = (axis, np.searchsorted(self.axis(v), pts))
        return self.own_cache[key]

    def own_axes(self, p: Premise) -> list[tuple[np.ndarray, np.ndarray]]:
        """own() of each input of p, in p.inputs order (kept on p)."""
        if p.own_axes is None:
            p.own_axes = [self.own(v, p.terms[v]) for v in p.inputs]
        return p.own_axes

    def own_size(self, p: Premise) -> int:
        return math.prod(len(a) for a, _ in self.own_axes(p))


@dataclass
class Budget:
    left: int

    def take(self, work: int) -> bool:
        if work > MAX_RULE_WORK or work > self.left:
            return False
        self.left -= work
        return True


def _evaluate(p: Premise, scope: Scope, grid: dict[str, np.ndarray], n: int) -> np.ndarray:
    """Where the premise's upper degree is > 0 (weights ignored)."""
    return bounds(p.rule.premise, scope, grid, n)[1] > 0


def own_firing(p: Premise, axes: Axes, scope: Scope):
    """(index arrays into the premise's own axes, mask of its own-grid cells where it
    fires), evaluated once and kept for both never-fires and coverage."""
    if p.own is None:
        grid, idx, n = axes.points(p.inputs, own_of=p)
        p.own = (idx, _evaluate(p, scope, grid, n))
    return p.own


# --- never fires -----------------------------------------------------------------------------


class GridAnalysis:
    """Never-fires and coverage of one checked ruleset, sharing axes and the premises' own-grid
    evaluations (each premise is evaluated once for both)."""

    def __init__(self, ruleset: ast.RuleSet, scope: Scope):
        self.ruleset, self.scope = ruleset, scope
        order = {v: i for i, v in enumerate(scope.inputs)}
        self.axes = Axes(scope)
        self.premises = [premise_of(r, scope, order) for r in ruleset.rules]

    def never_fires(self, sink: DiagnosticSink) -> None:
        axes, scope, budget = self.axes, self.scope, Budget(MAX_WORK)
        for p in self.premises:
            if p.step:
                size = axes.own_size(p)
                if size > MAX_POINTS or not budget.take(p.nodes * size):
                    continue
                fires = own_firing(p, axes, scope)[1]
            else:
                sizes = [len(axes.axis(v)) for v in p.inputs]
                size = math.prod(sizes)
                if size > MAX_POINTS or not budget.take(p.nodes * size):
                    continue
                grid, _, n = axes.points(p.inputs)
                fires = _evaluate(p, scope, grid, n)
            if not fires.any():
                rule = p.rule
                sink.error("never-fires", f"rule {rule.label} can never fire", rule.span,
                           "its premise is 0 for every input (e.g. 'is not any', two disjoint "
                           "terms of one variable joined by 'and')")

    def coverage(self, sink: DiagnosticSink) -> None:
        coverage(self, sink)


def check_never_fires(ruleset: ast.RuleSet, scope: Scope, sink: DiagnosticSink,
                      analysis: GridAnalysis | None = None) -> None:
    (analysis or GridAnalysis(ruleset, scope)).never_fires(sink)


def check_coverage(ruleset: ast.RuleSet, scope: Scope, sink: DiagnosticSink,
                   analysis: GridAnalysis | None = None) -> None:
    (analysis or GridAnalysis(ruleset, scope)).coverage(sink)


# --- coverage --------------------------------------------------------------------------------


def _boxes(p: Premise, axes: Axes, scope: Scope) -> list[tuple[np.ndarray, np.ndarray]]:
    """The full-grid boxes where the step premise p fires, as (low, high) index arrays per
    input of p: each firing cell of its own grid is a box of full-axis indices (an own
    point: its position; the open interval between two own points: the full-axis points
    strictly between)."""
    idx, fires = own_firing(p, axes, scope)
    cells = np.flatnonzero(fires)
    boxes = []
    for (_, pos), i in zip(axes.own_axes(p), idx):  # pos: full-axis position of each own point
        c = i[cells]
        half, point = c // 2, c % 2 == 0
        boxes.append((np.where(point, pos[half], pos[half] + 1),
                      np.where(point, pos[half] + 1, pos[np.minimum(half + 1, len(pos) - 1)])))
    return boxes


def _dense(p: Premise, axes: Axes, table: np.ndarray, scope: Scope) -> None:
    """Mark in `table` where p fires, evaluating it on the whole product of its axes."""
    grid, _, n = axes.points(p.inputs)
    table |= _evaluate(p, scope, grid, n).reshape(table.shape)


def _group_table(inputs, members, axes: Axes, scope: Scope) -> np.ndarray:
    """Where any premise of the group fires, over the full axes of `inputs`: the boxes of
    its step premises summed into one difference table (one cumulative sum per axis),
    then the densely evaluated ones."""
    shape = tuple(len(axes.axis(v)) for v in inputs)
    table = np.zeros(shape, dtype=bool)
    boxes = [_boxes(p, axes, scope) for how, p in members if how == "boxes"]
    if boxes:
        lows = [np.concatenate([b[d][0] for b in boxes]) for d in range(len(shape))]
        highs = [np.concatenate([b[d][1] for b in boxes]) for d in range(len(shape))]
        keep = np.all([lo < hi for lo, hi in zip(lows, highs)], axis=0)
        lows, highs = [a[keep] for a in lows], [a[keep] for a in highs]
        diff = np.zeros(tuple(s + 1 for s in shape), dtype=np.int64)
        for corner in itertools.product((0, 1), repeat=len(shape)):
            at = tuple(hi if c else lo for c, lo, hi in zip(corner, lows, highs))
            np.add.at(diff, at, -1 if sum(corner) % 2 else 1)
        for axis in range(diff.ndim):
            diff = np.cumsum(diff, axis=axis)
        table |= diff[tuple(slice(0, s) for s in shape)] > 0
    for how, p in members:
        if how == "dense":
            _dense(p, axes, table, scope)
    return table


def _plan(premises: list[Premise], axes: Axes, n: int, budget: Budget):
    """How each premise that can fire is evaluated: per group of premises over the same
    inputs, a table over those inputs' full axes, filled by boxes (step premises) or densely
    when that is cheaper than the output's grid; the rest directly on the grid. Returns
    (groups {inputs: [(how, premise)]}, direct premises, constant premises)."""
    groups: dict[tuple, list] = {}
    direct, constant = [], []
    for p in premises:
        if p.off:
            continue
        if not p.inputs:
            constant.append(p)
            continue
        cells = math.prod(len(axes.axis(v)) for v in p.inputs)
        new = p.inputs not in groups
        if cells <= MAX_CELLS and (not new or budget.take(cells)):
            if p.step and budget.take(p.nodes * axes.own_size(p)):
                groups.setdefault(p.inputs, []).append(("boxes", p))
                continue
            if cells < n and budget.take(p.nodes * cells):
                groups.setdefault(p.inputs, []).append(("dense", p))
                continue
        direct.append(p)
    return groups, direct, constant


def coverage(analysis: GridAnalysis, sink: DiagnosticSink) -> None:
    ruleset, scope, axes = analysis.ruleset, analysis.scope, analysis.axes
    premises = {id(p.rule): p for p in analysis.premises}
    concluding: dict[str, list[ast.Rule]] = {o.name: [] for o in ruleset.outputs}
    for rule in ruleset.rules:
        for target in dict.fromkeys(c.target for c in rule.conclusions):
            if target in concluding:
                concluding[target].append(rule)
    left = MAX_WORK  # for all outputs together; each gets an equal share of what is left
    for k, out in enumerate(ruleset.outputs):
        rules = concluding[out.name]
        if not rules:
            sink.warning("unused-output", f"no rule concludes output '{out.name}'", out.span,
                         "it always takes its default")
            continue
        ps = [premises[id(r)] for r in rules]
        names = [v for v in scope.inputs if any(v in p.terms for p in ps)]
        idx, n, full = _grid_indices([len(axes.axis(v)) for v in names])
        share = max(left // (len(ruleset.outputs) - k), MAX_WORK // 100)
        budget = Budget(share)
        groups, direct, constant = _plan(ps, axes, n, budget)
        per_point = sum(p.nodes for p in direct) + sum(len(inputs) for inputs in groups)
        largest = max((p.nodes for p in direct), default=1)
        n_eff = min(n, max(MIN_SAMPLE, min(budget.left // max(per_point, 1),
                                           MAX_RULE_WORK // largest)))
        if n_eff < n:  # the rules would cost too much on the whole grid: sample it
            keep = np.sort(np.random.default_rng(1).permutation(n)[:n_eff])
            idx, n, full = [i[keep] for i in idx], n_eff, False
        left = max(0, left - (share - budget.left) - per_point * n)
        at = dict(zip(names, idx))
        grid = axes.points(names, idx=idx)[0]
        fired = np.zeros(n, dtype=bool)
        if any(_evaluate(p, scope, {}, 1).any() for p in constant):
            fired[:] = True
        for inputs, members in groups.items():
            fired |= _group_table(inputs, members, axes, scope)[tuple(at[v] for v in inputs)]
        for p in direct:
            fired |= _evaluate(p, scope, grid, n)
        missing = np.flatnonzero(~fired)
        if missing.size:
            i = missing[0]
            point = ", ".join(f"{v}={grid[v][i]:.6g}" for v in names)
            sink.warning("uncovered", f"no rule for '{out.name}' fires at {missing.size} of {n} "
                         f"{'grid' if full else 'sampled'} points, e.g. {point}", out.span,
                         f"there '{out.name}' takes its default")
