"""Closed-form defuzzification of piecewise-linear output sets (docs/semantics.md §5.1).

Part of the standalone core: imports only jax, numpy, the standard library and its core
siblings. An output set is the combination (max or sum) of *pieces*, each a
piecewise-linear term scaled or clipped by a strength. Between consecutive candidate points
(term breakpoints, clip points, crossings of different pieces' lines, and where a bounded
sum crosses 1) the set is linear, so two-point Gauss-Legendre quadrature on each interval
integrates mu and y*mu exactly; the line it fits also gives the interval's end values for
the bisector and the maxima.

Term tables: xs, ys (T, K) breakpoints padded by repeating the last point; yl, yr (T,)
the values left of x0 and right of x_{K-1}.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from .norms import ordered_sum  # core-import
from .static import CellLayout  # core-import

_GAUSS = 0.5 / 3**0.5  # Gauss-Legendre nodes at mid +- len/(2 sqrt 3)


@dataclass(frozen=True)
class ExactSpec:
    """How one exact output's set is built: the implication clipping or scaling each piece,
    how pieces combine (max, bounded_sum, sum), the crossing pairs of overlapping terms,
    whether terms extend outside their breakpoints, the aggregation (normalized_sum divides
    traced sets) and the per-cell layout of the max fast path (None: the general path)."""

    implication: str
    combine: str = "max"
    pairs: tuple[tuple[int, int], ...] = ()
    outer: bool = False
    aggregation: str = "max"
    cells: CellLayout | None = None


def _safe(den):
    return jnp.where(den == 0, 1, den)


def pl_eval(y, xs, ys, yl, yr):
    """mu_t(y) for every term: y (..., M) -> (..., M, T). Exact off the breakpoints; at a
    jump (a zero-width segment) it takes the right-hand value (only used inside intervals).
    Each value comes from its own segment, knot values exactly: a running sum of the
    segments' rises cancels (1 + (1e-30 - 1) == 0), and a tiny strength clipped by such
    a zero would lose the set wherever the term is tiny but not 0."""
    y = y[..., None]  # (..., M, 1) against (T,)
    k = xs.shape[1]
    val = jnp.where(y > xs[:, -1], yr, ys[:, -1])
    for i in reversed(range(k - 1)):  # the first segment whose right end is > y wins
        x0, x1, y0, y1 = xs[:, i], xs[:, i + 1], ys[:, i], ys[:, i + 1]
        val = jnp.where(y < x1, y0 + (y - x0) / _safe(x1 - x0) * (y1 - y0), val)
    return jnp.where(y < xs[:, 0], yl, val)


def piece_values(y, terms, piece_term, strength, implication):
    """Each piece's value at y (N, M): (N, M, P)."""
    mu = pl_eval(y, *terms)[..., piece_term]
    s = strength[:, None, :]
    return jnp.minimum(s, mu) if implication == "min" else s * mu


def combine(values, how):
    if how == "max":
        return jnp.max(values, axis=-1)
    total = ordered_sum(values, axis=-1)
    return jnp.minimum(1, total) if how == "bounded_sum" else total


def _lines(terms, piece_term, strength, implication, outer):
    """Slope and intercept of every line a piece is made of: (N, P, L) each."""
    xs, ys, yl, yr = (t[piece_term] for t in terms)
    width = xs[:, 1:] - xs[:, :-1]
    slope = (ys[:, 1:] - ys[:, :-1]) / _safe(width)
    slope = jnp.where(width > 0, slope, 0)
    icpt = ys[:, :-1] - slope * xs[:, :-1]
    if outer:
        zero = jnp.zeros_like(yl)[:, None]
        slope = jnp.concatenate([slope, zero, zero], axis=1)
        icpt = jnp.concatenate([icpt, yl[:, None], yr[:, None]], axis=1)
    n = strength.shape[0]
    slope = jnp.broadcast_to(slope, (n,) + slope.shape)
    icpt = jnp.broadcast_to(icpt, (n,) + icpt.shape)
    s = strength[:, :, None]
    if implication == "product":
        return s * slope, s * icpt
    flat = jnp.zeros_like(s)
    return jnp.concatenate([slope, flat], axis=2), jnp.concatenate([icpt, s], axis=2)


