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
    if name in ("S-b", "S-d"):
        assert not rocks[0]["freed"] and trace["p_head"][:, 1].max() == pytest.approx(relief, rel=0.01)
    if name == "S-c":
        rock = rocks[0]
        assert rock["freed"]
        # it let go when the anchor pull crossed its breakout force, not long after
        assert rock["breakout"] <= rock["peak_anchor_force"] <= 1.05 * rock["breakout"]
    if name == "S-a":
        assert trace["fill"].max() > 0.5
