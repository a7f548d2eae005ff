"""Membership functions and hedges: registries of jnp functions (docs/semantics.md §2, §3).

Part of the standalone core: imports only numpy and jax. A shape function takes x (any shape) and a
params array whose last axis holds the shape's parameters, broadcast against x.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .formula_ops import eval_membership, is_formula_key, key_formula  # core-import


def _ratio(num, den):
    """num / den with a harmless denominator where den == 0 (the caller masks that case)."""
    return num / jnp.where(den == 0, 1, den)


def triangle(x, p):
    a, b, c = p[..., 0], p[..., 1], p[..., 2]
    rise = _ratio(x - a, b - a)
    fall = _ratio(c - x, c - b)
    inside = jnp.where(x < b, rise, jnp.where(x > b, fall, 1))
    return jnp.where((x < a) | (x > c), 0, inside)


def trapezoid(x, p):
    a, b, c, d = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    rise = _ratio(x - a, b - a)
    fall = _ratio(d - x, d - c)
    inside = jnp.where(x < b, rise, jnp.where(x > c, fall, 1))
    return jnp.where((x < a) | (x > d), 0, inside)


def left_shoulder(x, p):
    a, b = p[..., 0], p[..., 1]
    return jnp.where(x <= a, 1, jnp.where(x >= b, 0, _ratio(b - x, b - a)))


def right_shoulder(x, p):
    a, b = p[..., 0], p[..., 1]
    return jnp.where(x <= a, 0, jnp.where(x >= b, 1, _ratio(x - a, b - a)))


def points(x, p):
    """Linear interpolation through (x0,y0)...(xn,yn); p is (..., 2K), padded by repeating
    the last point. Each value comes from its own segment, y0 and yn exactly beyond the
    ends: a running sum of the segments' rises cancels (0.9 + (1e-30 - 0.9) == 0), and a
    tiny degree read as 0 decides whether a rule fires at all. For the same reason a point
    on a segment's right end is y1 itself: XLA divides a batch by a broadcast denominator
    as a product with its reciprocal, which left 0.5 + (1 - 2^-53)(0 - 0.5) = 5.6e-17 there."""
    xs, ys = p[..., 0::2], p[..., 1::2]
    x = jnp.asarray(x)
    k = xs.shape[-1]
    value = ys[..., k - 1]
    for i in reversed(range(k - 1)):  # the first segment whose right end is >= x wins
        x0, x1, y0, y1 = xs[..., i], xs[..., i + 1], ys[..., i], ys[..., i + 1]
        inside = jnp.where(x == x1, y1, y0 + _ratio(x - x0, x1 - x0) * (y1 - y0))
        value = jnp.where(x <= x1, inside, value)
    value = jnp.where(x >= xs[..., k - 1], ys[..., k - 1], value)
    return jnp.where(x <= xs[..., 0], ys[..., 0], value)


def singleton(x, p):
    return jnp.where(x == p[..., 0], 1.0, 0.0).astype(jnp.result_type(x, p))


def gaussian(x, p):
    m, s = p[..., 0], p[..., 1]
    return jnp.exp(-((x - m) ** 2) / (2 * s * s))


def bell(x, p):
    a, b, c = p[..., 0], p[..., 1], p[..., 2]
    return 1 / (1 + jnp.abs((x - c) / a) ** (2 * b))


def sigmoid(x, p):
    a, c = p[..., 0], p[..., 1]
    return 1 / (1 + jnp.exp(-a * (x - c)))


def s_shape(x, p):
    a, b = p[..., 0], p[..., 1]
    t = _ratio(x - a, b - a)
    m = (a + b) / 2
    mid = jnp.where(x <= m, 2 * t * t, 1 - 2 * (1 - t) ** 2)
    return jnp.where(x <= a, 0, jnp.where(x >= b, 1, mid))


def z_shape(x, p):
    return 1 - s_shape(x, p)


def pi_shape(x, p):
    return s_shape(x, p[..., 0:2]) * z_shape(x, p[..., 2:4])


def ramp(x, p):
    s, e = p[..., 0], p[..., 1]
    return jnp.clip((x - s) / (e - s), 0, 1)


def rectangle(x, p):
    s, e = p[..., 0], p[..., 1]
    inside = (x >= jnp.minimum(s, e)) & (x <= jnp.maximum(s, e))
    return jnp.where(inside, 1.0, 0.0).astype(jnp.result_type(x, p))


def binary(x, p):
    s, d = p[..., 0], p[..., 1]
    on = jnp.where(d > 0, x >= s, x <= s)
    return jnp.where(on, 1.0, 0.0).astype(jnp.result_type(x, p))


def cosine(x, p):
    c, w = p[..., 0], p[..., 1]
    wave = 0.5 * (1 + jnp.cos(2 * jnp.pi * (x - c) / w))
    return jnp.where(jnp.abs(x - c) > w / 2, 0, wave)


def concave(x, p):
    i, e = p[..., 0], p[..., 1]
    rising = (i < e) & (x < e)
    falling = (i > e) & (x > e)
    den = jnp.where(rising, 2 * e - i - x, i - 2 * e + x)
    return jnp.where(rising | falling, _ratio(jnp.abs(e - i), den), 1)


def spike(x, p):
    c, w = p[..., 0], p[..., 1]
    return jnp.exp(-jnp.abs(10 * (x - c) / w))


def _unit_circle(t):
    """sqrt(1 - t^2) on |t| <= 1, with a harmless argument elsewhere (masked by callers)."""
    return jnp.sqrt(jnp.maximum(1 - t * t, 0))


def semi_ellipse(x, p):
    s, e = p[..., 0], p[..., 1]
    t = (x - (s + e) / 2) / (jnp.abs(e - s) / 2)
    return jnp.where(jnp.abs(t) <= 1, _unit_circle(t), 0)


def arc(x, p):
    s, e = p[..., 0], p[..., 1]
    t = (x - e) / (e - s)
    return jnp.where(t <= -1, 0, jnp.where(t >= 0, 1, _unit_circle(t)))


def gaussian_product(x, p):
    ma, sa, mb, sb = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    a = jnp.where(x < ma, jnp.exp(-((x - ma) ** 2) / (2 * sa * sa)), 1)
    b = jnp.where(x > mb, jnp.exp(-((x - mb) ** 2) / (2 * sb * sb)), 1)
    return a * b


def _two_sigmoids(x, p):
    left, rise, fall, right = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    return 1 / (1 + jnp.exp(-rise * (x - left))), 1 / (1 + jnp.exp(-fall * (x - right)))


def sigmoid_difference(x, p):
    a, b = _two_sigmoids(x, p)
    return jnp.abs(a - b)


def sigmoid_product(x, p):
    a, b = _two_sigmoids(x, p)
    return a * b


def _sugeno_only(x, p):
    raise ValueError("constant/linear/function terms are Sugeno output values, not membership "
                     "functions")


def _by_key(x, p):
    raise ValueError("a membership term is evaluated under its formula key "
                     "(compiler/formula_keys.py), not its shape name")


class ShapeFunctions(dict):
    """Shape name -> function; a membership term's formula key (formula_ops.FORMULA_KEY)
    gives the function of its formula, evaluated at x - p[..., 0]: p[..., 0] is 0 on
    the universe and the origin's offset in local coordinates (§5.3), so x is absolute."""

    def __missing__(self, key):
        if not is_formula_key(key):
            raise KeyError(key)
        tree = key_formula(key)
        return lambda x, p: eval_membership(tree, x - p[..., 0])


