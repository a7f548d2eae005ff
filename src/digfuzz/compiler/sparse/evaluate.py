"""The sparse evaluation: `make_fn(plan) -> fn(params, x) -> y`, pure and jittable.

Per row: clamp, find each partitioned input's pair of active terms by comparing with its
switch points, fuzzify those two (membership.trapezoid, the dense kernel's bits), take the
2^d corners of each output's table (one gather of packed conclusion codes), the strength
of each output term as the max of the corners concluding it (compare-select), and the
centroid from the per-cell closed forms. Everything is elementwise over rows; rows are
padded to whole tiles so no row runs in a vector loop's remainder, whatever N.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..membership import trapezoid
from ..norms import T_NORMS
from .plan import SparsePlan
from .rules import CODE_BITS, NO_RULE, PER_WORD

TILE = 16  # rows: every batch is padded to a multiple (no row in a scalar loop remainder)
CHUNK = 4096
SIXTH = 1 / 6  # rows per lax.map slice of a large batch (temporaries stay in cache)


def _select(col, bounds, rows):
    """rows[j] for each x in col, j the number of bounds <= x: a chain of selects."""
    out = rows[0]
    for k in range(bounds.shape[0]):
        out = jnp.where(col >= bounds[k], rows[k + 1], out)
    return out


def active_terms(col, table, bounds):
    """(pair index int32, lower term's degree, upper term's degree) per row."""
    pair = jnp.zeros(col.shape, jnp.int32)
    for k in range(bounds.shape[0]):
        pair = pair + (col >= bounds[k]).astype(jnp.int32)
    lower = jnp.stack([_select(col, bounds, table[:-1, i]) for i in range(4)], axis=-1)
    upper = jnp.stack([_select(col, bounds, table[1:, i]) for i in range(4)], axis=-1)
    return pair, trapezoid(col, lower), trapezoid(col, upper)


def ruspini_terms(col, bounds, peaks):
    """active_terms of Ruspini triangles: two selected peaks, two divisions."""
    pair = jnp.zeros(col.shape, jnp.int32)
    for k in range(bounds.shape[0]):
        pair = pair + (col >= bounds[k]).astype(jnp.int32)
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


def cell_sums(cells, geometry, beta):
    """(area, moment) of the aggregated set in local coordinates, left folds over cells.
    With t in [0, 1] across a cell, a falling line 1 - t clipped at a and a rising line t
    clipped at b: area = F0(a) + G0(b) - H0(m), moment = F1(a) + G1(b) - H0(m) / 2, m =
    min(a, b, 1/2) (max(p, q) = p + q - min(p, q); min(a, b, 1 - t, t) is symmetric)."""
    zero = jnp.zeros_like(beta[0]) if beta else None
    area = moment = 0
    for q, cell in enumerate(cells):
        lo, width = geometry[q, 0], geometry[q, 1]
        a = beta[cell.falling] if cell.falling >= 0 else zero
        if cell.kind == "plateau":
            cell_area, cell_moment = a, a / 2
        else:
            b = beta[cell.rising] if cell.rising >= 0 else zero
            m = jnp.minimum(jnp.minimum(a, b), 0.5)
            h = m - m * m
            a2, b2 = a * a, b * b
            cell_area = (a - 0.5 * a2) + (b - 0.5 * b2) - h
            cell_moment = (0.5 * a - 0.5 * a2 + SIXTH * a2 * a) + (0.5 * b - SIXTH * b2 * b) - 0.5 * h
        area = area + width * cell_area
        moment = moment + width * (lo * cell_area + width * cell_moment)
    return area, moment


def _rows(plan: SparsePlan):
    """The per-row function on a padded block x (B, n_inputs) -> (B, n_outputs)."""
    slot_of = {p.var: k for k, p in enumerate(plan.partitions)}

    def rows(params, x):
        """x (n_inputs, B), columns contiguous -> list of (B,) outputs."""
        lo, hi = params["in_lo"][:, None], params["in_hi"][:, None]
        finite = jnp.isfinite(x)
        live = jnp.all(finite, axis=0)
        xc = jnp.clip(jnp.where(finite, x, lo), lo, hi)
        active = [ruspini_terms(xc[p.var], params[f"c{k}"], params[f"q{k}"])
                  if p.peaks is not None else
                  active_terms(xc[p.var], params[f"p{k}"], params[f"c{k}"])
                  for k, p in enumerate(plan.partitions)]
        values = []
        for out in plan.outputs:
            o = out.index
            olo, ohi = params["out_lo"][o], params["out_hi"][o]
            fallback = jnp.asarray(jnp.nan, x.dtype) if out.nan_default else \
                params["out_default"][o]
            if out.table is None:
                values.append(jnp.broadcast_to(fallback, live.shape))
                continue
            slots = [slot_of[v] for v in out.table.inputs]
            index = 0
            for k in slots:  # row-major pair cell
                index = index * plan.partitions[k].n_pairs + active[k][0]
            words = jnp.take(params[f"t{o}"].T, index, axis=1)
            n_terms = max([c.falling for c in out.cells] + [c.rising for c in out.cells]) + 1
            beta = term_strengths(out.table, words, [active[k][1:] for k in slots],
                                  n_terms, plan.conjunction)
            area, moment = cell_sums(out.cells, params[f"y{o}"], beta)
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

    def fn(params, x):
        x = jnp.asarray(x, params["in_lo"].dtype)
        n = x.shape[0]
        if n == 0:
            return jnp.zeros((0, n_out), x.dtype)
        pad = -n % TILE
        xp = jnp.concatenate([x, jnp.zeros((pad, x.shape[1]), x.dtype)]) if pad else x
        values = jax.lax.optimization_barrier(rows(params, columns(xp)))
        y = jnp.stack(values, axis=1)
        return y[:n] if pad else y

    return fn
