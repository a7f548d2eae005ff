"""The kernel's one convention: `step(state, x) -> (state, y)`, `step_traced` with the
Trace, `named(y)`, typed State/Trace pytrees, and the Kernel itself a pytree; the same for
a standalone module and an export artifact, whose old format is refused by name."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from digfuzz.compiler import compile_ruleset, with_table
from digfuzz.compiler.export import write_export
from digfuzz.compiler.module import write_module
from digfuzz.contract import SampledSet, State, Trace
from digfuzz.contract.artifact import FORMAT, MAGIC_PREFIX
from digfuzz.errors import CompileError, KernelInputError
from digfuzz.runtime.kernels import load_export, load_module
from digfuzz.dsl import ast as A
from tests.compiler.test_kernel import grid_table, rule, ruleset

SOURCE = "ruleset grid_table  # stands in for the .fz text"


@pytest.fixture(scope="module")
def dense():
    return compile_ruleset(grid_table(), dtype="float64", use_sparse=False)


@pytest.fixture(scope="module")
def x():
    return np.random.default_rng(11).uniform(0, 1, (5, 2))


def test_step_is_step_traced_without_the_trace(dense, x):
    state = dense.init_state(len(x))
    assert isinstance(state, State) and state.hold.shape == (5, 1)
    new, y = dense.step(state, x)
    new_t, y_t, trace = dense.step_traced(state, x)
    assert isinstance(new, State) and isinstance(trace, Trace)
    np.testing.assert_array_equal(np.asarray(y), np.asarray(y_t))  # the dense path: same bits
    for a, b in zip(new, new_t):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert y.shape == (5, 1) and trace.rules.shape == (5, 9) and trace.status.dtype == jnp.int32
    assert trace.sets is None
    named = dense.named(y)
    assert list(named) == ["y"]
    np.testing.assert_array_equal(np.asarray(named["y"]), np.asarray(dense(x)["y"]))


def test_step_traced_takes_a_dict_and_step_refuses_one(dense, x):
    row = {"a": x[:, 0], "b": x[:, 1]}
    _, y, _ = dense.step_traced(dense.init_state(5), row)
    np.testing.assert_array_equal(np.asarray(y), np.asarray(dense.step(dense.init_state(5), x)[1]))
    with pytest.raises(KernelInputError) as err:
        dense.step(dense.init_state(5), row)
    assert err.value.diagnostics[0].code == "step-dict"
    with pytest.raises(KernelInputError) as err:
        dense.step({"hold": np.zeros((5, 1))}, x)
    assert err.value.diagnostics[0].code == "bad-state" and "State" in str(err.value)


def test_traced_sets_are_named_sampled_sets(x):
    kernel = compile_ruleset(grid_table(), dtype="float64", trace_sets=True)
    _, _, trace = kernel.step_traced(kernel.init_state(len(x)), x)
    (name, sampled), = trace.sets.items()
    assert name == "y" and isinstance(sampled, SampledSet)
    assert sampled.mu.shape == (len(x), sampled.grid.shape[0])


def test_the_kernel_is_a_pytree_of_its_parameters(dense, x):
    leaves = jax.tree_util.tree_leaves(dense)
    assert len(leaves) == len(jax.tree_util.tree_leaves(dense.params))
    state = dense.init_state(len(x))
    want = np.asarray(dense.step(state, x)[1])
    got = jax.jit(lambda k, s, v: k.step(s, v)[1])(dense, state, jnp.asarray(x))
    np.testing.assert_array_equal(np.asarray(got), want)


def test_a_derivative_through_the_kernels_leaves_is_the_one_through_fn():
    # one input, two rules: a gradient's XLA compile grows fast with the output's cells
    small = compile_ruleset(ruleset([rule(A.Is("a", "S"), ("y", "S")),
                                     rule(A.Is("a", "L"), ("y", "L"))], inputs=("a",)),
                            dtype="float64", use_sparse=False)
    x = jnp.asarray(np.random.default_rng(12).uniform(0.05, 0.95, (4, 1)))
    state = small.init_state(4)

    def through_kernel(k):  # the kernel as the argument: its leaves are what grad sees
        return k.fn(k.params, state, x)[1].sum()

    def through_fn(p):
        return small.fn(with_table(small.params, "in_terms[0]", p), state, x)[1].sum()

    by_kernel = jax.jit(jax.grad(through_kernel))(small).params.in_terms[0]
    by_fn = jax.jit(jax.grad(through_fn))(small.params.in_terms[0])
    np.testing.assert_allclose(np.asarray(by_kernel), np.asarray(by_fn), rtol=0, atol=1e-12)
    assert np.abs(np.asarray(by_fn)).max() > 0


def test_a_sparse_kernel_rebuilt_from_leaves_evaluates_dense(x):
    kernel = compile_ruleset(grid_table(), dtype="float64")
    rebuilt = jax.tree_util.tree_map(lambda a: a, kernel)
    assert rebuilt.evaluation.startswith("dense: rebuilt from its pytree leaves")
    state = kernel.init_state(len(x))
    np.testing.assert_allclose(np.asarray(rebuilt.step(state, x)[1]),
                               np.asarray(kernel.step(state, x)[1]), rtol=0, atol=1e-12)


def test_module_and_export_follow_the_same_convention(dense, x, tmp_path):
    state = dense.init_state(len(x))
    _, want, want_trace = dense.step_traced(state, x)
    module = load_module(write_module(dense.ir, tmp_path / "k.py", dtype="float64"))
    exported = load_export(write_export(dense, tmp_path / "k.dfx", SOURCE), source=SOURCE)
    for form in (module, exported):
        s = form.init_state(len(x))
        assert isinstance(s, State)
        new, y = form.step(s, x)
        _, y_t, trace = form.step_traced(s, x)
        assert isinstance(new, State) and isinstance(trace, Trace)
        np.testing.assert_allclose(np.asarray(y), np.asarray(want), rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.asarray(y_t), np.asarray(want), rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.asarray(trace.rules), np.asarray(want_trace.rules),
                                   rtol=0, atol=1e-12)
        assert list(form.named(y)) == ["y"]


def test_an_export_of_the_old_format_is_refused_by_name(dense, tmp_path):
    path = write_export(dense, tmp_path / "k.dfx", SOURCE)
    blob = path.read_bytes()
    head, _, rest = blob.partition(b"\n")
    assert head == MAGIC_PREFIX + str(FORMAT).encode()
    old = tmp_path / "old.dfx"
    old.write_bytes(MAGIC_PREFIX + b"1\n" + rest)
    with pytest.raises(CompileError) as err:
        load_export(old, source=SOURCE)
    message = str(err.value)
    assert f"format 1, this digfuzz reads format {FORMAT}" in message
    assert "digfuzz compile" in message and "--format export" in message
