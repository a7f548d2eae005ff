"""Closed-form defuzzification of piecewise-linear output sets (docs/semantics.md §5.1).

Part of the standalone core: imports only jax. An output set is the combination (max or
sum) of *pieces*, each a piecewise-linear term scaled or clipped by a strength. Between
consecutive candidate points (term breakpoints, clip points, crossings of different
pieces' lines, and where a bounded sum crosses 1) the set is linear, so two-point
Gauss-Legendre quadrature on each interval integrates mu and y*mu exactly; the line it
fits also gives the interval's end values for the bisector and the maxima.

Term tables: xs, ys (T, K) breakpoints padded by repeating the last point; yl, yr (T,)
the values left of x0 and right of x_{K-1}.
"""

from __future__ import annotations

import jax.numpy as jnp

_GAUSS = 0.5 / 3**0.5  # Gauss-Legendre nodes at mid +- len/(2 sqrt 3)


def _safe(den):
    return jnp.where(den == 0, 1, den)


def pl_eval(y, xs, ys, yl, yr):
    """mu_t(y) for every term: y (..., M) -> (..., M, T). Exact off the breakpoints; at a
    jump (a zero-width segment) it takes the right-hand value (only used inside intervals)."""
    y = y[..., None, None]  # (..., M, 1, 1) against (T, K-1)
    left, width = xs[:, :-1], xs[:, 1:] - xs[:, :-1]
    frac = jnp.where(width > 0, jnp.clip((y - left) / _safe(width), 0, 1), (y >= left) * 1.0)
    val = yl + (ys[:, 0] - yl) * (y[..., 0] >= xs[:, 0])
    val = val + jnp.sum(frac * (ys[:, 1:] - ys[:, :-1]), axis=-1)
    return val + (yr - ys[:, -1]) * (y[..., 0] > xs[:, -1])


def piece_values(y, terms, piece_term, strength, implication):
    """Each piece's value at y (N, M): (N, M, P)."""
    mu = pl_eval(y, *terms)[..., piece_term]
    s = strength[:, None, :]
    return jnp.minimum(s, mu) if implication == "min" else s * mu


def combine(values, how):
    if how == "max":
        return jnp.max(values, axis=-1)
    total = jnp.sum(values, axis=-1)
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
    """The set as linear intervals: dict of (N, C-1) arrays x0, x1, area, moment, vl, vr."""
    implication, how = spec["implication"], spec["combine"]
    n = strength.shape[0]
    dtype = strength.dtype
    ends = jnp.broadcast_to(jnp.stack([lo, hi]).astype(dtype), (n, 2))
    breaks = jnp.broadcast_to(terms[0].reshape(-1), (n, terms[0].size))
    cands = [ends, breaks]
    if implication == "min":
        cands.append(_clip_points(terms, piece_term, strength))
    if how == "max" and spec["pairs"]:
        slope, icpt = _lines(terms, piece_term, strength, implication, spec["outer"])
        cands.append(_crossings(slope, icpt, spec["pairs"]))
    points = _tidy(jnp.concatenate(cands, axis=1), lo, hi)

    def raw(y):
        return combine(piece_values(y, terms, piece_term, strength, implication), "sum")

    if how == "bounded_sum":
        points = _tidy(jnp.concatenate([points, _cross_one(points, raw)], axis=1), lo, hi)
    x0, x1, length, g = _gauss(points)
    vals = combine(piece_values(g.reshape(n, -1), terms, piece_term, strength, implication), how)
    vals = vals.reshape(g.shape)
    live = length > 0
    area = jnp.where(live, length * (vals[..., 0] + vals[..., 1]) / 2, 0)
    moment = jnp.where(live, length * (g[..., 0] * vals[..., 0] + g[..., 1] * vals[..., 1]) / 2, 0)
    slope = (vals[..., 1] - vals[..., 0]) / _safe(g[..., 1] - g[..., 0])
    mean = (vals[..., 0] + vals[..., 1]) / 2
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
    """(value, fires) of the set described by its intervals."""
    total = jnp.sum(iv["area"], axis=-1)
    fires = total > 0
    safe_total = jnp.where(fires, total, 1)
    if method == "centroid":
        value = jnp.sum(iv["moment"], axis=-1) / safe_total
    elif method == "bisector":
        value = _bisector(iv, safe_total)
    else:
        _, mom, som, lom = _maxima(iv, lo, hi)
        value = {"mean_of_maximum": mom, "smallest_of_maximum": som,
                 "largest_of_maximum": lom}[method]
    value = jnp.where(fires, jnp.clip(value, lo, hi), (lo + hi) / 2)
    return value, fires


def sampled_set(grid, terms, piece_term, strength, spec, iv):
    """The aggregated set on a grid (for traces); NSUM divides by the exact supremum."""
    vals = combine(piece_values(grid, terms, piece_term, strength, spec["implication"]),
                   spec["combine"])
    if spec["aggregation"] == "normalized_sum":
        sup = jnp.maximum(jnp.max(iv["vl"], axis=-1), jnp.max(iv["vr"], axis=-1))
        vals = vals / jnp.maximum(1, sup)[:, None]
    return vals

