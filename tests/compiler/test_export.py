"""jax.export artifacts: same numbers as the kernel at any batch size; mismatches refused."""

from __future__ import annotations

import json

import numpy as np
import pytest

from digfuzz.cli import main
from digfuzz.compiler import compile_ruleset
from digfuzz.compiler.export import MAGIC, STATE_KEYS, write_export
from digfuzz.runtime.kernels import load_export
from digfuzz.dsl import ast as A
from digfuzz.errors import CompileError
from digfuzz.rulesets import path as ruleset_path
from tests.compiler.test_kernel import grid_table, rule, ruleset

SOURCE = "ruleset grid_table  # stands in for the .fz text"


@pytest.fixture(scope="module")
def artifact(tmp_path_factory):
    kernel = compile_ruleset(grid_table(), dtype="float64")
    path = tmp_path_factory.mktemp("exp") / "grid.dfx"
    write_export(kernel, path, SOURCE)
    return kernel, path


def test_exported_step_matches_the_kernel_at_any_batch(artifact):
    kernel, path = artifact
    loaded = load_export(path, source=SOURCE)
    assert loaded.input_names == kernel.input_names and loaded.output_names == ("y",)
    for n in (3, 11):
        x = np.random.default_rng(n).random((n, 2))
        _, outputs, trace = loaded.step_traced(kernel.init_state(n), x)
        np.testing.assert_allclose(np.asarray(outputs[:, 0]), np.asarray(kernel(x)["y"]),
                                   rtol=0, atol=1e-12)
        assert trace.rules.shape == (n, 9)


def held_and_counted():
    """Two held outputs off-centre (midpoints 6 and -1.5) and two counters, one with a gap."""
    outs = (A.OutputVar("y", A.Range(2, 10), default=A.HOLD, uses=("lvl",)),
            A.OutputVar("z", A.Range(-3, 0), default=A.HOLD, uses=("lvl",)))
    rules = [rule(A.Is("a", "L"), ("y", "L"), ("z", "S"), number=1),
             rule(A.Is("b", "M"), ("y", "S"), number=2)]
    counters = (A.CounterDecl("n", 1, 0.5, A.Is("b", "L")), A.CounterDecl("m", 2, 0.6, gap=3))
    return ruleset(rules, outputs=outs, counters=counters)


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_loaded_init_state_equals_the_kernels(tmp_path, dtype):
    kernel = compile_ruleset(held_and_counted(), dtype=dtype)
    loaded = load_export(write_export(kernel, tmp_path / "held.dfx", SOURCE), source=SOURCE)
    for n in (1, 5):
        want, got = kernel.init_state(n), loaded.init_state(n)
        assert type(got) is type(want) and got._fields == want._fields == tuple(STATE_KEYS)
        for key in STATE_KEYS:
            assert getattr(got, key).dtype == getattr(want, key).dtype, key
            np.testing.assert_array_equal(np.asarray(getattr(got, key)),
                                          np.asarray(getattr(want, key)), err_msg=key)
    np.testing.assert_array_equal(np.asarray(loaded.init_state(2).hold), [[6, -1.5]] * 2)
    # Nothing fires: a held output keeps its initial value, in the artifact as in the kernel.
    x = np.zeros((3, 2))
    _, outputs = loaded.step(loaded.init_state(3), x)
    np.testing.assert_array_equal(np.asarray(outputs), [[6, -1.5]] * 3)


def artifact_without(path, key: str, out):
    """A copy of an exported artifact whose header lacks ``key``, as older versions wrote it."""
    head, _, payload = path.read_bytes()[len(MAGIC):].partition(b"\n")
    header = json.loads(head)
    del header[key]
    out.write_bytes(MAGIC + json.dumps(header).encode() + b"\n" + payload)
    return out


def test_an_artifact_without_an_initial_state_is_refused(artifact, tmp_path):
    _, path = artifact
    with pytest.raises(CompileError, match="initial state"):
        load_export(artifact_without(path, "init_state", tmp_path / "old.dfx"))


def test_a_different_source_is_refused(artifact):
    _, path = artifact
    with pytest.raises(CompileError, match="different source"):
        load_export(path, source=SOURCE + " edited")


def test_a_different_version_is_refused(artifact, tmp_path):
    _, path = artifact
    blob = path.read_bytes()
    head, _, payload = blob[len(MAGIC):].partition(b"\n")
    header = json.loads(head)
    header["jax"] = "0.0.1"
    forged = tmp_path / "old.dfx"
    forged.write_bytes(MAGIC + json.dumps(header).encode() + b"\n" + payload)
    with pytest.raises(CompileError, match="jax 0.0.1"):
        load_export(forged)


def test_not_an_artifact_is_refused(tmp_path):
    junk = tmp_path / "junk.dfx"
    junk.write_bytes(b"hello")
    with pytest.raises(CompileError, match="not a digfuzz export"):
        load_export(junk)


def test_cli_export_round_trip(tmp_path):
    fz = ruleset_path("arm_digging")
    out = tmp_path / "arm.dfx"
    assert main(["compile", str(fz), "-o", str(out), "--format", "export"]) == 0
    loaded = load_export(out, source=fz)
    assert loaded.header["dtype"] == "float32" and len(loaded.input_names) == 9
