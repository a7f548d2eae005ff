"""The IR's numbers are a typed pytree (compiler.params.Params): its leaves are exactly the
tables, each named by its path; with_params takes one (and refuses the older dict); the
standalone module embeds it as JSON data and rebuilds the same numbers."""

from __future__ import annotations

import json
import runpy

import jax
import numpy as np
import pytest

from digfuzz.compiler import (
    OutputParams,
    Params,
    compile_ruleset,
    lower,
    named_tables,
    with_table,
)
from digfuzz.compiler.inspect import ir_text
from digfuzz.compiler.module import write_module
from digfuzz.compiler.params import params_from_json, params_to_json
from digfuzz.dsl import ast as A
from digfuzz.errors import CompileError
from tests.compiler.test_kernel import rule, ruleset

# One output of each kind: exact (the uniform partition), grid (gaussians), Sugeno.
OUTPUTS = (
    A.OutputVar("y", A.Range(-1, 1), default=0.0, uses=("lvl",)),
    A.OutputVar("g", A.Range(-1, 1), default=0.0,
                terms=(A.Term("n", "gaussian", (-0.5, 0.2)), A.Term("p", "gaussian", (0.5, 0.2)))),
    A.OutputVar("s", A.Range(-1, 1), default=0.0,
                terms=(A.Term("lo", "constant", (-0.5,)), A.Term("hi", "linear", (0.0, 1.0, 0.0)))),
)
TABLES = ["in_lo", "in_hi", "in_terms[0]", "weights", "event_thr", "counter_thr",
          "counter_rearm", "counter_gap", "counter_repeat", "activation_thr", "out_lo", "out_hi",
          "out_default", "outputs[0].xs", "outputs[0].ys", "outputs[0].yl", "outputs[0].yr",
          "outputs[1].groups[0]", "outputs[2].coef"]


def three_kinds():
    return ruleset([rule(A.Is("a", "S"), ("y", "S"), ("g", "n"), ("s", "lo")),
                    rule(A.Is("a", "L"), ("y", "L"), ("g", "p"), ("s", "hi"))], outputs=OUTPUTS)


@pytest.fixture(scope="module")
def ir():
    return lower(three_kinds())


def test_params_is_a_pytree_whose_leaves_are_exactly_the_tables(ir):
    p = ir.params
    assert isinstance(p, Params) and all(isinstance(o, OutputParams) for o in p.outputs)
    assert [name for name, _ in named_tables(p)] == TABLES
    assert [o.kind for o in ir.static.outputs] == ["exact", "grid", "sugeno"]
    leaves = jax.tree_util.tree_leaves(p)
    assert len(leaves) == len(TABLES)
    assert all(isinstance(t, np.ndarray) and t.dtype == np.float64 for t in leaves)
    np.testing.assert_array_equal(p.outputs[2].coef, [[-0.5, 0.0, 0.0], [0.0, 1.0, 0.0]])
    kernel = compile_ruleset(ir)
    cast = jax.tree_util.tree_leaves(kernel)  # the kernel's leaves: the same tables, cast
    assert [np.shape(t) for t in cast] == [t.shape for t in leaves]
    assert all(np.asarray(t).dtype == np.float32 for t in cast)


def test_with_params_refuses_a_dict_and_names_the_new_form(ir):
    kernel = compile_ruleset(ir)
    with pytest.raises(CompileError) as err:
        kernel.with_params({"weights": np.ones(2)})
    first = err.value.first
    assert first.code == "bad-params" and "Params" in first.message and "weights" in first.message
    assert "kernel.ir.params._replace(weights=w)" in first.hint


def test_with_params_takes_lists_and_replaced_output_tables(ir):
    kernel = compile_ruleset(ir, dtype="float64")
    x = np.asarray([[0.1, 0.0], [0.9, 0.0]])
    before = np.asarray(kernel.step(kernel.init_state(2), x)[1])
    coef = [[-0.25, 0.0, 0.0], [0.0, 1.0, 0.0]]
    moved = kernel.with_params(with_table(ir.params._replace(weights=[1.0, 0.5]),
                                          "outputs[2].coef", coef))
    assert moved.static == kernel.static and moved._step is kernel._step
    assert isinstance(moved.ir.params.weights, np.ndarray)
    np.testing.assert_array_equal(moved.ir.params.outputs[2].coef, coef)
    after = np.asarray(moved.step(moved.init_state(2), x)[1])
    assert not np.array_equal(after[:, 2], before[:, 2])
    with pytest.raises(KeyError, match="outputs\\[2\\].coef"):
        with_table(ir.params, "o2_coef", coef)
    with pytest.raises(CompileError, match="invalid IR: params.outputs has 2 entries"):
        kernel.with_params(ir.params._replace(outputs=ir.params.outputs[:2]))


def test_the_json_form_round_trips_every_table_bit_for_bit(ir):
    p = ir.params._replace(weights=np.asarray([0.1, 1 / 3]))
    back = params_from_json(json.loads(json.dumps(params_to_json(p))))
    assert jax.tree_util.tree_structure(back) == jax.tree_util.tree_structure(p)
    for (name, want), (_, got) in zip(named_tables(p), named_tables(back)):
        assert got.dtype == np.float64 and got.shape == want.shape, name
        np.testing.assert_array_equal(got, want)
    assert back.outputs[0].coef is None and back.outputs[2].groups == ()


def test_the_standalone_module_rebuilds_the_kernels_params(ir, tmp_path):
    kernel = compile_ruleset(ir)
    mod = runpy.run_path(str(write_module(ir, tmp_path / "three.py")))
    embedded = mod["PARAMS"]
    assert type(embedded).__name__ == "Params" and embedded._fields == Params._fields
    want, got = jax.tree_util.tree_leaves(kernel.params), jax.tree_util.tree_leaves(embedded)
    assert len(got) == len(want)
    for w, g in zip(want, got):
        assert np.asarray(g).dtype == np.asarray(w).dtype
        np.testing.assert_array_equal(np.asarray(g), np.asarray(w))


def test_explain_prints_every_table_by_name(ir):
    text = ir_text(ir)
    for name in ["in_terms[0]"] + [n for n in TABLES if n.startswith("outputs[")]:
        assert f"  {name} (" in text, name
