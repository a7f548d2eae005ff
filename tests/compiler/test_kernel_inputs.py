"""Kernel input errors: every bad shape, name or state given to `kernel(x)`, `step_traced`,
`step` or `init_state` raises KernelInputError (a digfuzz DslError, never a raw
jax/numpy error) whose message names the expected shape and the input names; an empty
batch gives empty outputs; NaN / inf rows give the default and the sensor_fault bit."""

from __future__ import annotations

import numpy as np
import pytest

import digfuzz
from digfuzz.compiler import kernel_core
from digfuzz.errors import CompileError, DslError, KernelInputError

TEXT = """ruleset r
input p3 in [0, 1] { L = right_shoulder(0, 1) }
input Δp3 in [0, 1] { L = right_shoulder(0, 1) }
input θ3 in [0, 1] { L = right_shoulder(0, 1) }
output y in [0, 1] default 0.25 { up = right_shoulder(0, 1) }
output h in [0, 1] default hold { up = right_shoulder(0, 1) }
block b {
  rule 1: if p3 is L and Δp3 is L then y is up
  rule 2: if θ3 is L then h is up
}
"""
NAMES = "p3, Δp3, θ3"
EXPECTED = f"expected inputs of shape (N, 3) for {NAMES}"
ROWS = 5  # one batch size (and 0, 1) for the whole file: each new shape is an XLA compile
FAULTED = kernel_core.NO_RULE_FIRED | kernel_core.SENSOR_FAULT


@pytest.fixture(scope="module")
def k():
    return digfuzz.compile(digfuzz.parse(TEXT))  # float32, the default


def raises(code, call, *args):
    """The KernelInputError of call(*args), checked to carry `code`; returns its text."""
    with pytest.raises(KernelInputError) as info:
        call(*args)
    assert info.value.first.code == code
    return str(info.value)


def rows(n=ROWS, seed=0):
    return np.random.default_rng(seed).uniform(0.1, 0.9, (n, 3))


def test_the_error_is_of_the_digfuzz_family_and_exported():
    assert issubclass(KernelInputError, DslError) and issubclass(KernelInputError, CompileError)
    assert digfuzz.KernelInputError is KernelInputError


def test_a_list_of_the_wrong_length(k):
    text = raises("bad-input-shape", k, [0.1, 0.2])
    assert text.startswith("error: ")  # no file position
    assert EXPECTED in text and "got (2,)" in text and "one row of 3 values" in text


def test_too_few_columns(k):
    text = raises("bad-input-shape", k, np.zeros((ROWS, 2)))
    assert f"{EXPECTED}; got (5, 2)" in text
    assert f"{EXPECTED}; got (5, 2)" in raises("bad-input-shape", k.step_traced, k.init_state(ROWS),
                                               np.zeros((ROWS, 2)))
    assert f"{EXPECTED}; got (5, 2)" in raises("bad-input-shape", k.step,
                                               k.init_state(ROWS), np.zeros((ROWS, 2)))


def test_a_transposed_matrix_is_called_so(k):
    for call in (k, lambda x: k.step(k.init_state(ROWS), x)):
        text = raises("bad-input-shape", call, rows().T)
        assert f"{EXPECTED}; got (3, 5)" in text and "looks transposed" in text
        assert "x.T" in text and "(5, 3)" in text


def test_a_3d_array(k):
    text = raises("bad-input-shape", k, np.zeros((2, ROWS, 3)))
    assert f"{EXPECTED}; got (2, 5, 3), a 3-D array" in text
    assert "3-D" in raises("bad-input-shape", k.step, k.init_state(2), np.zeros((2, ROWS, 3)))


def test_a_scalar_where_rows_are_needed(k):
    assert f"{EXPECTED}; got (), a scalar" in raises("bad-input-shape", k, 0.5)
    assert "a scalar" in raises("bad-input-shape", k.step, k.init_state(1), np.float32(0.5))


def test_a_1d_row_is_one_row_for_step_traced_and_refused_by_step(k):
    row = rows(1)[0]
    one = k.named(k.step_traced(k.init_state(1), row)[1])
    want = k.named(k.step_traced(k.init_state(1), row[None, :])[1])
    assert one["y"].shape == (1,) and float(one["y"][0]) == float(want["y"][0])
    text = raises("bad-input-shape", k.step, k.init_state(1), row)
    assert f"{EXPECTED}; got (3,)" in text and "x[None, :]" in text


def test_an_empty_batch_gives_empty_outputs(k):
    x = np.zeros((0, 3))
    out = k(x)
    assert set(out) == {"y", "h"}
    assert all(v.shape == (0,) and v.dtype == np.float32 for v in out.values())
    state, y, trace = k.step_traced(k.init_state(0), x)
    named = k.named(y)
    assert named["y"].shape == (0,) and trace.status.shape == (0, 2)
    assert state.hold.shape == (0, 2) and state.counts.shape[0] == 0
    state, values = k.step(k.init_state(0), x)
    assert values.shape == (0, 2) and values.dtype == np.float32
    assert state.hold.shape == (0, 2)


def test_a_dict_of_empty_lists_gives_empty_outputs(k):
    out = k({"p3": [], "Δp3": [], "θ3": []})
    assert all(v.shape == (0,) and v.dtype == np.float32 for v in out.values())
    assert k({"p3": [], "Δp3": 0.5, "θ3": []})["y"].shape == (0,)  # scalars broadcast to 0


def test_a_state_for_another_batch_size(k):
    for call in (k.step_traced, k.step):
        text = raises("state-batch", call, k.init_state(ROWS), rows(4))
        assert "batch of 5 rows" in text and "have 4 rows" in text and "init_state(4)" in text


