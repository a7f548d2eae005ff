"""Closed-form defuzzification against a dense numerical reference (float64)."""

from __future__ import annotations

import zlib

import jax
import numpy as np
import pytest

from digfuzz.compiler import exact, kernel_core
from digfuzz.compiler.lower import cell_layout, exact_tables, overlapping_pairs
from digfuzz.compiler.static import Output
from digfuzz.dsl import ast as A

LO, HI = -1.0, 1.0
DENSE = 100_000  # midpoint samples of the numerical reference


def random_terms(rng, n):
    """Continuous piecewise-linear terms of every kind, overlapping at random."""
    terms = []
    for i in range(n):
        kind = ("triangle", "trapezoid", "left_shoulder", "right_shoulder", "points")[i % 5]
        if kind == "triangle":
            p = np.sort(rng.uniform(LO, HI, 3)) + [0, 0.01, 0.02]
        elif kind == "trapezoid":
            p = np.sort(rng.uniform(LO, HI, 4)) + [0, 0.01, 0.02, 0.03]
        elif kind in ("left_shoulder", "right_shoulder"):
            p = np.sort(rng.uniform(LO, HI, 2)) + [0, 0.01]
        else:
            xs = np.sort(rng.uniform(LO, HI, 4)) + [0, 0.01, 0.02, 0.03]
            p = np.ravel(np.column_stack([xs, rng.uniform(0, 1, 4)]))
        terms.append(A.Term(f"t{i}", kind, tuple(float(v) for v in p)))
    return terms


def chained_terms(rng, n):
    """Irregular terms where at most three overlap: each spans a few consecutive random
    breakpoints, shoulders at both ends (the shape of a hand-made partition)."""
    pts = np.sort(rng.uniform(LO + 0.05, HI - 0.05, n + 3))
    terms = [A.Term("t0", "left_shoulder", (float(pts[0]), float(pts[2])))]
    for i in range(1, n - 1):
        a, b, c, d = pts[i:i + 4] if i % 2 else (pts[i], pts[i + 1], pts[i + 1], pts[i + 2])
        shape = "trapezoid" if i % 2 else "triangle"
        params = (a, b, c, d) if shape == "trapezoid" else (a, b, d)
        terms.append(A.Term(f"t{i}", shape, tuple(float(v) for v in params)))
    terms.append(A.Term(f"t{n - 1}", "right_shoulder", (float(pts[-3]), float(pts[-1]))))
    return terms


def dense_mu(tables, y):
    """(T, G) memberships by np.interp on the tables' breakpoints (continuous terms)."""
    xs, ys, yl, yr = tables
    return np.stack([np.interp(y, xs[t], ys[t], left=yl[t], right=yr[t]) for t in range(len(xs))])


def dense_set(mu, concl, alpha, implication, aggregation):
    parts = [np.minimum(a, mu[t]) if implication == "min" else a * mu[t]
             for t, a in zip(concl, alpha)]
    if aggregation == "max":
        return np.max(parts, axis=0)
    total = np.sum(parts, axis=0)
    return np.minimum(1, total) if aggregation == "bounded_sum" else total


def dense_defuzz(mu_y, y, method):
    area = mu_y.sum()
    if method == "centroid":
        return (mu_y * y).sum() / area
    cum = np.cumsum(mu_y)
    k = np.argmax(cum >= area / 2)
    h = y[1] - y[0]
    return y[k] - h / 2 + (area / 2 - (cum[k] - mu_y[k])) / mu_y[k] * h


CASES = [("max", "min"), ("max", "product"), ("bounded_sum", "min"),
         ("unbounded_sum", "min"), ("unbounded_sum", "product"), ("normalized_sum", "product")]


