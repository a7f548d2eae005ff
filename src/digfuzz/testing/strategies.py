"""Hypothesis strategies for a ruleset's inputs and tick sequences, for authors' own tests.

    from hypothesis import given
    from digfuzz.testing import strategies as fz

    rs = digfuzz.load("arm_digging.fz")

    @given(fz.inputs(rs))
    def test_no_big_lift(row):
        assert kernel(row)["Δz"][0] < 0.7

Values are in universe units. Each input draws from its universe, from its terms' marks
(breakpoints, peaks and the midpoints between: where degrees cross 0.5 and rules switch),
or, with `focus`, from the values where some premise atom on it holds (degree >= 0.5), so
that narrow premises are met often. They shrink towards the lower end of the universe and
the first marks.
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from ..dsl import ast, expand
from ..dsl.check_coverage import HEDGE_FN, axis_points, membership

FOCUS_GRID = 401


def _atoms(exprs, ruleset: ast.RuleSet) -> list[ast.Is]:
    """The `x is T` atoms of `exprs` and of the premises of the rules concluding the facts
    they read, recursively."""
    concluders: dict[str, list] = {}
    for rule in ruleset.rules:
        for c in rule.conclusions:
            concluders.setdefault(c.target, []).append(rule.premise)
    out, seen, todo = [], set(), list(exprs)
    while todo:
        for node in ast.walk(todo.pop()):
            if isinstance(node, ast.Is):
                out.append(node)
            elif isinstance(node, ast.FactRef) and node.name not in seen:
                seen.add(node.name)
                todo.extend(concluders.get(node.name, ()))
    return out


def focus_values(ruleset: ast.RuleSet, exprs) -> dict[str, list[float]]:
    """Per input, values where some atom of `exprs` on it (or on the facts they read) holds
    at degree >= 0.5, and where it does not, on a grid of FOCUS_GRID points plus the marks."""
    rs = expand(ruleset)
    inputs = {v.name: v for v in rs.inputs}
    out: dict[str, set[float]] = {}
    for atom in _atoms(exprs, rs):
        var = inputs.get(atom.var)
        if var is None:
            continue
        grid = np.unique(np.concatenate([
            np.linspace(var.universe.lo, var.universe.hi, FOCUS_GRID),
            axis_points(var, var.terms)]))
        if atom.term is None:
            mu = np.ones_like(grid)
        else:
            term = next((t for t in var.terms if t.name == atom.term), None)
            if term is None:
                continue
            mu = membership(term, grid)
        for h in reversed(atom.hedges):
            mu = 1 - mu if h == "not" else HEDGE_FN[h](mu)
        held = grid[mu >= 0.5]
        pool = out.setdefault(atom.var, set())
        pool.update(float(v) for v in held[:: max(1, len(held) // 24)])
        pool.update(float(v) for v in held[[0, -1]] if len(held))
    return {k: sorted(v) for k, v in out.items()}


def value(var: ast.InputVar, focus: list[float] | None = None) -> st.SearchStrategy[float]:
    """One input's value (see the module's doc)."""
    lo, hi = var.universe.lo, var.universe.hi
    marks = [float(v) for v in axis_points(var, var.terms)]
    options = [st.floats(lo, hi, allow_nan=False), st.sampled_from(marks)]
    if focus:
        options = [st.sampled_from(focus)] * 6 + options  # 3 in 4 draws meet the atoms
    return st.one_of(options)


def inputs(ruleset: ast.RuleSet, focus: dict[str, list[float]] | None = None
           ) -> st.SearchStrategy[dict[str, float]]:
    """One row: input name -> value in its universe."""
    rs = expand(ruleset)
    focus = focus or {}
    return st.fixed_dictionaries({v.name: value(v, focus.get(v.name)) for v in rs.inputs})


def input_rows(ruleset: ast.RuleSet, n: int, focus=None) -> st.SearchStrategy[np.ndarray]:
    """An (n, n_inputs) array, columns in declaration order (the kernel's input_names)."""
    names = [v.name for v in ruleset.inputs]
    return st.lists(inputs(ruleset, focus), min_size=n, max_size=n).map(
        lambda rows: np.array([[r[k] for k in names] for r in rows], float).reshape(n, len(names)))


def tick_sequences(ruleset: ast.RuleSet, max_segments: int = 6, max_length: int = 20,
                   focus=None) -> st.SearchStrategy[list[dict[str, float]]]:
    """A sequence of ticks (rows), made of segments that hold one of a palette of two or
    three rows for 1..max_length ticks, so that situations recur and last as in a contact
    (pushing, letting go, pushing again): rising edges, gaps and repeats all happen."""
    palette = st.lists(inputs(ruleset, focus), min_size=2, max_size=3)

    def ticks(rows):
        segment = st.tuples(st.integers(0, len(rows) - 1), st.integers(1, max_length))
        return st.lists(segment, min_size=1, max_size=max_segments).map(
            lambda segs: [rows[i] for i, n in segs for _ in range(n)])

    return palette.flatmap(ticks)


def counts(ruleset: ast.RuleSet, limits: dict[str, int]) -> st.SearchStrategy[dict[str, int]]:
    """Counter name -> a count from 0 to its limit (probe.counter_limits)."""
    return st.fixed_dictionaries({c.name: st.integers(0, limits.get(c.name, 1))
                                  for c in ruleset.counters})


def held(ruleset: ast.RuleSet) -> st.SearchStrategy[dict[str, float]]:
    """Held values of the `default hold` outputs (the others: their midpoint, unused)."""
    return st.fixed_dictionaries({
        o.name: (st.floats(o.universe.lo, o.universe.hi, allow_nan=False)
                 if o.default == "hold" else st.just((o.universe.lo + o.universe.hi) / 2))
        for o in ruleset.outputs})
