"""Long sweep (slow): every scenario, several jitter seeds, scripted path; sanity of the physics."""

from __future__ import annotations

import numpy as np
import pytest

from digfuzz.sim.planned import run_scenario
from digfuzz.sim.scenarios import list_scenarios, load_scenario

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("name", list_scenarios())
def test_scripted_runs_stay_physical(name, seed):
    s = load_scenario(name, jitter_seed=seed)
    trace = run_scenario(s, seed=seed)
    for key in ("p_head", "p_rod", "theta", "tip_rz", "soil_force"):
        assert np.all(np.isfinite(trace[key])), key
    relief = 24.5e6
    assert trace["p_head"].max() <= relief and trace["p_rod"].max() <= relief
    rocks = trace["final_info"]["rocks"]
    if name in ("S-b", "S-c", "S-d"):  # the planned drag shoves the rock sideways: the arm stalls
        assert not rocks[0]["freed"] and trace["p_head"][:, 1].max() == pytest.approx(relief, rel=0.01)
    if name == "S-a":
        assert trace["fill"].max() > 0.5


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_digging_under_frees_s_c_rocks_but_not_s_d_rocks(seed):
    from dataclasses import replace

    for name, freed in (("S-c", True), ("S-d", False)):
        s = load_scenario(name, jitter_seed=seed)
        rock_bottom = -(s.env_config.rocks[0].position[2] - s.env_config.rocks[0].half_height)
        deep = replace(s, dig=replace(s.dig, depth=rock_bottom + 0.04))
        rock = run_scenario(deep, seed=seed)["final_info"]["rocks"][0]
        assert rock["freed"] is freed, name