@pytest.mark.parametrize("aggregation, implication", CASES)
def test_closed_form_matches_dense_integration(aggregation, implication):
    rng = np.random.default_rng(zlib.crc32(f"{aggregation}/{implication}".encode()))
    terms = random_terms(rng, 6)
    tables = exact_tables(terms)
    n_rows, n_concl = 24, 9
    concl_terms = rng.integers(0, len(terms), n_concl)
    alpha = rng.uniform(0, 1, (n_rows, n_concl)) * (rng.uniform(size=(n_rows, n_concl)) < 0.7)
    combine = {"max": "max", "bounded_sum": "bounded_sum"}.get(aggregation, "sum")
    out = Output("exact", "centroid", False, False, 2, len(terms),
                 tuple((r, int(t)) for r, t in enumerate(concl_terms)), combine, aggregation)
    pairs = overlapping_pairs(tables[0], tables[2], tables[3]) if combine == "max" else ()
    spec = exact.ExactSpec(implication, combine, pairs, True, aggregation)

    @jax.jit
    def run(alpha):
        piece_term, strength = kernel_core.exact_pieces(out, alpha.T, aggregation, implication)
        iv = exact.intervals(tuple(np.asarray(t) for t in tables), piece_term, strength, spec,
                             np.float64(LO), np.float64(HI))
        return {m: exact.defuzzify(iv, m, LO, HI)[0] for m in ("centroid", "bisector")}

    got = run(alpha)
    y = LO + (np.arange(DENSE) + 0.5) * (HI - LO) / DENSE
    mu = dense_mu(tables, y)
    for row in range(n_rows):
        mu_y = dense_set(mu, concl_terms, alpha[row], implication, aggregation)
        if mu_y.sum() == 0:
            continue
        for method in ("centroid", "bisector"):
            want = dense_defuzz(mu_y, y, method)
            assert abs(float(got[method][row]) - want) <= 1e-6, (row, method)


def test_a_crossing_of_two_clipped_terms_is_exact():
    # Two triangles cross at y = 0 with heights 0.5; clipped at 0.4 and 0.8.
    terms = [A.Term("a", "triangle", (-1.0, -0.5, 0.5)), A.Term("b", "triangle", (-0.5, 0.5, 1.0))]
    tables = tuple(np.asarray(t) for t in exact_tables(terms))
    spec = exact.ExactSpec("min", "max", ((0, 1),), False, "max")
    iv = jax.jit(lambda s: exact.intervals(tables, np.asarray([0, 1]), s, spec, np.float64(LO),
                                           np.float64(HI)))(np.asarray([[0.4, 0.8]]))
    y = LO + (np.arange(1_000_000) + 0.5) * 2e-6
    mu = np.maximum(np.minimum(0.4, np.interp(y, [-1, -0.5, 0.5], [0, 1, 0])),
                    np.minimum(0.8, np.interp(y, [-0.5, 0.5, 1.0], [0, 1, 0])))
    area = float(np.sum(iv["area"]))
    assert area == pytest.approx(mu.sum() * 2e-6, abs=1e-9)
    assert float(np.sum(iv["moment"])) / area == pytest.approx((mu * y).sum() / mu.sum(), abs=1e-9)


@pytest.mark.parametrize("implication", ["min", "product"])
def test_cell_fast_path_matches_dense_integration(implication):
    """Max aggregation runs per cell between breakpoints; it must agree with the dense sum."""
    rng = np.random.default_rng(7 if implication == "min" else 8)
    terms = chained_terms(rng, 5)
    tables = exact_tables(terms)
    spec = exact.ExactSpec(implication, cells=cell_layout(*tables, LO, HI))
    assert len(spec.cells.terms[0]) <= 3
    n_rows = 32
    beta = rng.uniform(0, 1, (len(terms), n_rows)) * (rng.uniform(size=(len(terms), n_rows)) < 0.8)
    tab = tuple(np.asarray(t) for t in tables)

    @jax.jit
    def run(beta):
        return {m: exact.cell_defuzzify(tab, beta, spec, np.float64(LO), np.float64(HI), m)[0]
                for m in ("centroid", "bisector")}

    got = run(beta)
    y = LO + (np.arange(DENSE) + 0.5) * (HI - LO) / DENSE
    mu = dense_mu(tables, y)
    checked = 0
    for row in range(n_rows):
        mu_y = dense_set(mu, range(len(terms)), beta[:, row], implication, "max")
        if mu_y.sum() == 0:
            continue
        checked += 1
        for method in ("centroid", "bisector"):
            assert abs(float(got[method][row]) - dense_defuzz(mu_y, y, method)) <= 1e-6
    assert checked > n_rows // 2
