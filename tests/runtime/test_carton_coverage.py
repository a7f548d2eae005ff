"""T-4 (a carton on the swing arc) wherever the scenario's jitter puts it, and 20 % beyond:
the seeds that drew the carton nearest the machine (its outer edge where the bucket's tip
corner passes) once ended in contact; now the sonar sees it and the bucket stops at dd."""

from __future__ import annotations

from dataclasses import replace

import pytest

from digfuzz.experiments.episode import context
from digfuzz.runtime import setup
from digfuzz.runtime.loop import run_episode
from digfuzz.experiments.verdicts import judge
from digfuzz.sim.config import get_machine
from digfuzz.sim.env import Command, ExcavatorEnv
from digfuzz.sim.scenarios import load_scenario
from digfuzz.sim.sonar import default_offset

NEAR_SEEDS = (5007, 5010, 5015)  # radius offsets drawn at -0.14 m or less of the +-0.15 range


def _carton(scenario):
    return next(o for o in scenario.env_config.obstacles if o.kind == "carton")


def _run(scenario, seed):
    cfg = scenario.env_config
    offset = default_offset(cfg.sonar, get_machine(cfg.machine))
    ctl, loop_cfg = setup.build(scenario, sonar_offset=offset)
    with ExcavatorEnv(cfg) as env:
        episode = run_episode([env], ctl, Command, cfg=loop_cfg, seeds=[seed])
    return judge(episode, context(scenario, ctl))


def _placed(d_radius, d_angle):
    """The nominal T-4 with the carton moved by (d_radius m, d_angle rad)."""
    nominal = load_scenario("T-4")
    obstacles = tuple(replace(o, radius=o.radius + d_radius, angle=o.angle + d_angle)
                      if o.kind == "carton" else o for o in nominal.env_config.obstacles)
    return replace(nominal, env_config=replace(nominal.env_config, obstacles=obstacles))


@pytest.mark.parametrize("seed", NEAR_SEEDS)
def test_near_carton_seeds_stop_at_dd_without_contact(seed):
    scenario = load_scenario("T-4", jitter_seed=seed)
    assert _carton(scenario).radius - _carton(load_scenario("T-4")).radius <= -0.14
    verdict = _run(scenario, seed)
    assert verdict.metrics["contacts"] == 0, verdict.line()
    assert verdict.ok, verdict.line()


def _beyond():
    """Radius and angle ranges of T-4's jitter, widened by 20 %."""
    jitter = load_scenario("T-4").jitter
    (r_lo, r_hi), (a_lo, a_hi) = jitter["obstacle.radius"], jitter["obstacle.angle"]
    return [(1.2 * r, 1.2 * a) for r in (r_lo, r_hi) for a in (a_lo, a_hi)]


@pytest.mark.parametrize("d_radius, d_angle", _beyond()[:2])
def test_carton_20_percent_beyond_the_jitter_is_seen(d_radius, d_angle):
    verdict = _run(_placed(d_radius, d_angle), 0)
    assert verdict.metrics["contacts"] == 0, verdict.line()
    assert verdict.ok, verdict.line()


@pytest.mark.slow
@pytest.mark.parametrize("d_radius, d_angle", _beyond()[2:])
def test_carton_20_percent_beyond_the_jitter_far_side(d_radius, d_angle):
    verdict = _run(_placed(d_radius, d_angle), 0)
    assert verdict.metrics["contacts"] == 0, verdict.line()
    assert verdict.ok, verdict.line()
