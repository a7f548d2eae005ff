"""Campaigns over the wider ranges: every (variation, scenario, seed) episode, judged by the
decision it took (`decisions`), in worker processes like `campaign.run_campaign`.

An episode loads the scenario with its jitter drawn by ``seed``, applies the variation, and
seeds the sensor noise with ``seed``; its result depends on (variation, scenario, seed,
ruleset, law) only. This module imports neither jax nor pybullet at import time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from . import campaign as cp


@dataclass(frozen=True)
class VariedPlan:
    """Every variation on every scenario and seed (a stone move only where there is a stone)."""

    scenarios: tuple[str, ...]
    seeds: tuple[int, ...]
    variations: tuple[str, ...]
    ruleset: str | None = None
    law: str = "impedance"
    workers: int = 1

    def __post_init__(self):
        from .variations import get_variation

        for name in self.variations:
            get_variation(name)  # unknown names fail here, with the list
        cp.Plan(self.scenarios, self.seeds, self.ruleset, self.law, self.workers)  # same checks

    def episodes(self) -> tuple[tuple[str, str, int], ...]:
        from ..sim.scenarios import load_scenario
        from .variations import get_variation

        out = []
        for v in self.variations:
            for name in self.scenarios:
                if get_variation(v).applies_to(load_scenario(name)):
                    out.extend((v, name, seed) for seed in self.seeds)
        return tuple(out)


@dataclass(frozen=True)
class VariedResult:
    plan: VariedPlan
    decisions: tuple  # Decision per episode, in plan order
    wall_seconds: float
    workers: int

    def markdown(self) -> str:
        from .decisions import markdown

        return markdown(self.decisions, self.wall_seconds, self.workers, self.plan.seeds)


def run_varied(plan: VariedPlan, progress=None) -> VariedResult:
    start = time.perf_counter()
    jobs = plan.episodes()
    workers = min(plan.workers, len(jobs)) or 1
    init = (cp.kernels_needed(plan.scenarios, plan.ruleset, load=workers > 1),)
    decisions = cp.run_jobs(varied_episode, [(*job, plan.ruleset, plan.law) for job in jobs],
                            init, workers, progress)
    return VariedResult(plan, tuple(decisions), time.perf_counter() - start, workers)


def varied_episode(variation: str, name: str, seed: int, ruleset: str | None = None,
                   law: str = "impedance"):
    """One episode of ``name`` at ``seed`` with ``variation`` applied (what a worker runs)."""
    cp.raise_worker_error()
    from ..runtime.loop import run_episode as loop
    from ..sim.env import Command
    from ..sim.scenarios import load_scenario
    from .decisions import judge_decision
    from .episode import prepare_scenario
    from .variations import get_variation

    varied = get_variation(variation)
    scenario = varied.apply(load_scenario(name, jitter_seed=seed))
    env, ctl, loop_cfg, ctx = prepare_scenario(scenario, ruleset, law)
    try:
        episode = loop([env], ctl, Command, cfg=loop_cfg, seeds=[seed])
    finally:
        env.close()
    return judge_decision(episode, ctx, seed, varied)