def _clip_points(terms, piece_term, strength):
    """Where each rising/falling segment reaches its piece's strength: (N, P*(K-1))."""
    xs, ys = terms[0][piece_term], terms[1][piece_term]
    dy = ys[:, 1:] - ys[:, :-1]
    x = xs[:, :-1] + (strength[:, :, None] - ys[:, :-1]) * (xs[:, 1:] - xs[:, :-1]) / _safe(dy)
    x = jnp.where(dy != 0, x, jnp.nan)
    return x.reshape(x.shape[0], -1)


def _crossings(slope, icpt, pairs):
    """Crossings of every line of piece p with every line of piece q, (p, q) in pairs."""
    p = jnp.asarray([a for a, _ in pairs], dtype=jnp.int32)
    q = jnp.asarray([b for _, b in pairs], dtype=jnp.int32)
    sp, cp = slope[:, p, :, None], icpt[:, p, :, None]
    sq, cq = slope[:, q, None, :], icpt[:, q, None, :]
    den = sp - sq
    x = jnp.where(den != 0, (cq - cp) / _safe(den), jnp.nan)
    return x.reshape(x.shape[0], -1)


def _tidy(points, lo, hi):
    """Sorted candidates inside [lo, hi]; non-finite ones fall back to lo (zero-width)."""
    points = jnp.where(jnp.isfinite(points), points, lo)
    return jnp.sort(jnp.clip(points, lo, hi), axis=-1)


def _gauss(points):
    x0, x1 = points[:, :-1], points[:, 1:]
    length = x1 - x0
    mid = (x0 + x1) / 2
    g = jnp.stack([mid - _GAUSS * length, mid + _GAUSS * length], axis=-1)
    return x0, x1, length, g


def _cross_one(points, value_at):
    """Extra candidates where a (linear per interval) sum crosses 1 (bounded_sum)."""
    x0, x1, length, g = _gauss(points)
    v = value_at(g.reshape(g.shape[0], -1)).reshape(g.shape)
    slope = (v[..., 1] - v[..., 0]) / _safe(g[..., 1] - g[..., 0])
    root = (x0 + x1) / 2 + (1 - (v[..., 0] + v[..., 1]) / 2) / _safe(slope)
    inside = (slope != 0) & (root > x0) & (root < x1)
    return jnp.where(inside, root, jnp.nan)


def intervals(terms, piece_term, strength, spec, lo, hi):
    """The set as linear intervals: dict of (C-1, N) arrays x0, x1, area, moment, vl, vr.
    strength is (N, P), batch first (this general path sorts per row)."""
    implication, how = spec.implication, spec.combine
    n = strength.shape[0]
    dtype = strength.dtype
    ends = jnp.broadcast_to(jnp.stack([lo, hi]).astype(dtype), (n, 2))
    breaks = jnp.broadcast_to(terms[0].reshape(-1), (n, terms[0].size))
    cands = [ends, breaks]
    if implication == "min":
        cands.append(_clip_points(terms, piece_term, strength))
    if how == "max" and spec.pairs:
        slope, icpt = _lines(terms, piece_term, strength, implication, spec.outer)
        cands.append(_crossings(slope, icpt, spec.pairs))
    points = _tidy(jnp.concatenate(cands, axis=1), lo, hi)

    def raw(y):
        return combine(piece_values(y, terms, piece_term, strength, implication), "sum")

    if how == "bounded_sum":
        points = _tidy(jnp.concatenate([points, _cross_one(points, raw)], axis=1), lo, hi)
    x0, x1, length, g = _gauss(points)
    vals = combine(piece_values(g.reshape(n, -1), terms, piece_term, strength, implication), how)
    vals = jnp.moveaxis(vals.reshape(g.shape), -1, 0)  # -> batch last, like cell_intervals
    return summarize(x0.T, x1.T, length.T, jnp.moveaxis(g, -1, 0).transpose(0, 2, 1),
                     vals.transpose(0, 2, 1))