def test_a_state_that_is_not_the_kernels(k):
    assert "init_state(N)" in raises("bad-state", k.step_traced, {}, rows())
    assert "init_state(N)" in raises("bad-state", k.step, None, rows())
    state = k.init_state(ROWS)
    other = state._replace(hold=state.hold[:, :1])  # one output: another kernel's state
    assert "not one of this kernel's states" in raises("bad-state", k.step_traced, other, rows())


def test_a_dict_passed_to_step(k):
    x = {"p3": [0.5] * ROWS, "Δp3": [0.5] * ROWS, "θ3": [0.5] * ROWS}
    text = raises("step-dict", k.step, k.init_state(ROWS), x)
    assert "(N, 3)" in text and f"input_names order ({NAMES})" in text
    assert "kernel(x)" in text and "kernel.step_traced(state, x)" in text


def test_unknown_dict_keys_are_named_with_the_valid_names(k):
    text = raises("unknown-input", k, {"p3": 0.5, "Δp3": 0.5, "θ3": 0.5, "speed": 1.0})
    assert "unknown input(s): speed" in text and f"the inputs are {NAMES}" in text


def test_a_misspelt_key_is_unknown_with_a_suggestion_and_its_input_missing(k):
    with pytest.raises(KernelInputError) as info:
        k({"p3": 0.5, "dp3": 0.5, "θ3": 0.5})
    unknown, missing = info.value.diagnostics
    assert unknown.code == "unknown-input" and "dp3" in unknown.message
    assert unknown.hint == "did you mean 'Δp3' for 'dp3'?"
    assert missing.code == "missing-input" and "missing input(s): Δp3" in missing.message


def test_missing_keys(k):
    text = raises("missing-input", k, {"p3": 0.5})
    assert "missing input(s): Δp3, θ3" in text and f"the inputs are {NAMES}" in text


def test_dict_lists_of_unequal_length_name_each_length(k):
    text = raises("input-lengths", k, {"p3": [0.1, 0.2], "Δp3": [0.1, 0.2, 0.3], "θ3": 0.5})
    assert "p3 has 2 values" in text and "Δp3 has 3 values" in text and "θ3" not in text


def test_a_2d_dict_value(k):
    text = raises("bad-input-shape", k, {"p3": [[0.5]], "Δp3": 0.5, "θ3": 0.5})
    assert "input p3" in text and "(N,)" in text and "(1, 1)" in text


@pytest.mark.parametrize("x", ["abc", None, [[0.1, 0.2, 0.3], [0.1, 0.2]],
                               np.ones((2, 3), complex), {"p3": "a", "Δp3": 0.5, "θ3": 0.5}],
                         ids=["str", "none", "ragged", "complex", "dict-str"])
def test_values_that_are_not_real_numbers(k, x):
    assert "must be" in raises("bad-input-value", k, x)


def test_non_numbers_to_step(k):
    text = raises("bad-input-value", k.step, k.init_state(2), np.full((2, 3), "a"))
    assert "real numbers" in text


@pytest.mark.parametrize("batch", [-1, 2.5, "3", None])
def test_init_state_takes_a_whole_number_of_rows(k, batch):
    assert repr(batch) in raises("bad-batch", k.init_state, batch)


def test_nan_and_inf_rows_give_the_default_and_the_fault_bit(k):
    x = rows()
    x[1, 0], x[2, 1], x[3, 2] = np.nan, np.inf, -np.inf
    bad, good = [1, 2, 3], [0, 4]
    # through __call__: y takes its default 0.25, the hold output the midpoint 0.5
    out = k(x)
    np.testing.assert_array_equal(np.asarray(out["y"])[bad], np.float32(0.25))
    np.testing.assert_array_equal(np.asarray(out["h"])[bad], np.float32(0.5))
    assert np.all(np.isfinite(np.asarray(out["y"])))
    # through step_traced: the same values and status 3 (no_rule_fired | sensor_fault) per output
    start = k.init_state(ROWS)
    state, y, trace = k.step_traced(start, x)
    named = k.named(y)
    status = np.asarray(trace.status)
    np.testing.assert_array_equal(status[bad], FAULTED)
    assert np.all(status[good] & kernel_core.SENSOR_FAULT == 0)
    for name in ("y", "h"):
        np.testing.assert_array_equal(np.asarray(named[name]), np.asarray(out[name]))
    np.testing.assert_array_equal(np.asarray(state.hold)[bad], np.asarray(start.hold)[bad])
    # through step: the same outputs and state
    fast_state, values = k.step(start, x)
    np.testing.assert_array_equal(np.asarray(values[:, 0]), np.asarray(named["y"]))
    np.testing.assert_array_equal(np.asarray(values[:, 1]), np.asarray(named["h"]))
    for got, want in zip(fast_state, state):
        np.testing.assert_array_equal(np.asarray(got), np.asarray(want))


def test_nan_in_a_dict_input_faults_that_row(k):
    out = k({"p3": [0.9, np.nan], "Δp3": 0.9, "θ3": 0.9})
    assert float(out["y"][1]) == pytest.approx(0.25) and float(out["y"][0]) != 0.25


def test_good_inputs_still_agree_across_forms(k):
    x = rows()
    by_matrix = k(x)
    by_list = k(x.tolist())
    by_dict = k({"p3": x[:, 0], "Δp3": x[:, 1], "θ3": x[:, 2]})
    _, fast = k.step(k.init_state(ROWS), x)
    for o, name in enumerate(k.output_names):
        np.testing.assert_array_equal(np.asarray(by_list[name]), np.asarray(by_matrix[name]))
        np.testing.assert_array_equal(np.asarray(by_dict[name]), np.asarray(by_matrix[name]))
        np.testing.assert_array_equal(np.asarray(fast[:, o]), np.asarray(by_matrix[name]))
