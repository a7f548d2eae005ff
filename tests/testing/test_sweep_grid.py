"""The sweep's grid (testing/sweep._axes): the most even points per swept input that keep the
grid within the budget, chosen as trying every count from 2 would choose it, without trying
them all (a property over one input once tried two million counts, each a sorted axis of up
to two million points, and `digfuzz test` ran for hours)."""

from __future__ import annotations

import numpy as np
import pytest

from digfuzz.dsl import parse
from digfuzz.dsl.check_coverage import axis_points
from digfuzz.dsl.expand import expand
from digfuzz.testing import sweep as sw
from digfuzz.testing.checks import checks_of
from digfuzz.testing.probe import Probe

RULESET = """ruleset g
input x in [0, 1] { L = triangle(0, 0, 0.7)  H = triangle(0.3, 1, 1) }
input u in [-2, 3] { N = triangle(-2, -2, 0.5)  P = trapezoid(-1, 0.25, 1.5, 3) }
input v in [0, 10] { A = triangle(0, 0, 4)  B = triangle(1, 5, 9)  C = triangle(6, 10, 10) }
output y in [0, 1] default 0.5 { Z = triangle(0, 0.3, 0.6)  Q = triangle(0.4, 0.7, 1) }
output w in [0, 1] default 0.5 { Z = triangle(0, 0.3, 0.6)  Q = triangle(0.4, 0.7, 1) }
output s in [0, 1] default 0.5 { Z = triangle(0, 0.3, 0.6)  Q = triangle(0.4, 0.7, 1) }
block k {
  rule 1: if x is L and u is N and v is A then y is Z
  rule 2: if x is H or u is P or v is C then y is Q
  rule 3: if x is H then w is Q
  rule 4: if x is L then w is Z
  rule 5: if x is L and u is N then s is Z
  rule 6: if x is H or u is P then s is Q
}
expect one: when x is L then w in [0, 1]
expect two: when x is L then s in [0, 1]
expect three: y in [0, 1]
"""


@pytest.fixture(scope="module")
def checks():
    return {c.expect.label: c for c in checks_of(Probe(parse(RULESET)))}


def by_trying_every_count(check, budget: int) -> int:
    """The per-axis count the grid search settles on, trying every count from 2."""
    rs = expand(check.probe.ruleset)
    inputs = {v.name: v for v in rs.inputs}
    names = list(check.inputs)
    marks = {n: axis_points(inputs[n], inputs[n].terms) for n in names}

    def size(j: int) -> float:
        return np.prod([len(np.unique(np.concatenate([
            np.linspace(inputs[n].universe.lo, inputs[n].universe.hi, j), marks[n]])))
            for n in names], dtype=float)

    top = max(2, int(budget ** (1 / len(names))) + 1)
    fits = [j for j in range(2, top + 1) if size(j) <= budget]
    return max(fits, key=size, default=2)


@pytest.mark.parametrize("label, budget", [
    ("one", 3000), ("one", 2), ("one", 37), ("two", 5000), ("two", 50), ("three", 20_000),
    ("three", 300),
])
def test_the_grid_is_the_one_every_count_would_give(checks, label, budget):
    check = checks[label]
    axes, names = sw._axes(check, budget)
    k = by_trying_every_count(check, budget)
    want = {n: len(np.unique(np.concatenate([
        np.linspace(v.universe.lo, v.universe.hi, k), axis_points(v, v.terms)])))
        for v in expand(check.probe.ruleset).inputs if (n := v.name) in names}
    assert {n: len(axes[n]) for n in names} == want
    assert len(names) == {"one": 1, "two": 2, "three": 3}[label]


def test_one_input_at_the_default_budget_fills_it(checks):
    axes, names = sw._axes(checks["one"], sw.DEFAULT_POINTS)
    (n,) = names
    var = next(v for v in expand(checks["one"].probe.ruleset).inputs if v.name == n)
    marks = len(axis_points(var, var.terms))
    assert sw.DEFAULT_POINTS - marks <= len(axes[n]) <= sw.DEFAULT_POINTS