def summarize(x0, x1, length, g, vals):
    """Per interval: area, moment and end values from the two Gauss values of a line.
    x0, x1, length (I, N); g, vals (2, I, N)."""
    live = length > 0
    area = jnp.where(live, length * (vals[0] + vals[1]) / 2, 0)
    moment = jnp.where(live, length * (g[0] * vals[0] + g[1] * vals[1]) / 2, 0)
    slope = (vals[1] - vals[0]) / _safe(g[1] - g[0])
    mean = (vals[0] + vals[1]) / 2
    vl = jnp.where(live, mean - slope * length / 2, 0)
    vr = jnp.where(live, mean + slope * length / 2, 0)
    return {"x0": x0, "x1": x1, "len": length, "area": area, "moment": moment,
            "vl": vl, "vr": vr, "slope": jnp.where(live, slope, 0)}


def _bisector(iv, total):
    cum = jnp.cumsum(iv["area"], axis=-1)
    half = total / 2
    j = jnp.argmax(cum >= half[:, None], axis=-1)
    take = lambda a: jnp.take_along_axis(a, j[:, None], axis=-1)[:, 0]  # noqa: E731
    rest = half - (take(cum) - take(iv["area"]))
    vl, s = take(iv["vl"]), take(iv["slope"])
    # In units of the interval's height: vl * vl underflows for a tiny strength.
    top = _safe(jnp.maximum(vl, take(iv["vr"])))
    vl, s, rest = vl / top, s / top, rest / top
    root = jnp.sqrt(jnp.maximum(vl * vl + 2 * s * rest, 0))
    t = 2 * rest / _safe(vl + root)
    return take(iv["x0"]) + jnp.clip(t, 0, take(iv["len"]))


def _maxima(iv, lo, hi):
    """(M, mean_of_maximum, smallest, largest) of the set from its intervals' end values."""
    dtype = iv["x0"].dtype
    eps = jnp.finfo(dtype).eps
    top = jnp.maximum(jnp.max(iv["vl"], axis=-1), jnp.max(iv["vr"], axis=-1))
    tol_v = 256 * eps * jnp.maximum(1, top)[:, None]
    tol_x = 256 * eps * (hi - lo)
    at_l = iv["vl"] >= top[:, None] - tol_v
    at_r = iv["vr"] >= top[:, None] - tol_v
    live = iv["len"] > tol_x
    flat = live & at_l & at_r
    plateau = jnp.sum(jnp.where(flat, iv["len"], 0), axis=-1)
    plateau_mid = jnp.sum(jnp.where(flat, iv["len"] * (iv["x0"] + iv["x1"]) / 2, 0), axis=-1)
    # Points where the maximum is reached: ends of intervals that reach it, each once.
    xs = jnp.concatenate([iv["x0"], iv["x1"]], axis=-1)
    hit = jnp.concatenate([at_l & (iv["len"] > 0), at_r & (iv["len"] > 0)], axis=-1)
    order = jnp.argsort(jnp.where(hit, xs, jnp.inf), axis=-1)
    xs_sorted = jnp.take_along_axis(xs, order, axis=-1)
    hit_sorted = jnp.take_along_axis(hit, order, axis=-1)
    prev = jnp.concatenate([jnp.full_like(xs_sorted[:, :1], -jnp.inf), xs_sorted[:, :-1]], axis=-1)
    first = hit_sorted & (xs_sorted > prev + tol_x)
    n_pts = jnp.sum(first, axis=-1)
    pts_mean = jnp.sum(jnp.where(first, xs_sorted, 0), axis=-1) / jnp.maximum(n_pts, 1)
    mom = jnp.where(plateau > tol_x, plateau_mid / _safe(plateau), pts_mean)
    som = jnp.min(jnp.where(hit, xs, jnp.inf), axis=-1)
    lom = jnp.max(jnp.where(hit, xs, -jnp.inf), axis=-1)
    return top, mom, som, lom


