"""t-norms, s-norms and implications as plain registries of elementwise jnp functions.

Part of the standalone core: imports only jax (see module.py). Every function takes two
broadcastable arrays in [0, 1] and is safe at the corners (no 0/0).
"""

from __future__ import annotations

import jax.numpy as jnp


def _safe_div(num, den):
    """num / den where den != 0, else 0 (the caller picks the corner value with where)."""
    ok = den != 0
    return jnp.where(ok, num / jnp.where(ok, den, 1), 0)


def t_min(a, b):
    return jnp.minimum(a, b)


def t_product(a, b):
    return a * b


def t_bounded_difference(a, b):
    return jnp.maximum(0, a + b - 1)


def t_drastic(a, b):
    return jnp.where(a == 1, b, jnp.where(b == 1, a, 0))


def t_einstein(a, b):
    return a * b / (2 - (a + b - a * b))


def t_hamacher(a, b):
    return _safe_div(a * b, a + b - a * b)


def t_nilpotent_min(a, b):
    return jnp.where(a + b > 1, jnp.minimum(a, b), 0)


def s_max(a, b):
    return jnp.maximum(a, b)


def s_probabilistic_sum(a, b):
    return a + b - a * b


def s_bounded_sum(a, b):
    return jnp.minimum(1, a + b)


def s_drastic(a, b):
    return jnp.where(a == 0, b, jnp.where(b == 0, a, 1))


def s_einstein_sum(a, b):
    return (a + b) / (1 + a * b)


def s_hamacher_sum(a, b):
    # (a+b-2ab)/(1-ab) rewritten as 1 - (1-a)(1-b)/((1-a) + a(1-b)): the textbook form
    # cancels catastrophically when a and b are both near 1 (it can leave [0, 1]).
    na, nb = 1 - a, 1 - b
    den = na + a * nb
    return jnp.where(den > 0, 1 - na * nb / jnp.where(den > 0, den, 1), 1)


def s_nilpotent_max(a, b):
    return jnp.where(a + b < 1, jnp.maximum(a, b), 1)


def s_normalized_sum(a, b):
    # Pairwise NSUM on degrees equals min(1, a + b); output sets are normalised whole (kernel_core).
    return (a + b) / jnp.maximum(1, a + b)


def s_unbounded_sum(a, b):
    return a + b


T_NORMS = {
    "min": t_min,
    "product": t_product,
    "bounded_difference": t_bounded_difference,
    "drastic": t_drastic,
    "einstein": t_einstein,
    "hamacher": t_hamacher,
    "nilpotent_min": t_nilpotent_min,
}

S_NORMS = {
    "max": s_max,
    "probabilistic_sum": s_probabilistic_sum,
    "bounded_sum": s_bounded_sum,
    "drastic": s_drastic,
    "einstein_sum": s_einstein_sum,
    "hamacher_sum": s_hamacher_sum,
    "nilpotent_max": s_nilpotent_max,
    "normalized_sum": s_normalized_sum,
    "unbounded_sum": s_unbounded_sum,
}

IMPLICATIONS = T_NORMS  # I(alpha, mu) = T(alpha, mu); exact integration for min, product only


def fold(norm, columns, empty):
    """Left fold of a binary norm over a list of arrays; `empty` when the list is empty."""
    if not columns:
        return empty
    acc = columns[0]
    for col in columns[1:]:
        acc = norm(acc, col)
    return acc


UNROLL = 64  # sums over at most this many terms are written as a left fold (ordered_sum)


def ordered_sum(values, axis=-1):
    """Sum along a short axis as an explicit left fold of elementwise adds: XLA CPU picks
    a reduction strategy (and so an addition order) per array shape, which made a row's
    result depend on the batch it was in; elementwise adds are the same at any width."""
    n = values.shape[axis]
    if n == 0 or n > UNROLL:
        return jnp.sum(values, axis=axis)
    moved = jnp.moveaxis(values, axis, 0)
    acc = moved[0]
    for k in range(1, n):
        acc = acc + moved[k]
    return acc


def pairwise_sum(values, axis=-1):
    """Sum along a long axis (a defuzzification grid) by adding its halves until one is
    left: a fixed tree of elementwise adds, so the float32 error grows with log2 of the
    length, not the length (a left fold over 1001 grid points erred by 10 steps), and the
    order does not depend on the shape XLA reduces (docs/semantics.md §5.3)."""
    acc = jnp.moveaxis(values, axis, -1)
    while acc.shape[-1] > 1:
        n = acc.shape[-1]
        if n % 2:  # an odd length carries its last element up unpaired
            acc = jnp.concatenate([acc[..., : n // 2] + acc[..., n // 2 : n - 1],
                                   acc[..., n - 1 :]], axis=-1)
        else:
            acc = acc[..., : n // 2] + acc[..., n // 2 :]
    return acc[..., 0] if acc.shape[-1] else jnp.sum(acc, axis=-1)


def fold_axis(name, registry, values, axis=-1):
    """Fold along an axis; min/max/product/sums use the fast reductions, others a left fold."""
    fast = {"min": jnp.min, "max": jnp.max, "product": jnp.prod, "unbounded_sum": ordered_sum}
    if name in fast:
        return fast[name](values, axis=axis)
    if name in ("bounded_sum", "normalized_sum"):
        return jnp.minimum(1, ordered_sum(values, axis=axis))  # the fold of either is min(1, sum)
    moved = jnp.moveaxis(values, axis, 0)
    return fold(registry[name], list(moved), None)