SHAPE_FUNCTIONS = ShapeFunctions({
    "triangle": triangle,
    "trapezoid": trapezoid,
    "left_shoulder": left_shoulder,
    "right_shoulder": right_shoulder,
    "points": points,
    "singleton": singleton,
    "gaussian": gaussian,
    "bell": bell,
    "sigmoid": sigmoid,
    "s_shape": s_shape,
    "z_shape": z_shape,
    "pi_shape": pi_shape,
    "ramp": ramp,
    "rectangle": rectangle,
    "binary": binary,
    "cosine": cosine,
    "concave": concave,
    "spike": spike,
    "semi_ellipse": semi_ellipse,
    "arc": arc,
    "gaussian_product": gaussian_product,
    "sigmoid_difference": sigmoid_difference,
    "sigmoid_product": sigmoid_product,
    "constant": _sugeno_only,
    "linear": _sugeno_only,
    "function": _sugeno_only,
    "membership": _by_key,
})


# Which of a shape's parameters are positions on the universe (the rest are spreads,
# slopes and exponents): moving to the output's local coordinates shifts exactly these.
POSITION_PARAMS = {
    "triangle": (0, 1, 2), "trapezoid": (0, 1, 2, 3), "left_shoulder": (0, 1),
    "right_shoulder": (0, 1), "singleton": (0,), "gaussian": (0,), "bell": (2,),
    "sigmoid": (1,), "s_shape": (0, 1), "z_shape": (0, 1), "pi_shape": (0, 1, 2, 3),
    "ramp": (0, 1), "rectangle": (0, 1), "binary": (0,), "cosine": (0,), "concave": (0, 1),
    "spike": (0,), "semi_ellipse": (0, 1), "arc": (0, 1), "gaussian_product": (0, 2),
    "sigmoid_difference": (0, 3), "sigmoid_product": (0, 3),
}