def defuzzify(iv, method, lo, hi):
    """(value, fires) of the set described by its intervals, batch last: (I, N) arrays."""
    total = ordered_sum(iv["area"], axis=0)
    fires = total > 0
    safe_total = jnp.where(fires, total, 1)
    if method == "centroid":
        value = ordered_sum(iv["moment"], axis=0) / safe_total
    elif method == "bisector":
        value = _bisector({k: v.T for k, v in iv.items()}, safe_total)
    else:
        _, mom, som, lom = _maxima({k: v.T for k, v in iv.items()}, lo, hi)
        value = {"mean_of_maximum": mom, "smallest_of_maximum": som,
                 "largest_of_maximum": lom}[method]
    value = jnp.where(fires, jnp.clip(value, lo, hi), (lo + hi) / 2)
    return value, fires


def sampled_set(grid, terms, piece_term, strength, spec, iv):
    """The aggregated set on a grid (for traces); NSUM divides by the exact supremum."""
    vals = combine(piece_values(grid, terms, piece_term, strength, spec.implication),
                   spec.combine)
    if spec.aggregation == "normalized_sum":
        sup = jnp.maximum(jnp.max(iv["vl"], axis=0), jnp.max(iv["vr"], axis=0))
        vals = vals / jnp.maximum(1, sup)[:, None]
    return vals



# --- the fast path for max aggregation: cells between consecutive breakpoints ---------------
#
# Between two consecutive breakpoints of all terms, every term is one straight line, so
# a cell only needs its few active terms' clip points and pairwise crossings, sorted by a
# small sorting network, instead of one sort over every candidate of the universe. The cell
# layout (which breakpoints bound a cell, which term segment is active in it) is static;
# the numbers are gathered from the parameter tables in-graph.


def line_table(terms):
    """Slope and intercept of every term's lines, (T*(K+1) + 1,): per term the left outer
    constant, its K-1 segments, the right outer constant; a final all-zero line pads cells."""
    xs, ys, yl, yr = terms
    width = xs[:, 1:] - xs[:, :-1]
    slope = jnp.where(width > 0, (ys[:, 1:] - ys[:, :-1]) / _safe(width), 0)
    icpt = ys[:, :-1] - slope * xs[:, :-1]
    zero = jnp.zeros_like(yl)[:, None]
    slope = jnp.concatenate([zero, slope, zero], axis=1).reshape(-1)
    icpt = jnp.concatenate([yl[:, None], icpt, yr[:, None]], axis=1).reshape(-1)
    pad = jnp.zeros_like(slope[:1])
    return jnp.concatenate([slope, pad]), jnp.concatenate([icpt, pad])


def _network_sort(cols):
    """Odd-even transposition sort of a short list of same-shape arrays, elementwise (so the
    whole sort fuses into one loop over the batch)."""
    cols = list(cols)
    n = len(cols)
    for r in range(n):
        for i in range(r % 2, n - 1, 2):
            a, b = cols[i], cols[i + 1]
            cols[i], cols[i + 1] = jnp.minimum(a, b), jnp.maximum(a, b)
    return cols


