"""Batches of episodes (setup.build_rows, loop.run_rows, experiments.batch): the jittered
copies of one scenario stepped together, each row exactly what it is alone - the same
trajectory bit for bit, the same record length, faults and verdict."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from digfuzz.experiments.batch import batches, run_batch
from digfuzz.experiments.campaign import run_episode as run_alone
from digfuzz.experiments.episode import compiled, prepare, ruleset_path
from digfuzz.runtime import setup
from digfuzz.runtime.digging import DigPlan
from digfuzz.runtime.loop import RowTicks, run_episode, run_rows
from digfuzz.runtime.workcycle import TransportPlan
from digfuzz.sim.config import get_machine
from digfuzz.sim.env import Command
from digfuzz.sim.scenarios import load_scenario
from digfuzz.sim.sonar import default_offset


def _alone(name: str, seed: int):
    env, ctl, loop_cfg, _, _ = prepare(name, seed)
    try:
        return run_episode([env], ctl, Command, cfg=loop_cfg, seeds=[seed])
    finally:
        env.close()


def _rows(name: str, seeds):
    scenarios = [load_scenario(name, jitter_seed=s) for s in seeds]
    machine = scenarios[0].env_config.machine
    offsets = [s.env_config.sonar.mount_offset or default_offset(s.env_config.sonar, get_machine(machine))
               for s in scenarios]
    kernel = compiled(str(ruleset_path(None, machine)), machine)[1] if scenarios[0].dig else None
    ctl, loop_cfg, _ = setup.build_rows(scenarios, kernel, sonar_offsets=offsets)
    envs = [s.make_env() for s in scenarios]
    try:
        return run_rows(envs, ctl, Command, cfg=loop_cfg, seeds=list(seeds))
    finally:
        for env in envs:
            env.close()


# S-a jitters the dig start (a plan per row), T-1 the dump angle
@pytest.mark.parametrize("name", ["S-a", "T-1"])
def test_each_row_is_its_episode_alone_bit_for_bit(name):
    seeds = (3, 4)
    rows = _rows(name, seeds)
    for seed, row in zip(seeds, rows):
        alone = _alone(name, seed)
        a, b = alone.arrays(), row.arrays()
        assert len(row.ticks) == len(alone.ticks)
        assert a.keys() == b.keys()
        for key in a:
            assert np.array_equal(a[key], b[key], equal_nan=True), (seed, key)
        assert row.faults == alone.faults
        assert len(row.truth) == len(alone.truth)


def test_rows_whose_plans_differ_beyond_the_jitter_are_refused_with_the_field_named():
    a = DigPlan(start=(1.0, 0.25), depth=0.2, length=1.0)
    with pytest.raises(ValueError, match="depth"):
        DigPlan.of_rows([a, replace(a, start=(1.1, 0.25), depth=0.3)])
    assert DigPlan.of_rows([a, replace(a, start=(1.1, 0.25))]).waypoints().shape == (2, 3, 2)
    t = TransportPlan(theta_goal=1.0, z_goal=0.5, r=2.0)
    with pytest.raises(ValueError, match="z_goal"):
        TransportPlan.of_rows([t, replace(t, theta_goal=1.1, z_goal=0.6)])


@pytest.mark.slow  # the campaign's path, run_specs, is held in tests/experiments/test_batches.py
def test_a_batch_gives_each_seed_the_result_it_gets_alone():
    seeds = (0, 5)
    assert run_batch("T-1", seeds) == tuple(run_alone("T-1", s) for s in seeds)


@pytest.mark.slow
def test_a_batch_of_stone_digs_gives_each_seed_its_result_alone():
    # S-c: a stone, tries and a return; rows end at different ticks
    seeds = (0, 5, 7)
    assert run_batch("S-c", seeds) == tuple(run_alone("S-c", s) for s in seeds)


def test_batches_cut_seeds_in_order():
    assert batches(range(5), 2) == [(0, 1), (2, 3), (4,)]
    assert batches([7], 8) == [(7,)]
    with pytest.raises(ValueError):
        batches([1], 0)


def test_a_rows_ticks_are_the_batch_ticks_cut_to_the_row_and_its_end():
    batch = [{"t": np.array(float(k)), "p": np.array([[k, 10 + k], [20 + k, 30 + k]]), "tag": "x"}
             for k in range(5)]
    ticks = RowTicks(batch, row=1, end=2)
    assert len(ticks) == 3
    assert [t["p"].tolist() for t in ticks] == [[[20, 30]], [[21, 31]], [[22, 32]]]
    assert ticks[-1]["p"].tolist() == [[22, 32]] and ticks[0]["t"] == 0.0 and ticks[0]["tag"] == "x"
    assert [t["p"].tolist() for t in ticks[1:]] == [[[21, 31]], [[22, 32]]]
    with pytest.raises(IndexError):
        ticks[3]