def to_local(shape, p, origin):
    """The shape's parameters p (..., n) in coordinates relative to `origin` (y - origin);
    `points` holds (x, y) pairs, so its even entries are the positions."""
    n = p.shape[-1]
    index = range(0, n, 2) if shape == "points" else (0,) if is_formula_key(shape) else \
        POSITION_PARAMS.get(shape, ())
    mask = np.zeros(n, bool)
    mask[list(index)] = True
    return jnp.where(mask, p - origin, p)


# --- Tsukamoto: a monotone term's inverse, the y where it reaches a degree a (§5.4) ---------
# Degrees the term never reaches strictly inside its slope give the slope's ends
# (shoulders, ramp, s/z shapes, arc) or +-inf (sigmoid at 0 and 1, concave at 0).


def _span_at(start, end, t):
    return start + t * (end - start)


def _s_inverse(a, p):
    """s_shape's inverse as a fraction of [p0, p1]."""
    return jnp.where(a <= 0.5, jnp.sqrt(a / 2), 1 - jnp.sqrt(jnp.maximum(1 - a, 0) / 2))


INVERSE_FUNCTIONS = {
    "ramp": lambda a, p: _span_at(p[..., 0], p[..., 1], a),
    "right_shoulder": lambda a, p: _span_at(p[..., 0], p[..., 1], a),
    "left_shoulder": lambda a, p: _span_at(p[..., 1], p[..., 0], a),
    "s_shape": lambda a, p: _span_at(p[..., 0], p[..., 1], _s_inverse(a, p)),
    "z_shape": lambda a, p: _span_at(p[..., 0], p[..., 1], _s_inverse(1 - a, p)),
    "sigmoid": lambda a, p: p[..., 1] - jnp.log(1 / a - 1) / p[..., 0],
    "concave": lambda a, p: 2 * p[..., 1] - p[..., 0] - (p[..., 1] - p[..., 0]) / a,
    "arc": lambda a, p: p[..., 1] - jnp.sqrt(jnp.maximum(1 - a * a, 0)) * (p[..., 1] - p[..., 0]),
}


def h_not(mu):
    return 1 - mu


def h_very(mu):
    return mu * mu


def h_somewhat(mu):
    return jnp.sqrt(mu)


def h_extremely(mu):
    return jnp.where(mu <= 0.5, 2 * mu * mu, 1 - 2 * (1 - mu) ** 2)


def h_seldom(mu):
    return jnp.where(mu <= 0.5, jnp.sqrt(mu / 2), 1 - jnp.sqrt((1 - mu) / 2))


HEDGE_FUNCTIONS = {
    "not": h_not,
    "very": h_very,
    "somewhat": h_somewhat,
    "extremely": h_extremely,
    "seldom": h_seldom,
}


def apply_hedges(hedges, mu):
    """Hedges written left to right apply right to left: `not very L` = not(very(L)), on the
    degree clipped to [0, 1], where every hedge is defined (semantics.md §3)."""
    if hedges:
        mu = jnp.clip(mu, 0, 1)
    for name in reversed(hedges):
        mu = HEDGE_FUNCTIONS[name](mu)
    return mu
