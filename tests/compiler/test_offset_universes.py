"""float32 outputs on universes far from 0 (docs/semantics.md §5.3): the kernel
defuzzifies in the output's local coordinates y - lo, so its error is a few float32 steps
of the universe's *width* wherever the universe lies, plus the rounding of the result.

A two-term output on [lo, lo + 1], lo up to 1e6: the float64 reference on the same
float32-rounded numbers is the truth; the bound is 8 eps32 of the width (the issue's
goal) plus half a float32 step of the value, which no float32 result can beat."""

from __future__ import annotations

import numpy as np
import pytest

import digfuzz
from digfuzz.compiler import reference as ref
from digfuzz.dsl import parse_checked

EPS32 = float(np.finfo(np.float32).eps)
OFFSETS = (0.0, 22.0, 1e3, 1e5, 1e6)
WIDTH_ULPS = 8

TEXT = """ruleset offset
operators {{ defuzzifier = {defuzz} }}
input x in [0, 1] {{ lo = triangle(0, 0, 1) hi = triangle(0, 1, 1) }}
output y in [{lo}, {hi}] default {lo} {{ a = {a} b = {b} }}
block main {{
  rule 1: if x is lo then y is a
  rule 2: if x is hi then y is b
}}
"""


def f32(v: float) -> str:
    return repr(float(np.float32(v)))


def terms(family: str, lo: float) -> tuple[str, str]:
    at = lambda u: f32(lo + u)  # noqa: E731
    if family == "piecewise":  # the exact path
        return f"triangle({at(0)}, {at(0.25)}, {at(0.5)})", f"triangle({at(0.5)}, {at(0.75)}, {at(1)})"
    if family == "smooth":  # the grid path
        return f"gaussian({at(0.3)}, 0.1)", f"gaussian({at(0.7)}, 0.15)"
    return f"linear({at(0.2)}, 0.25)", f"constant({at(0.9)})"  # Sugeno


CASES = [("piecewise", "centroid"), ("piecewise", "bisector"), ("piecewise", "mean_of_maximum"),
         ("smooth", "centroid"), ("smooth", "bisector"), ("sugeno", "weighted_average")]


@pytest.mark.parametrize("lo", OFFSETS)
@pytest.mark.parametrize(("family", "defuzz"), CASES)
def test_float32_error_is_a_few_steps_of_the_width(family, defuzz, lo):
    a, b = terms(family, lo)
    rs = parse_checked(TEXT.format(defuzz=defuzz, lo=f32(lo), hi=f32(lo + 1), a=a, b=b))
    kernel = digfuzz.compile(rs, dtype="float32")
    xs = np.linspace(0, 1, 65, dtype=np.float32)
    got = np.asarray(kernel({"x": xs})["y"], np.float64)
    want = np.array([ref.evaluate(rs, {"x": float(v)})[1]["y"] for v in xs])
    width = float(np.float32(lo + 1)) - float(np.float32(lo))
    representation = np.spacing(np.maximum(np.abs(got), np.abs(want)).astype(np.float32)) / 2
    excess = np.abs(got - want) - representation
    worst = int(np.argmax(excess))
    assert excess[worst] <= WIDTH_ULPS * EPS32 * width, (
        f"x={xs[worst]}: kernel {got[worst]!r} reference {want[worst]!r}, "
        f"{excess[worst] / (EPS32 * width):.1f} eps32 of the width beyond the rounding")
