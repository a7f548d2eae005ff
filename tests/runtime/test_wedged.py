"""Issue 13's wedged bucket: S-d with the stone 10 cm nearer the dig start. The rules give
up after their tries with the tip under the stone; the way back cannot lift it out. Without
the watchdogs the boom sat at relief until the time limit; with them the run ends in a
logged fault (or a completed return), never at the time limit, never at relief for longer
than the stall time."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from digfuzz.experiments.episode import prepare_scenario
from digfuzz.runtime import watchdogs as wd
from digfuzz.runtime.loop import run_episode
from digfuzz.experiments.verdicts import WATCHDOG_KINDS, judge
from digfuzz.sim.config import get_machine
from digfuzz.sim.env import Command
from digfuzz.sim.scenarios import load_scenario

SEED = 5001  # wedges with the shift (5002 too); 5000, 5003, 5004 return as planned
NEARER = 0.10  # m, the stone moved toward the dig start (larger r)


def wedged_scenario(seed: int = SEED, shift: float = NEARER):
    scenario = load_scenario("S-d", jitter_seed=seed)
    cfg = scenario.env_config
    rocks = tuple(replace(r, position=(r.position[0] + shift, *r.position[1:])) for r in cfg.rocks)
    return replace(scenario, env_config=replace(cfg, rocks=rocks))


def run_wedged(watchdogs: bool = True):
    env, ctl, loop_cfg, ctx = prepare_scenario(wedged_scenario())
    if not watchdogs:
        loop_cfg = replace(loop_cfg, watchdog=None)
    try:
        episode = run_episode([env], ctl, Command, cfg=loop_cfg, seeds=[SEED])
    finally:
        env.close()
    return episode, judge(episode, ctx), loop_cfg


def longest_at_relief(episode, relief: float, band: float) -> float:
    """s: the longest stretch any cylinder side spent at band x relief or above."""
    a = episode.arrays()
    p = np.concatenate([a["p_head"][:, 0], a["p_rod"][:, 0]], axis=1)
    at = p >= band * relief
    t = a["t"][:, 0]
    best = 0.0
    for side in at.T:
        start = None
        for k, on in enumerate(side):
            if on and start is None:
                start = t[k]
            if on:
                best = max(best, t[k] - start)
            else:
                start = None
    return best


@pytest.fixture(scope="module")
def guarded():
    return run_wedged(watchdogs=True)


def test_the_wedged_bucket_ends_in_a_logged_fault_or_a_return(guarded):
    episode, verdict, loop_cfg = guarded
    kinds = [f["kind"] for f in episode.faults]
    assert "time_limit" not in kinds, verdict.line()
    tripped = [k for k in kinds if k in WATCHDOG_KINDS]
    assert verdict.ok or tripped, verdict.line()
    if tripped:
        assert "all_stop" in kinds and episode.arrays()["stopped"][-1, 0]
        assert not verdict.ok and "watchdog" in verdict.reason
        assert verdict.metrics["watchdog"].startswith(tripped[0])
    assert episode.arrays()["t"][-1, 0] < loop_cfg.max_time - 1.0


def test_no_cylinder_stays_at_relief_past_the_stall_time(guarded):
    episode, verdict, loop_cfg = guarded
    wcfg = loop_cfg.watchdog
    # the trip comes at the stall time; the back-off then takes the pressure off
    assert longest_at_relief(episode, wcfg.relief, wcfg.relief_band) <= wcfg.stall_time + 0.5, \
        verdict.line()


def test_without_the_watchdogs_it_runs_out_the_time_limit_and_fails_so():
    episode, verdict, _ = run_wedged(watchdogs=False)
    assert [f["kind"] for f in episode.faults] == ["time_limit"]
    assert not verdict.ok and "time limit" in verdict.reason and "without any fault" in verdict.reason
    assert verdict.metrics["time_limit"] is True
    wcfg = wd.WatchdogConfig.for_machine(get_machine("lab"))
    assert longest_at_relief(episode, wcfg.relief, wcfg.relief_band) > 2 * wcfg.stall_time
