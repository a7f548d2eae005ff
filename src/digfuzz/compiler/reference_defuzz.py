"""Output sets and defuzzifiers for the reference interpreter (docs/semantics.md §5, §7).

Two representations of a Mamdani output set μ_Y on [lo, hi]:

* **exact** (piecewise-linear case): a list of segments ``(x0, x1, m0, m1)`` on which
  μ_Y is linear, m0/m1 the one-sided values at the ends. It is built by collecting
  every candidate breakpoint explicitly (term knots, then clip points, then pairwise
  crossings or the sum crossing 1) and integrated exactly, segment by segment.
* **grid** (everything else): μ_Y sampled at the ``resolution`` cell midpoints and
  integrated with the midpoint rule, as §5.1 prescribes.

Plain Python and ``math``, no arrays: this is the oracle, it only needs to be right.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from . import reference_math as rm

Segment = tuple[float, float, float, float]
TIE = 1e-12  # degrees within this (times max(1, M)) of the maximum count as maximal


def _lerp(v0: float, v1: float, p: float, q: float, x: float) -> float:
    if x == p:
        return v0
    if x == q:
        return v1
    return v0 + (v1 - v0) * (x - p) / (q - p)


def _split(p: float, q: float, cuts: list[float]) -> list[tuple[float, float]]:
    xs = sorted({p, q, *(c for c in cuts if p < c < q)})
    return list(zip(xs, xs[1:]))


def _crossing(p: float, q: float, d0: float, d1: float) -> list[float]:
    """Where the linear d (d0 at p, d1 at q) changes sign strictly inside (p, q)."""
    if (d0 < 0.0 < d1) or (d1 < 0.0 < d0):
        return [p + (q - p) * d0 / (d0 - d1)]
    return []


def exact_segments(conclusions: Sequence[tuple[float, str, tuple]], lo: float, hi: float,
                   implication: str, aggregation: str) -> list[Segment]:
    """μ_Y as linear segments. conclusions: (alpha, shape, params), piecewise-linear shapes;
    implication min/product; aggregation max, bounded_sum, unbounded_sum or normalized_sum."""
    kns = [rm.knots(shape, params) for _, shape, params in conclusions]
    alphas = [a for a, _, _ in conclusions]
    base = sorted({lo, hi, *(x for kn in kns for x, _ in kn if lo < x < hi)})
    out: list[Segment] = []
    for p, q in zip(base, base[1:]):
        raw = [rm.knot_values(kn, p, q) for kn in kns]
        clips = []
        if implication == "min":
            for a, (l, r) in zip(alphas, raw):
                clips += _crossing(p, q, l - a, r - a)
        for p2, q2 in _split(p, q, clips):
            implied = [_implied(a, _lerp(l, r, p, q, p2), _lerp(l, r, p, q, q2), implication)
                       for a, (l, r) in zip(alphas, raw)]
            out += _aggregate_piece(p2, q2, implied, aggregation)
    if aggregation == "normalized_sum":
        top = max([max(m0, m1) for _, _, m0, m1 in out], default=0.0)
        scale = max(1.0, top)
        out = [(x0, x1, m0 / scale, m1 / scale) for x0, x1, m0, m1 in out]
    return out


def _implied(a: float, v0: float, v1: float, implication: str) -> tuple[float, float]:
    """End values of one conclusion on a piece where its term is linear from v0 to v1.

    For min, no clip point lies strictly inside the piece, but one may have rounded onto
    an end (a tiny alpha against a steep term: 0 + 1e-200 == 0). The piece then lies
    wholly on one side of alpha, and the midpoint says which: taking min(a, v) at each
    end instead would give a ramp from v0 to a where the set is flat at a."""
    if implication != "min":
        return a * v0, a * v1
    if (v0 + v1) / 2.0 >= a:
        return a, a
    return v0, v1


def _aggregate_piece(p: float, q: float, implied: list[tuple[float, float]],
                     aggregation: str) -> list[Segment]:
    """Aggregate linear functions on [p, q], splitting where the aggregate has a kink."""
    cuts: list[float] = []
    if aggregation == "max":
        for i in range(len(implied)):
            for j in range(i + 1, len(implied)):
                cuts += _crossing(p, q, implied[i][0] - implied[j][0], implied[i][1] - implied[j][1])
    elif aggregation == "bounded_sum":
        cuts += _crossing(p, q, sum(v for v, _ in implied) - 1.0, sum(v for _, v in implied) - 1.0)
    segs = []
    for p2, q2 in _split(p, q, cuts):
        ends = []
        for x in (p2, q2):
            vals = [_lerp(v0, v1, p, q, x) for v0, v1 in implied]
            if aggregation == "max":
                ends.append(max(vals, default=0.0))
            elif aggregation == "bounded_sum":
                ends.append(min(1.0, math.fsum(vals)))
            else:  # unbounded_sum, normalized_sum (normalised by the caller)
                ends.append(math.fsum(vals))
        segs.append((p2, q2, ends[0], ends[1]))
    return segs


# --- defuzzifying linear segments -----------------------------------------------------------


def segments_area(segs: Sequence[Segment]) -> float:
    return math.fsum((x1 - x0) * (m0 + m1) / 2.0 for x0, x1, m0, m1 in segs)


def segments_moment(segs: Sequence[Segment]) -> float:
    # ∫ y μ over a linear piece, exactly (Simpson is exact for this quadratic).
    return math.fsum((x1 - x0) / 6.0 * (x0 * (2.0 * m0 + m1) + x1 * (m0 + 2.0 * m1))
                     for x0, x1, m0, m1 in segs)


def _solve_partial(x0: float, x1: float, m0: float, m1: float, need: float) -> float:
    """The s in [0, h] with ∫_x0^(x0+s) μ = need, μ linear from m0 to m1."""
    h = x1 - x0
    top = max(m0, m1)
    if top > 0.0:  # in units of the segment's height: m0² underflows for a tiny alpha
        m0, m1, need = m0 / top, m1 / top, need / top
    a = (m1 - m0) / (2.0 * h)
    disc = max(m0 * m0 + 4.0 * a * need, 0.0)
    denom = m0 + math.sqrt(disc)
    s = 2.0 * need / denom if denom > 0.0 else h
    return x0 + min(max(s, 0.0), h)


def segments_bisector(segs: Sequence[Segment]) -> float:
    half = segments_area(segs) / 2.0
    acc = 0.0
    for x0, x1, m0, m1 in segs:
        part = (x1 - x0) * (m0 + m1) / 2.0
        if part > 0.0 and acc + part >= half:
            return _solve_partial(x0, x1, m0, m1, half - acc)
        acc += part
    return segs[-1][1]


def segments_maxima(segs: Sequence[Segment]) -> tuple[list[tuple[float, float]], list[float]]:
    """X* as (intervals of positive length, isolated points)."""
    top = max(max(m0, m1) for _, _, m0, m1 in segs)
    tol = TIE * max(1.0, top)
    intervals, pts = [], []
    for x0, x1, m0, m1 in segs:
        at0, at1 = m0 >= top - tol, m1 >= top - tol
        if at0 and at1:
            intervals.append((x0, x1))
        elif at0:
            pts.append(x0)
        elif at1:
            pts.append(x1)
    return intervals, pts


def maxima_defuzz(intervals, pts, how: str) -> float:
    if how == "smallest_of_maximum":
        return min([a for a, _ in intervals] + pts)
    if how == "largest_of_maximum":
        return max([b for _, b in intervals] + pts)
    length = math.fsum(b - a for a, b in intervals)
    if length > 0.0:
        return math.fsum((b - a) * (a + b) / 2.0 for a, b in intervals) / length
    distinct = sorted(set(pts))
    return math.fsum(distinct) / len(distinct)


def defuzz_segments(segs: Sequence[Segment], how: str) -> float | None:
    """The crisp value, or None when μ_Y has zero area (no rule fired, §7)."""
    area = segments_area(segs) if segs else 0.0
    if not area > 0.0:
        return None
    if how == "centroid":
        return segments_moment(segs) / area
    if how == "bisector":
        return segments_bisector(segs)
    intervals, pts = segments_maxima(segs)
    return maxima_defuzz(intervals, pts, how)


# --- the midpoint grid ------------------------------------------------------------------------


def tsukamoto_value(conclusions) -> float | None:
    """semantics.md §5.4: the average of each firing rule's inverse of its term at the
    rule's strength, weighted by the strength; not clamped; None when no rule fires."""
    fired = [(a, rm.inverse(shape, params, a)) for a, shape, params in conclusions if a > 0]
    total = math.fsum(a for a, _ in fired)
    if total <= 0:
        return None
    zs = [z for _, z in fired]
    if any(math.isinf(z) for z in zs):  # an unreachable degree: the inverse is +-inf
        signs = {math.copysign(1.0, z) for z in zs if math.isinf(z)}
        return math.inf * signs.pop() if len(signs) == 1 else math.nan
    return math.fsum(a * z for a, z in fired) / total


