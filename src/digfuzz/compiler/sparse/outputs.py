"""Output cells: where each output term is one line, and the closed form of each cell.

Between consecutive breakpoints of an output's terms every term is one straight line. The
sparse path takes outputs whose every cell is one of
  ramps    a term falling from 1 to 0 and/or a term rising from 0 to 1 across the cell
           (a Ruspini partition: uniform triangles, shoulders, triangles whose feet are
           their neighbours' peaks), nothing else non-zero;
  plateau  one term at 1 across the cell (a trapezoid's top, a shoulder's flat end);
  empty    no term non-zero.
Then the area and moment of max(min(a, falling), min(b, rising)) over a cell are
polynomials in the two strengths, summed per term by term_coefficients (evaluate.
cell_sums evaluates them): exact as the closed form of exact.py is.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

NONE = -1  # no term in this role: its strength is 0
TOL = 64 * float(np.finfo(np.float64).eps)  # how far from 0 / 1 a line's end may read


@dataclass(frozen=True)
class OutputCell:
    """One cell in the output's local coordinates (y - lo); `plateau` or `ramps`."""

    lo: float
    width: float
    kind: str  # "ramps" | "plateau"
    falling: int = NONE  # term falling 1 -> 0 (ramps), the flat term (plateau)
    rising: int = NONE  # term rising 0 -> 1 (ramps)


def _line_ends(xs, ys, yl, yr, y0, y1) -> np.ndarray:
    """Each term's values at y0 and y1 along its line inside (y0, y1): (T, 2)."""
    q1, q3 = y0 + (y1 - y0) / 4, y0 + 3 * (y1 - y0) / 4
    v = np.asarray([[np.interp(q, x, y, left=left, right=right) for q in (q1, q3)]
                    for x, y, left, right in zip(xs, ys, yl, yr)])
    return np.stack([1.5 * v[:, 0] - 0.5 * v[:, 1], 1.5 * v[:, 1] - 0.5 * v[:, 0]], axis=1)


def _near(v, target) -> np.ndarray:
    return np.abs(v - target) <= TOL


def _classify(ends, lo, width) -> OutputCell | None:
    live = ~(_near(ends[:, 0], 0) & _near(ends[:, 1], 0))
    ids = np.nonzero(live)[0]
    if not len(ids):
        return None
    if len(ids) == 1 and _near(ends[ids[0]], 1).all():
        return OutputCell(lo, width, "plateau", int(ids[0]))
    roles = {"falling": NONE, "rising": NONE}
    for t in ids:
        v0, v1 = ends[t]
        role = "falling" if _near(v0, 1) and _near(v1, 0) else \
            "rising" if _near(v0, 0) and _near(v1, 1) else None
        if role is None or roles[role] != NONE:
            return OutputCell(lo, width, "bad")
        roles[role] = int(t)
    return OutputCell(lo, width, "ramps", roles["falling"], roles["rising"])


def term_coefficients(cells: tuple[OutputCell, ...], n_terms: int):
    """The closed form summed per term: area = sum_k b_k (A1 + b_k A2) - sum_q Ha_q h_q and
    moment = sum_k b_k (M1 + b_k (M2 + b_k M3)) - sum_q Hm_q h_q, b_k term k's strength,
    h_q = m - m^2 with m = min(a, b, 1/2) over the cells q where both ramps are present.
    Per cell of width w at lo, with t in [0, 1] across it: a plateau adds w b and
    w b (lo + w / 2); a falling ramp clipped at a adds w (a - a^2/2) and w lo (a - a^2/2)
    + w^2 (a/2 - a^2/2 + a^3/6); a rising ramp at b adds w (b - b^2/2) and w lo (b - b^2/2)
    + w^2 (b/2 - b^3/6); max(p, q) = p + q - min(p, q) takes off the overlap min(a, b, t,
    1 - t), of area m - m^2 and moment (m - m^2) / 2 in t. Returns (area (T, 2), moment
    (T, 3), overlap (Q, 2), the overlapping cells' (falling, rising) terms)."""
    area, moment = np.zeros((n_terms, 2)), np.zeros((n_terms, 3))
    overlap, pairs = [], []
    for c in cells:
        w, lo = c.width, c.lo
        if c.kind == "plateau":
            area[c.falling, 0] += w
            moment[c.falling, 0] += w * (lo + w / 2)
            continue
        for t, m2, m3 in ((c.falling, -w * lo / 2 - w * w / 2, w * w / 6),
                          (c.rising, -w * lo / 2, -w * w / 6)):
            if t != NONE:
                area[t] += (w, -w / 2)
                moment[t] += (w * lo + w * w / 2, m2, m3)
        if c.falling != NONE and c.rising != NONE:
            overlap.append((w, w * lo + w * w / 2))
            pairs.append((c.falling, c.rising))
    return area, moment, np.asarray(overlap, dtype=np.float64).reshape(-1, 2), tuple(pairs)


def output_cells(xs, ys, yl, yr, lo: float, hi: float, term_names) -> tuple[OutputCell, ...] | str:
    """The cells of one exact output (term tables as the IR holds them), or why the sparse
    path cannot integrate it."""
    flat = xs.reshape(-1)
    points = np.unique(np.concatenate([[lo, hi], flat[(flat > lo) & (flat < hi)]]))
    cells = []
    for y0, y1 in itertools.pairwise(points):
        cell = _classify(_line_ends(xs, ys, yl, yr, y0, y1), float(y0 - lo), float(y1 - y0))
        if cell is None:
            continue
        if cell.kind == "bad":
            return (f"its terms on [{y0:g}, {y1:g}] are not one falling and one rising "
                    f"0-to-1 line or one plateau (the sparse path integrates Ruspini "
                    f"partitions: {', '.join(term_names)})")
        cells.append(cell)
    return tuple(cells)
