"""The sparse evaluation: `make_fn(plan) -> fn(params, x) -> y`, pure and jittable.

Per row: clamp, find each partitioned input's pair of active terms by comparing with its
switch points, fuzzify those two (membership.trapezoid, the dense kernel's bits), take the
2^d corners of each output's table (one gather of packed conclusion codes), the strength
of each output term as the max of the corners concluding it (compare-select), and the
centroid from the closed forms (outputs.term_coefficients). Everything is elementwise
over rows; rows are padded to whole tiles so no row runs in a vector loop's remainder,
whatever N.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..membership import trapezoid
from ..norms import T_NORMS
from .plan import SparseArrays, SparsePlan
from .rules import CODE_BITS, NO_RULE, PER_WORD

TILE = 16  # rows: every batch is padded to a multiple (no row in a scalar loop remainder)


def _select(col, bounds, rows):
    """rows[j] for each x in col, j the number of bounds <= x: a chain of selects."""
    out = rows[0]
    for k in range(bounds.shape[0]):
        out = jnp.where(col >= bounds[k], rows[k + 1], out)
    return out


def pair_index(col, bounds):
    """The pair j of active terms (int32): how many switch points are <= x."""
    pair = jnp.zeros(col.shape, jnp.int32)
    for k in range(bounds.shape[0]):
        pair = pair + (col >= bounds[k]).astype(jnp.int32)
    return pair


def active_terms(col, table, bounds):
    """(pair index int32, lower term's degree, upper term's degree) per row."""
    pair = pair_index(col, bounds)
    lower = jnp.stack([_select(col, bounds, table[:-1, i]) for i in range(4)], axis=-1)
    upper = jnp.stack([_select(col, bounds, table[1:, i]) for i in range(4)], axis=-1)
    return pair, trapezoid(col, lower), trapezoid(col, upper)


def ruspini_terms(col, bounds, peaks):
    """active_terms of Ruspini triangles: two selected peaks, two divisions."""
    pair = pair_index(col, bounds)
    left, right = _select(col, bounds, peaks[:-1]), _select(col, bounds, peaks[1:])
    width = right - left
    return pair, (right - col) / width, (col - left) / width


def term_strengths(table, words, degrees, n_terms, conjunction):
    """Each output term's strength (list of (rows,)): max over the corners concluding it."""
    norm = T_NORMS[conjunction]
    d = len(table.inputs)
    zero = jnp.zeros_like(degrees[0][0])
    beta = [zero] * n_terms
    for corner in range(1 << d):
        alpha = None
        for i in range(d):
            mu = degrees[i][(corner >> i) & 1]
            alpha = mu if alpha is None else norm(alpha, mu)
        for s in range(table.slots):
            slot = corner * table.slots + s
            code = (words[slot // PER_WORD] >> (CODE_BITS * (slot % PER_WORD))) & NO_RULE
            for k in range(n_terms):
                beta[k] = jnp.maximum(beta[k], jnp.where(code == k, alpha, 0))
    return beta


def cell_sums(overlaps, coefficients, beta):
    """(area, moment) of the aggregated set in local coordinates: per term a polynomial in
    its strength, less the overlap of each cell where two ramps meet (outputs.
    term_coefficients); left folds in term order, then cell order."""
    area_c, moment_c, overlap_c = coefficients
    area = moment = 0
    for k, b in enumerate(beta):
        area = area + b * (area_c[k, 0] + b * area_c[k, 1])
        moment = moment + b * (moment_c[k, 0] + b * (moment_c[k, 1] + b * moment_c[k, 2]))
    for q, (f, r) in enumerate(overlaps):
        m = jnp.minimum(jnp.minimum(beta[f], beta[r]), 0.5)
        h = m - m * m
        area = area - overlap_c[q, 0] * h
        moment = moment - overlap_c[q, 1] * h
    return area, moment


def _rows(plan: SparsePlan):
    """The per-row function on a padded block x (B, n_inputs) -> (B, n_outputs)."""
    slot_of = {p.var: k for k, p in enumerate(plan.partitions)}
    overlaps = {out.index: out.overlaps for out in plan.outputs}

    def rows(params: SparseArrays, x):
        """x (n_inputs, B), columns contiguous -> list of (B,) outputs."""
        lo, hi = params.in_lo[:, None], params.in_hi[:, None]
        finite = jnp.isfinite(x)
        live = jnp.all(finite, axis=0)
        xc = jnp.clip(jnp.where(finite, x, lo), lo, hi)
        active = [ruspini_terms(xc[p.var], a.bounds, a.peaks) if p.peaks is not None else
                  active_terms(xc[p.var], a.trapezoids, a.bounds)
                  for p, a in zip(plan.partitions, params.partitions)]
        values = []
        for out, arrays in zip(plan.outputs, params.outputs):
            o = out.index
            olo, ohi = params.out_lo[o], params.out_hi[o]
            fallback = jnp.asarray(jnp.nan, x.dtype) if out.nan_default else params.out_default[o]
            if out.table is None:
                values.append(jnp.broadcast_to(fallback, live.shape))
                continue
            slots = [slot_of[v] for v in out.table.inputs]
            index = 0
            for k in slots:  # row-major pair cell
                index = index * plan.partitions[k].n_pairs + active[k][0]
            words = jnp.take(arrays.table.T, index, axis=1)
            beta = term_strengths(out.table, words, [active[k][1:] for k in slots],
                                  out.n_terms, plan.conjunction)
            coefficients = (arrays.area, arrays.moment, arrays.overlap)
            area, moment = cell_sums(overlaps[o], coefficients, beta)
            fires = (area > 0) & live
            local = jnp.clip(moment / jnp.where(fires, area, 1), 0, ohi - olo)
            values.append(jnp.where(fires, jnp.clip(olo + local, olo, ohi), fallback))
        return values

    return rows


def columns(x):
    """x (N, n) as (n, N) in memory, so the row loop reads each input contiguously and
    vectorises (reading x[:, v] in place runs it element by element, ~4x slower). A
    product with the identity at full precision: XLA would give a plain transpose a
    column-major layout and read x in place anyway. Exact for finite x (x * 1 plus zeros);
    a non-finite entry spreads NaN along its row, which is faulted either way."""
    eye = jnp.eye(x.shape[1], dtype=x.dtype)
    return jax.lax.dot_general(eye, x, (((1,), (1,)), ((), ())),
                               precision=jax.lax.Precision.HIGHEST)


def make_fn(plan: SparsePlan):
    """fn(params, x) -> y: x (N, n_inputs) real, y (N, n_outputs) in params' dtype
    (params = plan.arrays(dtype)). Pure: jit it, vmap it; no state, no trace."""
    rows = _rows(plan)
    n_out = len(plan.outputs)

    def fn(params: SparseArrays, x):
        x = jnp.asarray(x, params.in_lo.dtype)
        n = x.shape[0]
        if n == 0:
            return jnp.zeros((0, n_out), x.dtype)
        pad = -n % TILE
        xp = jnp.concatenate([x, jnp.zeros((pad, x.shape[1]), x.dtype)]) if pad else x
        values = jax.lax.optimization_barrier(rows(params, columns(xp)))
        y = jnp.stack(values, axis=1)
        return y[:n] if pad else y

    return fn
