"""The jnp registries cover exactly the vocabulary, and each function has its spec values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from digfuzz.compiler import formula_ops, membership, norms, reference_formula
from digfuzz.dsl import formula
from digfuzz.dsl import vocabulary as voc


def test_registries_cover_exactly_the_vocabulary():
    assert set(norms.T_NORMS) == set(voc.T_NORMS)
    assert set(norms.S_NORMS) == set(voc.S_NORMS)
    assert set(norms.IMPLICATIONS) == set(voc.IMPLICATIONS)
    assert set(membership.SHAPE_FUNCTIONS) == set(voc.SHAPES)
    assert set(membership.HEDGE_FUNCTIONS) == set(voc.HEDGES)
    assert set(formula_ops.FORMULA_FUNCTIONS) == set(formula.FUNCTIONS)
    assert set(reference_formula.FUNCTIONS) == set(formula.FUNCTIONS)


GRID = np.linspace(0, 1, 11)
A, B = np.meshgrid(GRID, GRID)


@pytest.mark.parametrize("name", voc.T_NORMS)
def test_t_norm_laws(name):
    t = norms.T_NORMS[name]
    np.testing.assert_allclose(t(A, 1.0), A, atol=1e-15)  # 1 is the identity
    np.testing.assert_allclose(t(A, 0.0), 0 * A, atol=1e-15)
    np.testing.assert_allclose(t(A, B), t(B, A), atol=1e-15)
    assert np.all(np.asarray(t(A, B)) <= np.minimum(A, B) + 1e-15)


@pytest.mark.parametrize("name", voc.S_NORMS)
def test_s_norm_identity(name):
    s = norms.S_NORMS[name]
    np.testing.assert_allclose(s(A, 0.0), A, atol=1e-15)  # 0 is the identity (fold start)
    np.testing.assert_allclose(s(A, B), s(B, A), atol=1e-15)


T_VALUES = {  # (a, b) -> value, worked by hand from docs/semantics.md §4
    "min": ((0.3, 0.6), 0.3), "product": ((0.3, 0.6), 0.18),
    "bounded_difference": ((0.3, 0.6), 0.0), "drastic": ((0.3, 0.6), 0.0),
    "einstein": ((0.5, 0.5), 0.25 / 1.25), "hamacher": ((0.5, 0.5), 0.25 / 0.75),
    "nilpotent_min": ((0.7, 0.6), 0.6),
}
S_VALUES = {
    "max": ((0.3, 0.6), 0.6), "probabilistic_sum": ((0.3, 0.6), 0.72),
    "bounded_sum": ((0.7, 0.6), 1.0), "drastic": ((0.3, 0.6), 1.0),
    "einstein_sum": ((0.5, 0.5), 1 / 1.25), "hamacher_sum": ((0.5, 0.5), 0.5 / 0.75),
    "nilpotent_max": ((0.3, 0.6), 0.6), "normalized_sum": ((0.7, 0.6), 1.0),
    "unbounded_sum": ((0.7, 0.6), 1.3),
}


@pytest.mark.parametrize("name", voc.T_NORMS)
def test_t_norm_values(name):
    (a, b), want = T_VALUES[name]
    assert float(norms.T_NORMS[name](a, b)) == pytest.approx(want, abs=1e-12)


@pytest.mark.parametrize("name", voc.S_NORMS)
def test_s_norm_values(name):
    (a, b), want = S_VALUES[name]
    assert float(norms.S_NORMS[name](a, b)) == pytest.approx(want, abs=1e-12)


def test_corner_cases_are_finite():
    assert float(norms.t_hamacher(0.0, 0.0)) == 0.0
    assert float(norms.s_hamacher_sum(1.0, 1.0)) == 1.0
    assert float(norms.s_nilpotent_max(0.5, 0.5)) == 1.0
    assert float(norms.t_nilpotent_min(0.5, 0.5)) == 0.0


@pytest.mark.parametrize("name, mu, want", [
    ("not", 0.2, 0.8), ("very", 0.5, 0.25), ("somewhat", 0.25, 0.5),
    ("extremely", 0.25, 0.125), ("extremely", 0.75, 0.875),
    ("seldom", 0.32, 0.4), ("seldom", 0.68, 0.6),
])
def test_hedge_values(name, mu, want):
    assert float(membership.HEDGE_FUNCTIONS[name](mu)) == pytest.approx(want, abs=1e-12)


def test_hedges_apply_right_to_left():
    assert float(membership.apply_hedges(("not", "very"), 0.5)) == pytest.approx(0.75)
    assert float(membership.apply_hedges(("very", "not"), 0.5)) == pytest.approx(0.25)


SHAPE_VALUES = [  # shape, params, x, value
    ("triangle", (0, 1, 3), 0.5, 0.5), ("triangle", (0, 1, 3), 2.0, 0.5),
    ("triangle", (0, 1, 3), 1.0, 1.0), ("triangle", (0, 1, 3), -0.1, 0.0),
    ("triangle", (0, 0, 2), 0.0, 1.0), ("triangle", (0, 0, 2), -0.5, 0.0),
    ("triangle", (0, 2, 2), 2.0, 1.0), ("triangle", (0, 2, 2), 2.5, 0.0),
    ("trapezoid", (0, 1, 2, 4), 0.5, 0.5), ("trapezoid", (0, 1, 2, 4), 1.5, 1.0),
    ("trapezoid", (0, 1, 2, 4), 3.0, 0.5), ("trapezoid", (0, 1, 2, 4), 4.5, 0.0),
    ("left_shoulder", (1, 3), 0.0, 1.0), ("left_shoulder", (1, 3), 2.0, 0.5),
    ("left_shoulder", (1, 3), 3.0, 0.0), ("right_shoulder", (1, 3), 2.5, 0.75),
    ("right_shoulder", (1, 3), 5.0, 1.0), ("right_shoulder", (1, 3), 1.0, 0.0),
    ("points", (0, 0.2, 1, 1, 2, 0.4), -1.0, 0.2), ("points", (0, 0.2, 1, 1, 2, 0.4), 1.5, 0.7),
    ("points", (0, 0.2, 1, 1, 2, 0.4), 9.0, 0.4),
    ("singleton", (0.5,), 0.5, 1.0), ("singleton", (0.5,), 0.5001, 0.0),
    ("gaussian", (1, 2), 3.0, math.exp(-0.5)), ("bell", (2, 1, 1), 3.0, 0.5),
    ("sigmoid", (2, 1), 1.0, 0.5), ("sigmoid", (2, 1), 2.0, 1 / (1 + math.exp(-2))),
    ("s_shape", (0, 2), 0.5, 0.125), ("s_shape", (0, 2), 1.5, 0.875), ("s_shape", (0, 2), 3, 1),
    ("z_shape", (0, 2), 0.5, 0.875), ("pi_shape", (0, 2, 4, 6), 3.0, 1.0),
    ("pi_shape", (0, 2, 4, 6), 5.5, 0.125),
]


@pytest.mark.parametrize("shape, params, x, want", SHAPE_VALUES)
def test_shape_values(shape, params, x, want):
    got = membership.SHAPE_FUNCTIONS[shape](np.float64(x), np.asarray(params, dtype=np.float64))
    assert float(got) == pytest.approx(want, abs=1e-12)


def test_points_padding_adds_nothing():
    short = np.asarray([0, 0.2, 1, 1, 2, 0.4])
    padded = np.concatenate([short, [2, 0.4, 2, 0.4]])
    xs = np.linspace(-1, 3, 41)
    np.testing.assert_allclose(membership.points(xs, short), membership.points(xs, padded))


def test_sugeno_shapes_are_not_memberships():
    with pytest.raises(ValueError):
        membership.SHAPE_FUNCTIONS["constant"](0.0, np.asarray([1.0]))


def test_points_read_each_breakpoint_exactly_in_a_batch():
    """A batch at a segment's right end reads that point's y itself: a degree of 5.6e-17
    there (XLA's reciprocal product) made a `seldom` rule fire at 5e-9 where the reference
    says 0 (found by the float64 gap-sequence differential test)."""
    import jax.numpy as jnp  # float64: tests/conftest.py turns x64 on

    p = np.array([30.000000034434773, 0.5, 47.86074321545249, 0.0, 56.857366111369075, 1.0])
    xs = jnp.asarray([[p[0], p[2], p[4], 30.0, p[2]]], jnp.float64)
    got = np.asarray(membership.points(xs, jnp.asarray(p, jnp.float64)))
    np.testing.assert_array_equal(got, [[0.5, 0.0, 1.0, 0.5, 0.0]])
