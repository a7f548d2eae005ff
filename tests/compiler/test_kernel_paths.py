"""Which path `Kernel.step` takes (docs/semantics.md §10): the sparse one where the
plan applies, chosen again when `with_params` changes the numbers, dense on request, and
named by `kernel.evaluation` and `explain --stage ir`."""

from __future__ import annotations

import numpy as np

from digfuzz.compiler import compile_ruleset
from digfuzz.compiler.inspect import ir_text
from tests.compiler.test_kernel import grid_table


def test_an_eligible_ruleset_runs_sparse_and_explain_says_so():
    kernel = compile_ruleset(grid_table(), dtype="float64")
    assert kernel.evaluation == "sparse"
    assert "sparse: 2 partitioned inputs, 1 outputs" in ir_text(kernel.ir)


def test_use_sparse_false_keeps_it_dense_through_with_params():
    kernel = compile_ruleset(grid_table(), dtype="float64", use_sparse=False)
    assert kernel.evaluation == "dense: compiled with use_sparse=False"
    assert kernel.with_params(kernel.ir.params).evaluation == kernel.evaluation


def test_with_params_plans_again_from_the_new_numbers():
    kernel = compile_ruleset(grid_table(), dtype="float64")
    p = np.array(kernel.ir.params.in_terms[0])
    p[0] = (0.0, 0.0, 0.7)  # a's S now reaches past L's foot: S, M and L overlap at 0.6
    moved = kernel.with_params(kernel.ir.params._replace(in_terms=(p,)))
    assert moved.evaluation.startswith("dense: ") and "'a'" in moved.evaluation
    assert "step: dense (" in ir_text(moved.ir)
    x = np.random.default_rng(3).random((9, 2))
    _, want, _ = moved.step_traced(moved.init_state(9), x)
    _, got = moved.step(moved.init_state(9), x)
    # dense: bits
    np.testing.assert_array_equal(np.asarray(got[:, 0]), np.asarray(moved.named(want)["y"]))


def test_a_batch_above_the_piece_size_runs_in_pieces_with_the_same_rows(monkeypatch):
    from digfuzz.compiler import kernel as kernel_mod

    monkeypatch.setattr(kernel_mod, "SPARSE_PIECE", 64)  # read when step is called
    kernel = compile_ruleset(grid_table(), dtype="float64")
    x = np.random.default_rng(5).random((64 * 3 + 21, 2))
    x[70, 0] = np.inf  # a faulted row inside the second piece keeps its state
    state, y = kernel.step(kernel.init_state(len(x)), x)
    for lo in (0, 64, 128, 192):
        part = x[lo:lo + 64]
        want_state, want = kernel.step(kernel.init_state(len(part)), part)
        np.testing.assert_array_equal(np.asarray(y[lo:lo + 64]), np.asarray(want))
        np.testing.assert_array_equal(np.asarray(state.hold[lo:lo + 64]),
                                      np.asarray(want_state.hold))
    assert np.asarray(state.hold)[70, 0] == np.asarray(kernel.init_state(1).hold)[0, 0]
