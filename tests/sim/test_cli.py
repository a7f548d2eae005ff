"""The scripted run: S-b stalls the arm at relief; the CLI writes a PNG per scenario."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from digfuzz.cli import main as digfuzz_main
from digfuzz.sim.__main__ import main
from digfuzz.sim.planned import run_scenario
from digfuzz.sim.scenarios import load_scenario


def test_scripted_s_b_drives_p3_to_relief_and_stalls_the_arm():
    s = load_scenario("S-b")
    trace = run_scenario(s)
    relief = 24.5e6
    assert trace["p_head"][:, 1].max() == pytest.approx(relief, rel=0.01)
    stalled = trace["stalled"][:, 1]
    assert stalled.any()
    # while stalled the arm stops short of the rock's far side
    rock = s.env_config.rocks[0]
    assert trace["tip_rz"][stalled, 0].min() > rock.position[0] - rock.size[0] / 2
    assert not trace["final_info"]["rocks"][0]["freed"]


def test_s_c_rock_resists_a_shove_but_is_dug_out_from_below():
    s = load_scenario("S-c")
    shove = run_scenario(s)["final_info"]["rocks"][0]
    assert not shove["freed"]  # pushed sideways at the planned depth: the arm stalls instead
    deep = replace(s, dig=replace(s.dig, depth=0.28))  # under the rock (bottom at 0.24 m), then lift
    rock = run_scenario(deep)["final_info"]["rocks"][0]
    assert rock["freed"] and rock["displacement"] > 0.3
    assert rock["breakout"] <= rock["peak_anchor_force"] <= 1.05 * rock["breakout"]


def test_scripted_s_a_follows_the_plan():
    trace = run_scenario(load_scenario("S-a"))
    err = np.linalg.norm(trace["tip_rz"] - trace["plan_rz"], axis=1)
    assert np.sqrt(np.mean(err**2)) < 0.05
    assert trace["p_head"].max() < 0.6 * 24.5e6  # the paper's "low resistance"
    assert trace["fill"].max() > 0.5


def test_run_all_writes_pngs(tmp_path, capsys):
    assert main(["run-all", "--out", str(tmp_path), "--only", "T-1"]) == 0
    assert (tmp_path / "T-1.png").stat().st_size > 10_000
    assert digfuzz_main(["sim", "list"]) == 0
    assert "S-b" in capsys.readouterr().out