def grid_values(conclusions: Sequence[tuple[float, str, tuple]], lo: float, hi: float, n: int,
                implication: str, aggregation: str) -> tuple[list[float], list[float]]:
    """(y_k, μ_Y(y_k)) at the n cell midpoints y_k = lo + (k + ½)(hi − lo)/n."""
    h = (hi - lo) / n
    ys = [lo + (k + 0.5) * h for k in range(n)]
    imp = rm.IMPLICATIONS[implication]
    agg = rm.S_NORMS[aggregation]
    mus = []
    for y in ys:
        vals = [imp(a, rm.membership(shape, params, y)) for a, shape, params in conclusions]
        mus.append(rm.fold(agg, vals, 0.0))
    if aggregation == "normalized_sum":
        # FCL NSUM: the plain sum, scaled by its supremum (here: over the grid).
        sums = [math.fsum(imp(a, rm.membership(s, p, y)) for a, s, p in conclusions) for y in ys]
        scale = max(1.0, max(sums, default=0.0))
        mus = [v / scale for v in sums]
    return ys, mus


def defuzz_grid(ys: Sequence[float], mus: Sequence[float], lo: float, hi: float,
                how: str) -> float | None:
    total = math.fsum(mus)
    if not total > 0.0:
        return None
    if how == "centroid":
        return math.fsum(y * m for y, m in zip(ys, mus)) / total
    if how == "bisector":
        # μ is constant on each cell under the midpoint rule, so ∫_lo^y μ is piecewise
        # linear in y: solve for the half inside the cell where it is reached.
        h = (hi - lo) / len(ys)
        half, acc = total / 2.0, 0.0
        for k, m in enumerate(mus):
            if m > 0.0 and acc + m >= half:
                return lo + k * h + h * min(max((half - acc) / m, 0.0), 1.0)
            acc += m
        return hi
    top = max(mus)
    tol = TIE * max(1.0, top)
    at = [y for y, m in zip(ys, mus) if m >= top - tol]
    if how == "smallest_of_maximum":
        return at[0]
    if how == "largest_of_maximum":
        return at[-1]
    return math.fsum(at) / len(at)


