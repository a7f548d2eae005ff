"""What `digfuzz compile` writes drives the excavator through the contract alone: in a
process where importing lark, digfuzz.dsl or digfuzz.compiler fails, S-b runs from a
standalone module's or an export artifact's own signature and the machine's profile, and
passes."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from digfuzz import rulesets
from digfuzz.cli import main

SCRIPT = textwrap.dedent('''
    import importlib.abc, json, sys

    BLOCKED = ("lark", "digfuzz.compiler", "digfuzz.dsl")

    class Block(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if any(name == b or name.startswith(b + ".") for b in BLOCKED):
                raise ImportError(f"blocked in this test: {name}")
            return None

    sys.meta_path.insert(0, Block())
    from digfuzz.experiments.episode import prepare_scenario
    from digfuzz.runtime.kernels import load_export, load_module
    from digfuzz.runtime.loop import run_episode
    from digfuzz.experiments.verdicts import judge
    from digfuzz.sim.env import Command
    from digfuzz.sim.scenarios import load_scenario

    kernel = (load_module if sys.argv[1].endswith(".py") else load_export)(sys.argv[1])
    env, ctl, loop_cfg, ctx = prepare_scenario(load_scenario("S-b", jitter_seed=0), kernel=kernel)
    try:
        episode = run_episode([env], ctl, Command, cfg=loop_cfg, seeds=[0])
    finally:
        env.close()
    verdict = judge(episode, ctx)
    loaded = sorted(m for m in sys.modules if m.split(".")[0] == "lark" or
                    m.startswith(("digfuzz.compiler", "digfuzz.dsl")))
    print(json.dumps({"ok": verdict.ok, "line": verdict.line(), "loaded": loaded}))
''')


@pytest.mark.parametrize("form,name", [("module", "kernel.py"), ("export", "kernel.dfx")])
def test_a_compiled_kernel_drives_s_b_with_the_compiler_blocked(tmp_path, form, name):
    out = tmp_path / name
    assert main(["compile", str(rulesets.path("arm_digging")), "-o", str(out), "--format", form]) == 0
    done = subprocess.run([sys.executable, "-c", SCRIPT, str(out)], capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["loaded"] == []
    assert result["ok"], result["line"]
