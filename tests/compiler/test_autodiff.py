"""`Kernel.fn` is differentiable: jax.grad of the outputs with respect to term parameters
agrees with central finite differences (docs/semantics.md §11)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from digfuzz.compiler import compile_ruleset, named_tables, with_table
from tests.compiler.test_kernel import grid_table

H = 1e-6  # central-difference step
# Central differences err by h^2 |f'''| / 6 (~1e-12 here: the outputs are smooth in the
# parameters away from a change of structure) plus rounding ~ eps |f| / h ~ 2e-10.
TOLERANCE = 1e-7
# Which entries a central difference can check: every input term parameter (the inputs
# stay inside (0.05, 0.95)); of the output's uniform partition only M's peak. Its feet sit on
# the universe's edges or on each other at 0, where a move changes which terms cross (the
# kernel's fixed structure, IR "pairs"), so the one-sided derivatives differ there.
CHECKED = {"in_terms[0]": None, "outputs[0].xs": [(1, 1)]}


@pytest.fixture(scope="module")
def kernel():
    return compile_ruleset(grid_table(), dtype="float64", use_sparse=False)


@pytest.mark.parametrize("key", sorted(CHECKED))
def test_grad_matches_central_differences(kernel, key):
    x = jnp.asarray(np.random.default_rng(4).uniform(0.05, 0.95, (6, 2)))
    state = kernel.init_state(len(x))
    total = jax.jit(lambda p: kernel.fn(with_table(kernel.params, key, p), state, x)[1].sum())
    p0 = jnp.asarray(dict(named_tables(kernel.params))[key])
    grad = np.asarray(jax.grad(total)(p0))
    entries = CHECKED[key] or list(np.ndindex(p0.shape))
    fd = []
    for idx in entries:
        step = np.zeros(p0.shape)
        step[idx] = H
        fd.append((total(p0 + step) - total(p0 - step)) / (2 * H))
    assert np.abs(fd).max() > 0.01  # the outputs do depend on these parameters
    np.testing.assert_allclose([grad[idx] for idx in entries], fd, rtol=0, atol=TOLERANCE)


def test_fn_is_the_step_without_its_checks(kernel):
    x = np.random.default_rng(5).random((16, 2))
    state = kernel.init_state(16)
    _, want, _ = kernel.step_traced(state, x)
    want = kernel.named(want)
    _, got, _ = jax.jit(kernel.fn)(kernel.params, state, jnp.asarray(x))
    np.testing.assert_array_equal(np.asarray(got[:, 0]), np.asarray(want["y"]))