# --- Takagi-Sugeno (§5.2) --------------------------------------------------------------------


def sugeno_value(weights: Sequence[float], values: Sequence[float], how: str,
                 lo: float, hi: float) -> float | None:
    total = math.fsum(weights)
    if not total > 0.0:
        return None
    s = math.fsum(w * z for w, z in zip(weights, values))
    if how == "weighted_average":
        return s / total
    return min(max(s, lo), hi)


def dense_centroid(mu: Callable[[float], float], lo: float, hi: float,
                   points: int = 100_000, depth: int = 50) -> float:
    """Brute-force centroid of mu on [lo, hi] from samples alone (it knows no breakpoints);
    only for checking the exact integration in tests, and slow.

    Simpson's rule on ``points`` equal cells, exact where mu is linear. A cell where mu is
    visibly not linear (a kink, or a jump: also a ramp to a tiny alpha far narrower than a
    cell) is bisected up to ``depth`` times: without that, one jump costs O(h) and a
    correct centroid misses a 1e-6 tolerance."""
    h = (hi - lo) / points
    xs = [lo + k * h for k in range(points)] + [hi]
    edges = [mu(x) for x in xs]
    mids = [mu(0.5 * (a + b)) for a, b in zip(xs, xs[1:])]
    tol = 1e-9 * max(edges + mids)
    parts = [_simpson_cell(mu, a, b, fa, fm, fb, tol, depth)
             for a, b, fa, fm, fb in zip(xs, xs[1:], edges, mids, edges[1:])]
    den = math.fsum(area for area, _ in parts)
    return math.fsum(m for _, m in parts) / den if den > 0.0 else math.nan


def _simpson_cell(mu, a: float, b: float, fa: float, fm: float, fb: float, tol: float,
                  depth: int) -> tuple[float, float]:
    """(∫ mu, ∫ y mu) over [a, b], bisecting while mu's midpoint is off its chord by > tol."""
    m = 0.5 * (a + b)
    if depth == 0 or abs(fm - 0.5 * (fa + fb)) <= tol:
        w = (b - a) / 6.0  # Simpson: exact for mu linear, so for the quadratic y mu too
        return w * (fa + 4.0 * fm + fb), w * (a * fa + 4.0 * m * fm + b * fb)
    left = _simpson_cell(mu, a, m, fa, mu(0.5 * (a + m)), fm, tol, depth - 1)
    right = _simpson_cell(mu, m, b, fm, mu(0.5 * (m + b)), fb, tol, depth - 1)
    return left[0] + right[0], left[1] + right[1]
