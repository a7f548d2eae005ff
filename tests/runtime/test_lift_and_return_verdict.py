"""The lift's curl about the bucket pivot, and the S-d verdict's ground-truth checks, on
synthetic inputs (no simulator)."""

from __future__ import annotations

import numpy as np

from digfuzz.runtime import cycle, workcycle
from digfuzz.runtime.controller import Obs
from digfuzz.runtime.digging import DIGGING, RETURNED, RETURNING
from digfuzz.runtime.loop import Episode
from digfuzz.experiments.verdicts import Context, judge

LK = workcycle.CycleConfig().arm.machine.lengths[2]


def _obs(tip_rz) -> Obs:
    n = len(tip_rz)
    return Obs(p_head=np.zeros((n, 3)), p_rod=np.zeros((n, 3)), theta=np.zeros((n, 4)),
               theta_dot=np.zeros((n, 4)), tip_rz=np.asarray(tip_rz, float), fill=np.zeros(n),
               sonar_range=np.full(n, np.inf), sonar_valid=np.zeros(n, bool), t=np.zeros(n))


def _pivot(tip):
    return tip[:, :2] - LK * np.column_stack([np.cos(tip[:, 2]), np.sin(tip[:, 2])])


def test_lift_curls_about_the_pivot_then_rises():
    cfg = workcycle.CycleConfig()
    tip = np.array([[1.8, -0.25, -2.05], [1.9, -0.10, -2.5]])
    pivot0 = _pivot(tip)
    swept = []
    for _ in range(2000):
        tip, lifted = workcycle._lift(cfg, tip, _obs(tip[:, :2]))
        curling = np.abs(tip[:, 2] - cfg.lift.pitch) > 1e-9
        if curling.any():
            swept.append(np.abs(_pivot(tip)[curling] - pivot0[curling]).max())
        if lifted.all():
            break
    assert lifted.all()
    assert max(swept) < 1e-9  # the pivot stays put while the bucket curls
    np.testing.assert_allclose(tip[:, 2], cfg.lift.pitch)
    # the teeth swept toward the machine and up (through what lay in front of them)
    assert np.all(_pivot(tip)[:, 0] + LK * np.cos(cfg.lift.pitch) < np.array([1.8, 1.9]))
    assert np.all(tip[:, 1] >= cfg.lift.height - 0.03)  # "lifted" allows 3 cm


def _episode(counts_at, loads, freed=False, n=400, ret_at=300):
    """One row: the counter steps at ``counts_at`` ticks; the anchor load per tick."""
    t = np.arange(n) * 0.01
    tries = np.zeros(n, int)
    for k in counts_at:
        tries[k:] += 1
    mode = np.where(np.arange(n) >= ret_at, RETURNING, DIGGING)
    mode[-1] = RETURNED
    tip = np.tile([1.9, -0.2], (n, 1))
    tip[-1] = (2.1, 0.25)
    ticks = [{"t": [t[i]], "phase": [cycle.DIG], "tip_rz": [tip[i]], "dig_mode": [mode[i]],
              "dig_facts": [[0.0]], "dig_dz": [0.0], "dig_tries": [tries[i]],
              "dig_return_tries": [len(counts_at) if i >= ret_at else -1]} for i in range(n)]
    truth = [[{"rocks": [{"anchor_force": float(loads[i]), "freed": freed and i == n - 1}]}]
             for i in range(n)]
    return Episode(ticks=ticks, truth=truth)


CTX = Context(name="S-d", label="return", n_tries=3, dig_start=(2.1, 0.25))


def test_return_passes_with_three_distinct_pushes_on_the_stone():
    loads = np.full(400, 2000.0)
    v = judge(_episode([50, 150, 250], loads), CTX)
    assert v.ok, v.line()
    assert v.metrics["tries_on_stone"] == 3


def test_a_count_without_load_on_the_stone_is_no_try():
    loads = np.full(400, 2000.0)
    loads[120:181] = 0.0  # the second count comes from soil resistance alone
    v = judge(_episode([50, 150, 250], loads), CTX)
    assert not v.ok and "did not push on the stone" in v.reason
    assert v.metrics["tries_on_stone"] == 2


def test_counts_of_one_contact_are_merged():
    v = judge(_episode([50, 55, 250], np.full(400, 2000.0)), CTX)
    assert not v.ok and v.metrics["distinct_tries"] == 2


def test_giving_up_on_a_freed_stone_fails():
    v = judge(_episode([50, 150, 250], np.full(400, 2000.0), freed=True), CTX)
    assert not v.ok and "came free" in v.reason
