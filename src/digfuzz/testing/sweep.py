"""The exhaustive method: a dense grid through the compiled kernel in large batches.

The grid spans the inputs a property can depend on (its premise, the rules concluding its
output or event, their facts, recursively; for `after`, the counted rule and its reset),
each axis the universe at evenly spaced points plus every term breakpoint and the midpoints
between them (where degrees cross 0.5 and rules switch), as many even points per axis as
the point budget allows; counters a premise compares take every count from 0 to one past
the largest compared value. Every other input, and the held value of a `default hold`
output, takes a value drawn per grid line (fixed seed): sampled, not swept. A monotone
claim puts its input on the last axis and compares neighbours along it; the sampled values
are the same along each line.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..dsl import expand
from ..dsl.check_coverage import axis_points
from .checks import Check, Situation

DEFAULT_POINTS = 2_000_000
# A slope claim differentiates through the kernel (forward mode), ~10x a step's work: its
# grid gets this share of the point budget.
SLOPE_SHARE = 0.1
BATCH = 1 << 20


@dataclass
class SweepResult:
    points: int
    applicable: int
    violations: int
    worst_margin: float | None
    worst: dict | None  # the situation with the smallest margin: inputs, counts, held values
    seconds: float
    swept: list[str] = field(default_factory=list)  # the axes, e.g. ["p3 (41)", "tries (0-5)"]
    sampled: list[str] = field(default_factory=list)
    axes: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return self.violations == 0

    @property
    def rate(self) -> float:
        return self.points / self.seconds if self.seconds > 0 else 0.0


def _axes(check: Check, budget: int) -> tuple[dict[str, np.ndarray], list[str]]:
    """Per swept input, its points; per swept counter, its counts."""
    rs = expand(check.probe.ruleset)
    inputs = {v.name: v for v in rs.inputs}
    counters = {c: np.arange(check.limits[c] + 1) for c in check.counters
                if not (check.kind == "after" and c == check.expect.counter)}
    names = list(check.inputs)
    if check.wrt is not None:  # the monotone / slope input last
        names = [n for n in names if n != check.expect.wrt] + [check.expect.wrt]
    marks = {n: axis_points(inputs[n], inputs[n].terms) for n in names}
    fixed = int(np.prod([len(v) for v in counters.values()])) if counters else 1

    def axis(n: str, k: int) -> np.ndarray:
        v = inputs[n]
        return np.unique(np.concatenate([np.linspace(v.universe.lo, v.universe.hi, k), marks[n]]))

    k = 2
    if names:  # the most even points per axis that keep the grid within the budget
        root = (budget / fixed) ** (1 / len(names))
        top = max(2, int(root) + 1)
        # an axis of j even points has j to j + m points (m: its marks), so every j up to
        # `sure` fits and any j below sure - m gives a smaller grid than sure does: the
        # largest grid is among the j from there (one swept input made this 2 million tries)
        m = max(len(marks[n]) for n in names)
        sure = int(root) - m
        fits = [j for j in range(max(2, sure - m), top + 1)
                if fixed * np.prod([len(axis(n, j)) for n in names], dtype=float) <= budget]
        k = max(fits, key=lambda j: np.prod([len(axis(n, j)) for n in names], dtype=float),
                default=2)
    axes = {n: axis(n, k) for n in names}
    axes.update(counters)
    return axes, names


def _situations(check: Check, axes: dict[str, np.ndarray], start: int, stop: int,
                line: int, seed: int) -> Situation:
    """Rows start..stop of the grid (C order over `axes`), the unswept values drawn per
    line of `line` consecutive rows (the last axis)."""
    probe = check.probe
    rs = probe.ruleset
    sizes = [len(a) for a in axes.values()]
    idx = np.unravel_index(np.arange(start, stop), sizes)
    n = stop - start
    lines = np.arange(start, stop) // line
    # one generator per chunk, seeded by the chunk's first line: reproducible, line-constant
    rng = np.random.default_rng([seed, int(lines[0]) if n else 0])
    first = lines - (lines[0] if n else 0)
    n_lines = int(first[-1]) + 1 if n else 0
    x = np.empty((n, len(rs.inputs)))
    for j, v in enumerate(rs.inputs):
        lo, hi = v.universe.lo, v.universe.hi
        x[:, j] = rng.uniform(lo, hi, n_lines)[first]
    counts = np.zeros((n, len(rs.counters)), np.int64)
    for j, c in enumerate(rs.counters):
        counts[:, j] = rng.integers(0, check.limits[c.name] + 1, n_lines)[first]
    hold = np.empty((n, len(rs.outputs)))
    for j, o in enumerate(rs.outputs):
        hold[:, j] = rng.uniform(o.universe.lo, o.universe.hi, n_lines)[first]
    names = list(axes)
    for a, name in enumerate(names):
        values = axes[name][idx[a]]
        if name in probe.input_names:
            x[:, probe.input_names.index(name)] = values
        else:
            counts[:, probe.counter_names.index(name)] = values
    return Situation(x, counts, hold)


def _describe(check: Check, s: Situation, i: int) -> dict:
    probe = check.probe
    row = {n: float(s.x[i, j]) for j, n in enumerate(probe.input_names)}
    out = {"inputs": row}
    if probe.counter_names:
        out["counts"] = {n: int(s.counts[i, j]) for j, n in enumerate(probe.counter_names)}
    held = [o.name for o in probe.ruleset.outputs if o.default == "hold"]
    if held:
        out["hold"] = {n: float(s.hold[i, probe.output_names.index(n)]) for n in held}
    return out


def sweep(check: Check, points: int = DEFAULT_POINTS, seed: int = 0) -> SweepResult:
    t0 = time.perf_counter()
    axes, names = _axes(check, int(points * SLOPE_SHARE) if check.kind == "slope" else points)
    sizes = [len(a) for a in axes.values()]
    total = int(np.prod(sizes)) if sizes else 1
    line = sizes[-1] if sizes else 1
    applicable = violations = 0
    worst_margin, worst = None, None
    batch = max(line, (BATCH // line) * line)
    for start in range(0, total, batch):
        stop = min(total, start + batch)
        s = _situations(check, axes, start, stop, line, seed)
        if check.kind == "monotone":
            applies, margin = check.along(s, line)
        elif check.kind == "after":
            applies, margin = check.after(s)
        else:
            applies, margin = check.pointwise(s)
        bad = check.violated(applies, margin)
        applicable += int(applies.sum())
        violations += int(bad.sum())
        if applies.any():
            masked = np.where(applies, margin, np.inf)
            i = int(np.argmin(masked))
            if worst_margin is None or masked[i] < worst_margin:
                worst_margin = float(masked[i])
                worst = _describe(check, s, i)
                if check.kind == "monotone":
                    worst["to"] = float(s.x[min(i + 1, len(s.x) - 1), check.wrt])
    seconds = time.perf_counter() - t0
    probe = check.probe
    swept = [f"{n} ({len(axes[n])} points)" for n in axes if n in probe.input_names]
    swept += [f"{n} (counts 0-{int(axes[n][-1])})" for n in axes if n in probe.counter_names]
    sampled = [n for n in probe.input_names if n not in axes]
    if check.kind == "after":
        swept.append(f"{check.expect.counter} (at {check.expect.count})")
    return SweepResult(total, applicable, violations, worst_margin, worst, seconds, swept,
                       sampled, {k: len(v) for k, v in axes.items()})
