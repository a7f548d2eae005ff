"""Standalone modules run with numpy and jax alone, agree with the kernel bit for bit, and
never turn ruleset text into code."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from digfuzz.cli import main
from digfuzz.compiler import compile_ruleset, lower
from digfuzz.compiler.module import module_source, write_module
from digfuzz.dsl import ast as A
from digfuzz.rulesets import path as ruleset_path
from tests.compiler.test_kernel import rule, ruleset

HOSTILE = 'x"""\nimport os; open("PWNED", "w")\n"""\' + __import__("os").getcwd() + \''

# Blocks digfuzz and lark, then runs the module and prints three steps as JSON.
RUNNER = r'''
import importlib.abc, json, runpy, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in ("digfuzz", "lark"):
            raise ImportError(f"blocked: {name}")
sys.meta_path.insert(0, Block())
import numpy as np
mod = runpy.run_path(sys.argv[1])
xs = json.loads(sys.argv[2])
state = mod["init_state"](len(xs[0]))
steps = []
for x in xs:
    state, y, trace = mod["step_traced"](state, np.asarray(x))
    steps.append({"out": {k: np.asarray(v).tolist() for k, v in mod["named"](y).items()},
                  "rules": np.asarray(trace.rules).tolist(),
                  "counters": np.asarray(trace.counters).tolist(),
                  "status": np.asarray(trace.status).tolist()})
print(json.dumps({"steps": steps, "inputs": list(mod["INPUT_NAMES"]),
                  "ruleset": mod["RULESET_NAME"],
                  "loaded": sorted(m for m in sys.modules if m.split(".")[0] in ("digfuzz", "lark"))}))
'''


def hostile_ruleset():
    return ruleset(
        [rule(A.FactRef("f"), ("y", "L"), number=1),
         rule(A.Is(HOSTILE, "L"), "f", number=2),
         rule(A.Is("b", "S"), ("y", "S"), number=3)],
        inputs=(HOSTILE, "b"), facts=(A.FactDecl("f", description=HOSTILE),),
        counters=(A.CounterDecl("c", 2, 0.5, A.Is("b", "L")),),
        description=HOSTILE)


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    rs = A.RuleSet(**{**hostile_ruleset().__dict__, "name": HOSTILE})
    out = tmp_path_factory.mktemp("mod") / "kernel_mod.py"
    write_module(lower(rs), out, "float64")
    return rs, out


def test_module_has_no_ruleset_text_as_code(written):
    _, out = written
    text = out.read_text(encoding="utf-8")
    compile(text, str(out), "exec")
    assert HOSTILE not in text  # it only appears JSON-escaped inside a string literal


def test_module_runs_without_digfuzz_and_matches_the_kernel(written, tmp_path):
    rs, out = written
    rng = np.random.default_rng(0)
    xs = [rng.random((6, 2)).tolist() for _ in range(3)]
    xs[1][0][0] = float("nan")
    env = {**os.environ, "JAX_PLATFORMS": "cpu", "JAX_ENABLE_X64": "1"}
    res = subprocess.run([sys.executable, "-c", RUNNER, str(out), json.dumps(xs)], cwd=tmp_path,
                         capture_output=True, text=True, env=env, timeout=120)
    assert res.returncode == 0, res.stderr
    got = json.loads(res.stdout)
    assert got["loaded"] == [] and got["ruleset"] == HOSTILE
    assert got["inputs"] == [HOSTILE, "b"]
    assert not (tmp_path / "PWNED").exists()
    kernel = compile_ruleset(rs, dtype="float64")
    state = kernel.init_state(6)
    for x, step in zip(xs, got["steps"]):
        state, y, trace = kernel.step_traced(state, np.asarray(x))
        assert np.asarray(kernel.named(y)["y"]).tolist() == step["out"]["y"]
        assert np.asarray(trace.rules).tolist() == step["rules"]
        assert np.asarray(trace.counters).tolist() == step["counters"]
        assert np.asarray(trace.status).tolist() == step["status"]


def test_module_source_is_deterministic():
    ir = lower(hostile_ruleset())
    assert module_source(ir) == module_source(ir)


def test_cli_compile_writes_a_module(tmp_path, capsys):
    out = tmp_path / "arm.py"
    assert main(["compile", str(ruleset_path("arm_digging")), "-o", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    compile(text, str(out), "exec")
    assert "import digfuzz" not in text and "lark" not in text


def test_cli_compile_reports_bad_input_without_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.fz"
    bad.write_text("ruleset x\ninput a in [0, 1\n", encoding="utf-8")
    assert main(["compile", str(bad), "-o", str(tmp_path / "o.py")]) == 1
    err = capsys.readouterr().err
    assert "bad.fz:" in err and "Traceback" not in err
    assert not (tmp_path / "o.py").exists()