def _cell_candidates(beta, s, c, lo, hi, implication):
    """Candidate points of every cell: list of (n_cells, N) arrays. beta (cells, A, N);
    s, c, lo, hi per cell (cells, A) / (cells,), broadcast over the batch."""
    n_slots = s.shape[1]
    s, c = s[:, :, None], c[:, :, None]
    lo, hi = lo[:, None], hi[:, None]
    shape = (beta.shape[0], beta.shape[2])
    cands = [jnp.broadcast_to(lo, shape), jnp.broadcast_to(hi, shape)]
    if implication == "min":
        for a in range(n_slots):
            x = (beta[:, a] - c[:, a]) / _safe(s[:, a])
            cands.append(jnp.where(s[:, a] != 0, x, jnp.nan))
    for a in range(n_slots):
        for b in range(a + 1, n_slots):
            if implication == "min":
                den = s[:, a] - s[:, b]
                cross = jnp.where(den != 0, (c[:, b] - c[:, a]) / _safe(den), jnp.nan)
                cands.append(jnp.broadcast_to(cross, shape))
                for p, q in ((a, b), (b, a)):  # the plateau of p against the line of q
                    x = (beta[:, p] - c[:, q]) / _safe(s[:, q])
                    cands.append(jnp.where(s[:, q] != 0, x, jnp.nan))
            else:
                den = beta[:, a] * s[:, a] - beta[:, b] * s[:, b]
                num = beta[:, b] * c[:, b] - beta[:, a] * c[:, a]
                cands.append(jnp.where(den != 0, num / _safe(den), jnp.nan))
    return [jnp.clip(jnp.where(jnp.isfinite(x), x, lo), lo, hi) for x in cands]


def _monotone_points(b, s, c, lo, hi, implication):
    """Breakpoints of a cell whose slot 0 line falls and slot 1 line rises (lower.py marks
    such layouts monotone), in order by construction, no sort. The falling piece u and
    the rising piece v cross once (u - v never increases), at y*; max(u, v) is u left of
    y* and v right of it, so its only other kinks are u's clip point left of y* and v's
    right of it. b (cells, 2, N); s, c (cells, 2); lo, hi (cells,)."""
    b0, b1 = b[:, 0], b[:, 1]
    s0, c0, s1, c1 = s[:, 0, None], c[:, 0, None], s[:, 1, None], c[:, 1, None]
    lo, hi = lo[:, None], hi[:, None]
    falls, rises = s0 < 0, s1 > 0

    def on_line(level, slope, icpt, ok, fallback):  # where a line reaches `level`
        return jnp.where(ok, (level - icpt) / _safe(slope), fallback)

    def inside(x, a, z):
        return jnp.clip(jnp.where(jnp.isfinite(x), x, a), a, z)

    if implication == "min":
        den = s0 - s1
        y_lines = (c1 - c0) / _safe(den)  # the two lines cross here, at level m
        m = s0 * y_lines + c0
        cross = jnp.where(b0 <= b1, on_line(b0, s1, c1, rises, lo),  # v reaches u's plateau
                          on_line(b1, s0, c0, falls, hi))  # u falls to v's plateau
        y_star = inside(jnp.where((den != 0) & (m <= jnp.minimum(b0, b1)), y_lines, cross),
                        lo, hi)
        clip_u = inside(on_line(b0, s0, c0, falls, lo), lo, y_star)
        clip_v = inside(on_line(b1, s1, c1, rises, hi), y_star, hi)
        shape = b0.shape
        return [jnp.broadcast_to(lo, shape), clip_u, y_star, clip_v, jnp.broadcast_to(hi, shape)]
    den = b0 * s0 - b1 * s1  # product: b0 * line0 = b1 * line1 (one linear equation)
    y_star = inside(jnp.where(den != 0, (b1 * c1 - b0 * c0) / _safe(den), lo), lo, hi)
    shape = b0.shape
    return [jnp.broadcast_to(lo, shape), y_star, jnp.broadcast_to(hi, shape)]


