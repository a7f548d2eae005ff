"""Scalar fuzzy arithmetic for the reference interpreter: shapes, hedges, norms.

Plain Python floats and ``math``, one value at a time, written straight from
docs/semantics.md §2-§4. It shares no code with the JAX kernel on purpose: the two
are held to each other by differential tests, so a shared bug would go unseen (a
membership term's formula key is read with the kernel's decoder: a format, not arithmetic).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache

from ..dsl import vocabulary as voc
from ..dsl.formula import MEMBERSHIP_VARIABLE, Node
from ..dsl.formula_values import degree, evaluate_node
from .formula_ops import is_formula_key, key_formula

# --- membership functions (§2) --------------------------------------------------------------


def triangle(x: float, a: float, b: float, c: float) -> float:
    if x < a or x > c:
        return 0.0
    if x < b:
        return (x - a) / (b - a)
    if x == b:
        return 1.0
    return (c - x) / (c - b)


def trapezoid(x: float, a: float, b: float, c: float, d: float) -> float:
    if x < a or x > d:
        return 0.0
    if x < b:
        return (x - a) / (b - a)
    if x <= c:
        return 1.0
    return (d - x) / (d - c)


def left_shoulder(x: float, a: float, b: float) -> float:
    if x <= a:
        return 1.0
    if x >= b:
        return 0.0
    return (b - x) / (b - a)


def right_shoulder(x: float, a: float, b: float) -> float:
    if x <= a:
        return 0.0
    if x >= b:
        return 1.0
    return (x - a) / (b - a)


def points(x: float, *params: float) -> float:
    xs, ys = params[0::2], params[1::2]
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    for k in range(len(xs) - 1):
        if x <= xs[k + 1]:
            t = (x - xs[k]) / (xs[k + 1] - xs[k])
            return ys[k] + t * (ys[k + 1] - ys[k])
    return ys[-1]  # not reached: x < xs[-1] here


def singleton(x: float, v: float) -> float:
    return 1.0 if x == v else 0.0


def gaussian(x: float, m: float, sigma: float) -> float:
    return math.exp(-((x - m) ** 2) / (2.0 * sigma * sigma))


def bell(x: float, a: float, b: float, c: float) -> float:
    try:
        return 1.0 / (1.0 + abs((x - c) / a) ** (2.0 * b))
    except OverflowError:  # the power is astronomically large: the degree is 0
        return 0.0


def sigmoid(x: float, a: float, c: float) -> float:
    z = -a * (x - c)
    if z > 700.0:  # exp would overflow; 1/(1+e^z) is 0 to double precision
        return 0.0
    return 1.0 / (1.0 + math.exp(z))


def s_shape(x: float, a: float, b: float) -> float:
    if x <= a:
        return 0.0
    if x >= b:
        return 1.0
    t = (x - a) / (b - a)
    if x <= (a + b) / 2.0:
        return 2.0 * t * t
    return 1.0 - 2.0 * (1.0 - t) ** 2


def z_shape(x: float, a: float, b: float) -> float:
    return 1.0 - s_shape(x, a, b)


def pi_shape(x: float, a: float, b: float, c: float, d: float) -> float:
    return s_shape(x, a, b) * z_shape(x, c, d)


def ramp(x: float, start: float, end: float) -> float:
    if start < end:
        return 0.0 if x <= start else 1.0 if x >= end else (x - start) / (end - start)
    return 0.0 if x >= start else 1.0 if x <= end else (start - x) / (start - end)


def rectangle(x: float, start: float, end: float) -> float:
    lo, hi = sorted((start, end))
    return 1.0 if lo <= x <= hi else 0.0


def binary(x: float, start: float, direction: float) -> float:
    if direction > 0:
        return 1.0 if x >= start else 0.0
    return 1.0 if x <= start else 0.0


def cosine(x: float, center: float, width: float) -> float:
    if x < center - width / 2.0 or x > center + width / 2.0:
        return 0.0
    return 0.5 * (1.0 + math.cos(2.0 / width * math.pi * (x - center)))


def concave(x: float, inflection: float, end: float) -> float:
    if inflection <= end and x < end:
        return (end - inflection) / (2.0 * end - inflection - x)
    if inflection > end and x > end:
        return (inflection - end) / (-2.0 * end + inflection + x)
    return 1.0


def spike(x: float, center: float, width: float) -> float:
    return math.exp(-abs(10.0 / width * (x - center)))


def _circle_height(r: float, d: float) -> float:
    """sqrt(r^2 - d^2) / r for 0 <= d, 0 < r, as a product of roots: r^2 underflows for a
    radius below 1e-154 that the checker accepts."""
    return math.sqrt(max(0.0, r - d)) * math.sqrt(r + d) / r


def semi_ellipse(x: float, start: float, end: float) -> float:
    lo, hi = sorted((start, end))
    if x < lo or x > hi:
        return 0.0
    r = (hi - lo) / 2.0
    d = abs(x - (lo + r))
    return _circle_height(r, d)


def arc(x: float, start: float, end: float) -> float:
    r = end - start  # a quarter circle of radius |r| centred at the end, rising to 1 there
    if (x <= start) if r > 0 else (x >= start):
        return 0.0
    if (x >= end) if r > 0 else (x <= end):
        return 1.0
    return _circle_height(abs(r), abs(x - end))


def gaussian_product(x: float, mean_a: float, sigma_a: float, mean_b: float,
                     sigma_b: float) -> float:
    a = gaussian(x, mean_a, sigma_a) if x < mean_a else 1.0
    b = gaussian(x, mean_b, sigma_b) if x > mean_b else 1.0
    return a * b


def sigmoid_difference(x: float, left: float, rising: float, falling: float,
                       right: float) -> float:
    return abs(sigmoid(x, rising, left) - sigmoid(x, falling, right))


def sigmoid_product(x: float, left: float, rising: float, falling: float,
                    right: float) -> float:
    return sigmoid(x, rising, left) * sigmoid(x, falling, right)


def _node(encoded) -> Node:
    op, value, args = encoded
    return Node(op, tuple(_node(a) for a in args), value, 0)


def _by_key(x: float, *params: float) -> float:
    raise ValueError("a membership term is evaluated under its formula key "
                     "(compiler/formula_keys.py), not its shape name")


class Memberships(dict):
    """Shape name -> function; a membership term's formula key gives its formula's degree
    at x - origin (origin 0 on the universe, as the reference evaluates)."""

    def __missing__(self, key):
        if not is_formula_key(key):
            raise KeyError(key)
        return _formula_membership(key)


@lru_cache(maxsize=256)
def _formula_membership(key: str):
    node = _node(key_formula(key))
    return lambda x, origin: degree(evaluate_node(node, {MEMBERSHIP_VARIABLE: x - origin}))


MEMBERSHIP = Memberships({
    "triangle": triangle, "trapezoid": trapezoid, "left_shoulder": left_shoulder,
    "right_shoulder": right_shoulder, "points": points, "singleton": singleton,
    "gaussian": gaussian, "bell": bell, "sigmoid": sigmoid, "s_shape": s_shape,
    "z_shape": z_shape, "pi_shape": pi_shape, "ramp": ramp, "rectangle": rectangle,
    "binary": binary, "cosine": cosine, "concave": concave, "spike": spike,
    "semi_ellipse": semi_ellipse, "arc": arc, "gaussian_product": gaussian_product,
    "sigmoid_difference": sigmoid_difference, "sigmoid_product": sigmoid_product,
    "membership": _by_key,
})
SUGENO_SHAPES = voc.SUGENO_OUTPUT_SHAPES  # the classifications are the language's; the numbers are ours
PIECEWISE_LINEAR = voc.PIECEWISE_LINEAR


def membership(shape: str, params: Sequence[float], x: float) -> float:
    return MEMBERSHIP[shape](x, *params)


def knots(shape: str, p: Sequence[float]) -> list[tuple[float, float]]:
    """A piecewise-linear term as (x, y) knots, x non-decreasing; a repeated x is a jump.

    Constant extension beyond the first and last knot. Used for exact integration,
    where only the open pieces between knots matter, never the value at a jump."""
    if shape == "triangle":
        a, b, c = p
        return [(a, 0.0), (b, 1.0), (c, 0.0)]
    if shape == "trapezoid":
        a, b, c, d = p
        return [(a, 0.0), (b, 1.0), (c, 1.0), (d, 0.0)]
    if shape == "left_shoulder":
        return [(p[0], 1.0), (p[1], 0.0)]
    if shape == "right_shoulder":
        return [(p[0], 0.0), (p[1], 1.0)]
    if shape == "points":
        return list(zip(p[0::2], p[1::2]))
    raise ValueError(f"{shape} is not piecewise linear")


def knot_values(kn: list[tuple[float, float]], p: float, q: float) -> tuple[float, float]:
    """The one-sided end values, at p+ and q-, of the knot function on the open (p, q)
    (p < q, no knot strictly inside)."""
    mid = 0.5 * (p + q)
    if mid <= kn[0][0]:
        return kn[0][1], kn[0][1]
    if mid >= kn[-1][0]:
        return kn[-1][1], kn[-1][1]
    for (x0, y0), (x1, y1) in zip(kn, kn[1:]):
        if x0 <= mid <= x1 and x1 > x0:
            def at(x, x0=x0, y0=y0, x1=x1, y1=y1):
                if x == x0:
                    return y0
                if x == x1:
                    return y1
                return y0 + (y1 - y0) * (x - x0) / (x1 - x0)
            return at(p), at(q)
    raise AssertionError("no piece holds the midpoint")


# --- Tsukamoto: a monotone term's inverse (§5.4) -------------------------------------------


def _s_fraction(a: float) -> float:
    return math.sqrt(a / 2.0) if a <= 0.5 else 1.0 - math.sqrt((1.0 - a) / 2.0)


def _inverse_sigmoid(a: float, slope: float, center: float) -> float:
    if a >= 1.0:
        return math.copysign(math.inf, slope)
    return center - math.log(1.0 / a - 1.0) / slope


def inverse(shape: str, p: Sequence[float], a: float) -> float:
    """The y where the monotone term reaches degree a, 0 < a <= 1."""
    if shape in ("ramp", "right_shoulder"):
        return p[0] + a * (p[1] - p[0])
    if shape == "left_shoulder":
        return p[1] - a * (p[1] - p[0])
    if shape == "s_shape":
        return p[0] + _s_fraction(a) * (p[1] - p[0])
    if shape == "z_shape":
        return p[0] + _s_fraction(1.0 - a) * (p[1] - p[0])
    if shape == "sigmoid":
        return _inverse_sigmoid(a, p[0], p[1])
    if shape == "concave":
        return 2.0 * p[1] - p[0] - (p[1] - p[0]) / a
    if shape == "arc":
        return p[1] - math.sqrt(max(0.0, 1.0 - a * a)) * (p[1] - p[0])
    raise ValueError(f"{shape} has no inverse")


# --- hedges (§3) ------------------------------------------------------------------------------


def _extremely(m: float) -> float:
    return 2.0 * m * m if m <= 0.5 else 1.0 - 2.0 * (1.0 - m) ** 2


def _seldom(m: float) -> float:
    return math.sqrt(m / 2.0) if m <= 0.5 else 1.0 - math.sqrt((1.0 - m) / 2.0)


HEDGES = {
    "not": lambda m: 1.0 - m,
    "very": lambda m: m * m,
    "somewhat": math.sqrt,
    "extremely": _extremely,
    "seldom": _seldom,
}


def apply_hedges(hedges: Sequence[str], m: float) -> float:
    """Right to left: ("not", "very") is not(very(m)), on m clipped to [0, 1] (NaN stays NaN)."""
    if hedges:
        m = 0.0 if m < 0.0 else (1.0 if m > 1.0 else m)
    for h in reversed(hedges):
        m = HEDGES[h](m)
    return m


# --- t-norms and s-norms (§4) -------------------------------------------------------------------


def _drastic_t(a, b):
    return b if a == 1.0 else a if b == 1.0 else 0.0


def _hamacher(a, b):
    return 0.0 if a == 0.0 and b == 0.0 else a * b / (a + b - a * b)


T_NORMS = {
    "min": min,
    "product": lambda a, b: a * b,
    "bounded_difference": lambda a, b: max(0.0, a + b - 1.0),
    "drastic": _drastic_t,
    "einstein": lambda a, b: a * b / (2.0 - (a + b - a * b)),
    "hamacher": _hamacher,
    "nilpotent_min": lambda a, b: min(a, b) if a + b > 1.0 else 0.0,
}


def _drastic_s(a, b):
    return b if a == 0.0 else a if b == 0.0 else 1.0


def _hamacher_sum(a, b):
    # (a+b-2ab)/(1-ab) = 1 - (1-a)(1-b)/(1-ab), with 1-ab written (1-a) + a(1-b): the
    # textbook quotient is 0/0-like near a = b = 1 and there leaves [0, 1] (even 2.0).
    na, nb = 1.0 - a, 1.0 - b
    den = na + a * nb
    return 1.0 if den == 0.0 else 1.0 - na * nb / den


S_NORMS = {
    "max": max,
    "probabilistic_sum": lambda a, b: a + b - a * b,
    "bounded_sum": lambda a, b: min(1.0, a + b),
    "drastic": _drastic_s,
    "einstein_sum": lambda a, b: (a + b) / (1.0 + a * b),
    "hamacher_sum": _hamacher_sum,
    "nilpotent_max": lambda a, b: max(a, b) if a + b < 1.0 else 1.0,
    "normalized_sum": lambda a, b: (a + b) / max(1.0, a + b),
    "unbounded_sum": lambda a, b: a + b,
}

IMPLICATIONS = T_NORMS  # I(alpha, mu) = T(alpha, mu), any t-norm


def fold(norm, values: Sequence[float], empty: float) -> float:
    """n-ary connective: fold left; ``empty`` when there is nothing to fold."""
    if not values:
        return empty
    acc = values[0]
    for v in values[1:]:
        acc = norm(acc, v)
    return acc
