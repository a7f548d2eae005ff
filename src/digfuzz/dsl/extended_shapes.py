"""The extended term families for the checker (docs/semantics.md §2.1), one value at a time.

Pure Python, like check_numbers: the checker needs a term's largest value on its universe
(zero-term, tiny-term) and the coverage grids need its values. The kernel and the
reference interpreter have their own definitions (compiler/membership.py,
compiler/reference_math.py), held to these by tests.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

PEAK_SAMPLES = 257  # points per span searched for the peak of a shape with no closed-form peak


def _sig(slope: float, center: float, x: float) -> float:
    z = -slope * (x - center)
    return 0.0 if z > 700.0 else 1.0 / (1.0 + math.exp(z))


def ramp(x: float, s: float, e: float) -> float:
    t = (x - s) / (e - s)
    return min(1.0, max(0.0, t))


def rectangle(x: float, s: float, e: float) -> float:
    return 1.0 if min(s, e) <= x <= max(s, e) else 0.0


def binary(x: float, s: float, d: float) -> float:
    return 1.0 if (x >= s if d > 0 else x <= s) else 0.0


def cosine(x: float, c: float, w: float) -> float:
    if abs(x - c) > w / 2.0:
        return 0.0
    return 0.5 * (1.0 + math.cos(2.0 * math.pi * (x - c) / w))


def concave(x: float, i: float, e: float) -> float:
    if i < e and x < e:
        return (e - i) / (2.0 * e - i - x)
    if i > e and x > e:
        return (i - e) / (i - 2.0 * e + x)
    return 1.0


def spike(x: float, c: float, w: float) -> float:
    return math.exp(-abs(10.0 * (x - c) / w))


def semi_ellipse(x: float, s: float, e: float) -> float:
    c, r = (s + e) / 2.0, abs(e - s) / 2.0
    t = (x - c) / r
    return math.sqrt(1.0 - t * t) if abs(t) <= 1.0 else 0.0


def arc(x: float, s: float, e: float) -> float:
    t = (x - e) / (e - s)
    if t <= -1.0:
        return 0.0
    return 1.0 if t >= 0.0 else math.sqrt(1.0 - t * t)


def gaussian_product(x: float, ma: float, sa: float, mb: float, sb: float) -> float:
    a = math.exp(-((x - ma) ** 2) / (2.0 * sa * sa)) if x < ma else 1.0
    b = math.exp(-((x - mb) ** 2) / (2.0 * sb * sb)) if x > mb else 1.0
    return a * b


def sigmoid_difference(x: float, left: float, rise: float, fall: float, right: float) -> float:
    return abs(_sig(rise, left, x) - _sig(fall, right, x))


def sigmoid_product(x: float, left: float, rise: float, fall: float, right: float) -> float:
    return _sig(rise, left, x) * _sig(fall, right, x)


VALUE: dict[str, Callable[..., float]] = {
    "ramp": ramp, "rectangle": rectangle, "binary": binary, "cosine": cosine,
    "concave": concave, "spike": spike, "semi_ellipse": semi_ellipse, "arc": arc,
    "gaussian_product": gaussian_product, "sigmoid_difference": sigmoid_difference,
    "sigmoid_product": sigmoid_product,
}

# (condition, the rule in words) that makes a term of the family a valid shape.
VALID: dict[str, tuple[Callable[[Sequence[float]], bool], str]] = {
    "ramp": (lambda p: p[0] != p[1], "start != end"),
    "rectangle": (lambda p: p[0] != p[1], "start != end"),
    "binary": (lambda p: p[1] in (1.0, -1.0), "direction 1 (x >= start) or -1 (x <= start)"),
    "cosine": (lambda p: p[1] > 0, "width > 0"),
    "concave": (lambda p: p[0] != p[1], "inflection != end"),
    "spike": (lambda p: p[1] > 0, "width > 0"),
    "semi_ellipse": (lambda p: p[0] != p[1], "start != end"),
    "arc": (lambda p: p[0] != p[1], "start != end"),
    "gaussian_product": (lambda p: p[1] > 0 and p[3] > 0, "sigma_a > 0 and sigma_b > 0"),
    "sigmoid_difference": (lambda p: p[1] != 0 and p[2] != 0, "rising != 0 and falling != 0"),
    "sigmoid_product": (lambda p: p[1] != 0 and p[2] != 0, "rising != 0 and falling != 0"),
}

# Which parameters are positions on the universe (the candidates for the peak).
POSITIONS: dict[str, tuple[int, ...]] = {
    "ramp": (0, 1), "rectangle": (0, 1), "binary": (0,), "cosine": (0,), "concave": (0, 1),
    "spike": (0,), "semi_ellipse": (0, 1), "arc": (0, 1), "gaussian_product": (0, 2),
    "sigmoid_difference": (0, 3), "sigmoid_product": (0, 3),
}


def _clamp(x: float, lo: float, hi: float) -> float:
    return min(hi, max(lo, x))


def peak(shape: str, p: Sequence[float], lo: float, hi: float) -> float:
    """The largest value on [lo, hi]: each family is monotone or unimodal, so it is reached
    at an end, at a position parameter or the middle of two (cosine, spike, semi_ellipse,
    gaussian_product's plateau); sigmoid products and differences are searched on
    PEAK_SAMPLES points between their inflections as well."""
    fn = VALUE[shape]
    pos = [_clamp(p[i], lo, hi) for i in POSITIONS[shape]]
    xs = [lo, hi, *pos, (pos[0] + pos[-1]) / 2.0]
    if shape.startswith("sigmoid_"):
        a, b = min(pos), max(pos)
        xs += [a + (b - a) * k / (PEAK_SAMPLES - 1) for k in range(PEAK_SAMPLES)]
    try:
        return max(fn(x, *p) for x in xs)
    except (OverflowError, ZeroDivisionError):
        return 0.0