def _cell_pieces(terms, beta, spec, lo, hi):
    """Sorted candidate points per cell (list of (cells, N)) and the set's value at y."""
    cells = spec.cells
    implication = spec.implication
    bounds = jnp.clip(jnp.concatenate([jnp.stack([lo, hi]), terms[0].reshape(-1)]), lo, hi)
    cell_lo = bounds[np.asarray(cells.lo, dtype=np.int32)]
    cell_hi = bounds[np.asarray(cells.hi, dtype=np.int32)]
    slope, icpt = line_table(terms)
    lines = np.asarray(cells.lines, dtype=np.int32)  # (n_cells, A), into line_table
    s, c = slope[lines], icpt[lines]
    padded = jnp.concatenate([beta, jnp.zeros_like(beta[:1])], axis=0)
    b = padded[np.asarray(cells.terms, dtype=np.int32)]  # (n_cells, A, N)
    if cells.monotone:
        cols = _monotone_points(b, s, c, cell_lo, cell_hi, implication)
    else:
        cols = _network_sort(_cell_candidates(b, s, c, cell_lo, cell_hi, implication))
        # Materialise the sorted points once: otherwise XLA re-derives the whole sort inside
        # every fusion that reads a point (measured: ~6x slower on CPU).
        cols, b = jax.lax.optimization_barrier((cols, b))

    def value(y):  # y (cells, N): max over the active pieces, each clipped or scaled
        out = None
        for a in range(s.shape[1]):
            line = s[:, a, None] * y + c[:, a, None]
            piece = jnp.minimum(b[:, a], line) if implication == "min" else b[:, a] * line
            out = piece if out is None else jnp.maximum(out, piece)
        return jnp.maximum(out, 0)

    return cols, value


def _sub_intervals(cols, value):
    """Per sub-interval of every cell: x0, x1, length, Gauss nodes and values."""
    for x0, x1 in zip(cols[:-1], cols[1:]):
        length = x1 - x0
        mid = (x0 + x1) / 2
        g0, g1 = mid - _GAUSS * length, mid + _GAUSS * length
        yield x0, x1, length, (g0, g1), (value(g0), value(g1))


def cell_centroid_sums(terms, beta, spec, lo, hi):
    """(area, moment) of the set, (N,) each, accumulated elementwise (centroid fast path)."""
    cols, value = _cell_pieces(terms, beta, spec, lo, hi)
    area = moment = 0
    for _, _, length, (g0, g1), (v0, v1) in _sub_intervals(cols, value):
        area = area + length * (v0 + v1) / 2
        moment = moment + length * (g0 * v0 + g1 * v1) / 2
    return ordered_sum(area, axis=0), ordered_sum(moment, axis=0)


def cell_intervals(terms, beta, spec, lo, hi):
    """Like `intervals` for max aggregation, from the static cell layout in spec.cells.
    beta (T, N): each term's strength, batch last; returns (I, N) arrays in order."""
    cols, value = _cell_pieces(terms, beta, spec, lo, hi)
    parts = list(_sub_intervals(cols, value))
    n = beta.shape[1]

    def in_order(items):  # (cells, C-1, N) -> (I, N): cells in order, then sub-intervals
        return jnp.stack(items, axis=1).reshape(-1, n)

    x0, x1, length = (in_order([p[k] for p in parts]) for k in range(3))
    g = jnp.stack([in_order([p[3][k] for p in parts]) for k in range(2)])
    vals = jnp.stack([in_order([p[4][k] for p in parts]) for k in range(2)])
    return summarize(x0, x1, length, g, vals)


def cell_defuzzify(terms, beta, spec, lo, hi, method):
    """(value, fires) on the fast path; the centroid never materialises the intervals."""
    if method != "centroid":
        return defuzzify(cell_intervals(terms, beta, spec, lo, hi), method, lo, hi)
    area, moment = cell_centroid_sums(terms, beta, spec, lo, hi)
    fires = area > 0
    value = jnp.where(fires, jnp.clip(moment / jnp.where(fires, area, 1), lo, hi), (lo + hi) / 2)
    return value, fires
