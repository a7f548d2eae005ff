"""Input partitions: terms in order, at most two adjacent ones non-zero at any x.

Every eligible term is written as a trapezoid (a, b, c, d): triangle (a, b, b, c), left
shoulder (-inf, -inf, a, b), right shoulder (a, b, inf, inf). membership.trapezoid gives
those the same bits as their own shape functions, so the sparse path fuzzifies exactly
like the dense kernel. The partition is verified from the numbers, in every dtype the
path runs in (a float32 rounding can merge two breakpoints).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

INF = float("inf")
DTYPES = ("float32", "float64")  # the partition must hold in each (its bounds are compared in it)
PARTITION_SHAPES = ("triangle", "trapezoid", "left_shoulder", "right_shoulder")


@dataclass(frozen=True)
class InputPartition:
    """One input's terms in partition order. For x in [bounds[j-1], bounds[j]) (bounds[-1]
    = -inf, bounds[m-2] = +inf) only terms j and j+1 of `terms` can be non-zero."""

    var: int  # input index
    name: str
    terms: tuple[int, ...]  # IR input term ids, in partition order
    trapezoids: tuple[tuple[float, float, float, float], ...]  # (a, b, c, d) per term, float64
    bounds: tuple[float, ...]  # m - 2 switch points, non-decreasing
    # Ruspini triangles (each term's feet at its neighbours' peaks) covering the universe:
    # their peaks, so a row needs two of them, not two terms' four parameters
    peaks: tuple[float, ...] | None = None

    @property
    def n_pairs(self) -> int:
        return len(self.terms) - 1


def as_trapezoid(shape: str, p) -> tuple[float, float, float, float]:
    if shape == "triangle":
        return (p[0], p[1], p[1], p[2])
    if shape == "trapezoid":
        return (p[0], p[1], p[2], p[3])
    if shape == "left_shoulder":
        return (-INF, -INF, p[0], p[1])
    return (p[0], p[1], INF, INF)  # right_shoulder


def _problem_in(rows: np.ndarray, bounds: np.ndarray, names: list[str], dtype: str) -> str | None:
    """Why the ordered trapezoids `rows` (m, 4) with switch points `bounds` are no partition
    in `dtype`, or None: terms before switch point k are 0 at and right of it (right of
    their end they are by shape), terms after k + 1 start at or right of it."""
    cast = rows.astype(dtype)
    c = bounds.astype(dtype)
    starts, ends = cast[:, 0], cast[:, 3]
    for k in range(1, len(rows) - 1):
        ck = c[k - 1]
        last = int(np.argmax(ends[:k]))  # the term that ends last before k
        if not np.isfinite(ck):
            return f"{names[last]} never ends, yet {names[k + 1]} follows it"
        # membership.trapezoid is 0 at x = d only on a falling slope (c < d)
        nonzero = (ends[:k] == ck) & ~(cast[:k, 2] < ends[:k])
        if np.any(nonzero):
            bad = names[int(np.argmax(nonzero))]
            return f"{bad} is not 0 at its right end {float(ck)!r} ({dtype})"
        early = np.nonzero(starts[k + 1:] < ck)[0]
        if len(early):
            return (f"{names[last]} and {names[k + 1 + int(early[0])]} are both non-zero "
                    f"left of {float(ck)!r}, with a term between them ({dtype})")
    return None


def ruspini_peaks(table: np.ndarray, lo: float, hi: float) -> tuple[float, ...] | None:
    """The peaks P of ordered trapezoids that are triangle(P[k-1], P[k], P[k+1]) with
    shoulders triangle(P0, P0, P1) and triangle(P[m-2], P[m-1], P[m-1]), strictly
    increasing, the universe inside [P0, P[m-1]]; else None. On [P[j], P[j+1]] the two
    active degrees are then (P[j+1] - x) / (P[j+1] - P[j]) and (x - P[j]) / (same), the
    very operations membership.triangle performs there."""
    peaks = table[:, 1]
    feet_l = np.concatenate([[peaks[0]], peaks[:-1]])
    feet_r = np.concatenate([peaks[1:], [peaks[-1]]])
    expected = np.stack([feet_l, peaks, peaks, feet_r], axis=1)
    if np.array_equal(table, expected) and np.all(np.diff(peaks) > 0) and \
            lo >= peaks[0] and hi <= peaks[-1] and \
            all(np.all(np.diff(peaks.astype(d)) > 0) for d in DTYPES):
        return tuple(float(p) for p in peaks)
    return None


def partition_of(var: int, name: str, terms: list[tuple[int, str, tuple]],
                 term_names: tuple[str, ...], universe: tuple[float, float]) -> InputPartition | str:
    """The partition of one input from its (term id, shape, params), or why there is none."""
    if len(terms) < 2:
        return f"input {name!r} has {len(terms)} term(s); the sparse path needs two or more"
    for _, shape, _ in terms:
        if shape not in PARTITION_SHAPES:
            return f"input {name!r} has a {shape} term (partition shapes: " \
                   f"{', '.join(PARTITION_SHAPES)})"
    rows = [(as_trapezoid(shape, p), t) for t, shape, p in terms]
    rows.sort(key=lambda r: (r[0][0], r[0][3], r[1]))
    table = np.asarray([r[0] for r in rows], dtype=np.float64)
    # switch point k: the last right end of the terms before k
    bounds = np.maximum.accumulate(table[:, 3])[:-2]
    names = [term_names[r[1]] for r in rows]
    for dtype in DTYPES:
        problem = _problem_in(table, bounds, names, dtype)
        if problem is not None:
            return f"input {name!r} has overlapping terms: {problem}"
    return InputPartition(var, name, tuple(r[1] for r in rows),
                          tuple(tuple(float(v) for v in r[0]) for r in rows),
                          tuple(float(b) for b in bounds), ruspini_peaks(table, *universe))


def input_partitions(ir, used: list[int]) -> dict[int, InputPartition] | str:
    """The partition of every input in `used` (inputs no rule reads may be anything), or
    the first reason there is none."""
    by_var: dict[int, list] = {v: [] for v in used}
    for g, group in enumerate(ir.static.in_groups):
        for row, (t, v) in enumerate(zip(group.terms, group.inputs)):
            if v in by_var:
                by_var[v].append((t, group.shape, tuple(float(p) for p in ir.params.in_terms[g][row])))
    found = {}
    for v in used:
        universe = (float(ir.params.in_lo[v]), float(ir.params.in_hi[v]))
        part = partition_of(v, ir.input_names[v], sorted(by_var[v]), ir.input_term_names,
                            universe)
        if isinstance(part, str):
            return part
        found[v] = part
    return found
