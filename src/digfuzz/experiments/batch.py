"""Episodes of one scenario on several seeds, stepped together in one process: one kernel
call and one controller step per tick for all of them (runtime.setup.build_rows,
runtime.loop.run_rows), each env still its own pybullet client.

A row's result is the one ``campaign.run_episode`` gives for the same (scenario, seed):
every controller step is per row, the kernel gives a row the same bits in any batch, and a
row leaves the batch at the tick it would have ended alone (tests/runtime/test_rows.py
holds this bit for bit). So batching changes the cost, never a verdict; what it saves is
the per-tick controller and kernel call, shared by the rows (benchmarks/README.md,
"Closed loop").

This module imports neither jax nor pybullet at import time: a spawned worker imports it
to find its job function.
"""

from __future__ import annotations

import time
from typing import NamedTuple

from .campaign import EpisodeResult, raise_worker_error

# rows per batch: the controller's per-call cost is shared by the rows, the envs' is not; past 8
# rows a 2-worker campaign on 2 cores gains nothing measurable (benchmarks/README.md, "Batches of
# episodes"), and a batch is the unit a campaign reports and resumes
BATCH_ROWS = 8


def batches(seeds, rows: int = BATCH_ROWS) -> list[tuple[int, ...]]:
    """``seeds`` in order, cut into consecutive batches of ``rows`` (the last may be shorter)."""
    seeds = tuple(int(s) for s in seeds)
    if rows < 1:
        raise ValueError(f"a batch needs at least one row, not {rows}")
    return [seeds[i:i + rows] for i in range(0, len(seeds), rows)]


def run_batch(name: str, seeds, ruleset: str | None = None,
              law: str = "impedance") -> tuple[EpisodeResult, ...]:
    """Scenario ``name`` on each of ``seeds`` in one batch (what a worker runs): results in
    seed order, each equal to ``campaign.run_episode(name, seed, ruleset, law)``."""
    raise_worker_error()
    from ..sim.scenarios import load_scenario
    from .verdicts import judge

    start = time.perf_counter()
    seeds = tuple(int(s) for s in seeds)
    rows = run_scenarios([load_scenario(name, jitter_seed=seed) for seed in seeds], seeds,
                         ruleset, law)
    share = (time.perf_counter() - start) / len(seeds)  # each row's part of the batch's wall time
    out = []
    for seed, row in zip(seeds, rows):
        judged = time.perf_counter()
        v = judge(row.episode, row.ctx)
        wall = share + time.perf_counter() - judged
        out.append(EpisodeResult(name, seed, v.ok, v.reason, v.metrics, row.sim_seconds, wall))
    return tuple(out)


class Row(NamedTuple):
    """One row of a batch: its episode, its verdict context, the simulated seconds it ran."""

    episode: object  # runtime.loop.Episode
    ctx: object  # verdicts.Context
    sim_seconds: float


def run_scenarios(scenarios, seeds, ruleset: str | None = None, law: str = "impedance") -> list[Row]:
    """Loaded (jittered, perhaps varied) copies of one scenario, one per seed, in one batch;
    each row's episode is the one ``run_episode`` gives that scenario and seed alone."""
    from ..runtime import setup
    from ..runtime.loop import run_rows
    from ..sim.config import get_machine
    from ..sim.env import Command, ExcavatorEnv
    from ..sim.sonar import default_offset
    from .episode import compiled, context, ruleset_path

    env_cfg = scenarios[0].env_config
    machine = get_machine(env_cfg.machine)
    offsets = [s.env_config.sonar.mount_offset or default_offset(s.env_config.sonar, machine)
               for s in scenarios]
    kernel = None
    if scenarios[0].dig is not None:
        kernel = compiled(str(ruleset_path(ruleset, env_cfg.machine)), env_cfg.machine)[1]
    ctl, loop_cfg, own = setup.build_rows(scenarios, kernel, sonar_offsets=offsets, law=law)
    envs = [ExcavatorEnv(s.env_config) for s in scenarios]
    try:
        episodes = run_rows(envs, ctl, Command, cfg=loop_cfg, seeds=list(seeds))
    finally:
        for env in envs:
            env.close()
    return [Row(ep, context(s, c), round(len(ep.ticks) * loop_cfg.dt, 9))  # ticks x period
            for s, c, ep in zip(scenarios, own, episodes)]
