"""Dig out (S-c) at seeds where it used to fail or is hardest: the decision and the verdict.

- the stone 10 cm nearer the dig start (the wider range, ``stone-along-10cm``): it is met at
  the foot of the vertical entry; a back-off along the entry's tangent went up, the lip stayed
  on the stone's top at relief and the rules gave up ("took return") on seeds 3002, 3003,
  3005, 3006 of 3000-3009;
- the hardest stones of the scenario's own range (breakout above 7 kN), seeds 12 and 70.
"""

from __future__ import annotations

import pytest

from digfuzz.experiments.episode import prepare_scenario
from digfuzz.experiments.decisions import judge_decision
from digfuzz.experiments.variations import get_variation
from digfuzz.runtime.loop import run_episode
from digfuzz.experiments.verdicts import judge
from digfuzz.sim.env import Command
from digfuzz.sim.scenarios import load_scenario

pytestmark = pytest.mark.slow

HARD_BREAKOUT = 7e3  # N: the scenario's hardest stones (breakout 7.4-10.2 kN on seeds 10-89)


def _episode(scenario, seed):
    env, ctl, loop_cfg, ctx = prepare_scenario(scenario)
    try:
        episode = run_episode([env], ctl, Command, cfg=loop_cfg, seeds=[seed])
    finally:
        env.close()
    return episode, ctx


@pytest.mark.parametrize("seed", [3002, 3005])
def test_a_stone_met_at_the_foot_of_the_entry_is_dug_out(seed):
    varied = get_variation("stone-along-10cm")
    episode, ctx = _episode(varied.apply(load_scenario("S-c", jitter_seed=seed)), seed)
    decision = judge_decision(episode, ctx, seed, varied)
    assert decision.stone_on_cut
    assert decision.taken == "dig_out", decision
    assert judge(episode, ctx).ok, judge(episode, ctx).line()


@pytest.mark.parametrize("seed", [12, 70])
def test_a_hard_stone_in_the_scenarios_range_is_dug_out(seed):
    scenario = load_scenario("S-c", jitter_seed=seed)
    episode, ctx = _episode(scenario, seed)
    assert episode.truth[0][0]["rocks"][0]["breakout"] >= HARD_BREAKOUT
    verdict = judge(episode, ctx)
    assert verdict.ok and verdict.metrics["rock_freed"], verdict.line()
