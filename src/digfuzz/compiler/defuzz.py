"""Grid defuzzification (outputs that are not piecewise linear) and Sugeno outputs.

Part of the standalone core: imports only jax. The grid is the documented midpoint
grid y_k = lo + (k + 1/2)(hi - lo)/G (docs/semantics.md §5.1); the kernel passes it in the
output's local coordinates, lo = 0 (§5.3).
"""

from __future__ import annotations

import jax.numpy as jnp

from .norms import ordered_sum, pairwise_sum  # core-import


def midpoint_grid(lo, hi, size, dtype):
    k = jnp.arange(size, dtype=dtype)
    return lo + (k + 0.5) * (hi - lo) / size


def _grid_bisector(mu, grid, step, total):
    """Smallest y where the integral of the step function mu (one cell per grid point)
    reaches half the total."""
    cum = jnp.cumsum(mu, axis=-1) * step
    half = total / 2
    k = jnp.argmax(cum >= half[:, None], axis=-1)
    take = lambda a: jnp.take_along_axis(a, k[:, None], axis=-1)[:, 0]  # noqa: E731
    before = take(cum) - take(mu) * step
    cell_mu = take(mu)
    frac = (half - before) / jnp.where(cell_mu > 0, cell_mu, 1)
    return grid[k] - step / 2 + jnp.clip(frac, 0, step)


def _grid_maxima(mu, grid):
    # Exactly the grid points at the maximum (docs/semantics.md §5.1): the samples are
    # computed directly, so there is no reconstruction error to tolerate.
    top = jnp.max(mu, axis=-1, keepdims=True)
    hit = mu >= top
    count = jnp.sum(hit, axis=-1)
    mom = jnp.sum(jnp.where(hit, grid, 0), axis=-1) / jnp.maximum(count, 1)
    som = jnp.min(jnp.where(hit, grid, jnp.inf), axis=-1)
    lom = jnp.max(jnp.where(hit, grid, -jnp.inf), axis=-1)
    return mom, som, lom


def grid_defuzzify(mu, grid, method, lo, hi):
    """(value, fires) of sets sampled on the grid: mu (N, G)."""
    step = (hi - lo) / grid.shape[0]
    mass = pairwise_sum(mu)
    total = mass * step
    fires = mass > 0
    safe_total = jnp.where(fires, total, 1)
    if method == "centroid":
        value = pairwise_sum(mu * grid) * step / safe_total
    elif method == "bisector":
        value = _grid_bisector(mu, grid, step, safe_total)
    else:
        mom, som, lom = _grid_maxima(mu, grid)
        value = {"mean_of_maximum": mom, "smallest_of_maximum": som,
                 "largest_of_maximum": lom}[method]
    value = jnp.where(fires, jnp.clip(value, lo, hi), (lo + hi) / 2)
    return value, fires


def sugeno(weights, coef, x, method, lo, hi, formula_z=None):
    """Takagi-Sugeno output (§5.2): weights (N, T), coef (T, 1 + n_inputs), x (N, n_inputs).
    The averages are taken of z - lo (the output's local coordinates, §5.3), so their
    float32 error scales with the terms' spread, not with where the universe lies; the
    weighted sum is no average and stays absolute. formula_z: term index -> (N,) values of
    its `function` terms, which replace those columns."""
    local = method != "weighted_sum"
    offset = coef[:, 0] - lo if local else coef[:, 0]
    z = offset + ordered_sum(x[:, None, :] * coef[None, :, 1:], axis=-1)  # no matmul
    for k, zk in (formula_z or {}).items():
        z = z.at[:, k].set(zk - lo if local else zk)
    total = ordered_sum(weights, axis=-1)
    fires = total > 0
    num = ordered_sum(weights * z, axis=-1)
    if local:
        value = lo + num / jnp.where(fires, total, 1)  # not clamped (§5.2)
    else:
        value = jnp.clip(num, lo, hi)
    return jnp.where(fires, value, (lo + hi) / 2), fires
