"""New numbers never retrace: parameters are arrays, structure is static."""

from __future__ import annotations

import numpy as np
import pytest

from digfuzz.compiler import compile_ruleset, kernel_core, with_table
from tests.compiler.test_kernel import grid_table


@pytest.fixture
def counted(monkeypatch):
    traces = {"n": 0}
    original = kernel_core.make_step

    def counting_make_step(static, trace_sets=False):
        step = original(static, trace_sets)

        def traced(params, state, x):
            traces["n"] += 1  # runs once per trace, never per call
            return step(params, state, x)

        return traced

    monkeypatch.setattr(kernel_core, "make_step", counting_make_step)
    return traces


def test_changed_parameters_never_retrace(counted):
    kernel = compile_ruleset(grid_table(), dtype="float64")
    x = np.random.default_rng(0).random((8, 2))
    first = np.asarray(kernel(x)["y"])
    assert counted["n"] == 1
    rng = np.random.default_rng(1)
    results = []
    for _ in range(100):
        weights = rng.uniform(0.1, 1.0, kernel.ir.n_rules)
        peaks = np.sort(rng.uniform(0.3, 0.7, 1))
        in_p = np.asarray(kernel.ir.params.in_terms[0]).copy()
        in_p[1, 1] = peaks[0]  # a.M's peak moves; the triangle stays sorted
        new = kernel.with_params(kernel.ir.params._replace(weights=weights, in_terms=(in_p,)))
        results.append(np.asarray(new(x)["y"]))
    assert counted["n"] == 1
    assert not np.allclose(results[0], first)  # the numbers did take effect
    assert not np.allclose(results[0], results[1])


def test_new_overlaps_are_a_new_structure(counted):
    kernel = compile_ruleset(grid_table(), dtype="float64")
    x = np.random.default_rng(0).random((4, 2))
    kernel(x)
    xs = np.asarray(kernel.ir.params.outputs[0].xs).copy()
    xs[0] = [-1.0, -1.0, 0.5]  # S now reaches into L's support: a new crossing pair
    wider = kernel.with_params(with_table(kernel.ir.params, "outputs[0].xs", xs))
    assert (0, 2) in wider.static.outputs[0].pairs
    wider(x)
    assert counted["n"] == 2
