"""Fault injection in closed loop (T-2, the board): each fault mode ends in the safe state
within one tick, the command is never NaN, and the machine never touches the board."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from digfuzz.experiments.episode import prepare
from digfuzz.runtime import safety as sf
from digfuzz.runtime.loop import run_episode
from digfuzz.sim.env import Command

ONSET = 1.0  # s: the bucket is swinging toward the board


def _run(hook, max_time=8.0):
    env, ctl, loop_cfg, ctx, _ = prepare("T-2", 0)
    try:
        episode = run_episode([env], ctl, Command, cfg=replace(loop_cfg, max_time=max_time),
                              seeds=[0], observe=hook)
    finally:
        env.close()
    return episode, episode.arrays()


def _first_faulty_tick(a):
    return int(np.argmax(a["t"][:, 0] >= ONSET - 1e-9))


def _assert_held(a, k):
    assert np.all(a["cmd_joint_velocity"][k, 0] == 0.0)
    assert np.isnan(a["cmd_swing_torque"][k, 0]) and a["cmd_swing_velocity"][k, 0] == 0.0


def _assert_never_nan_and_no_contact(episode, a):
    assert np.all(np.isfinite(a["cmd_joint_velocity"]))
    swing = np.where(np.isfinite(a["cmd_swing_torque"]), a["cmd_swing_torque"], a["cmd_swing_velocity"])
    assert np.all(np.isfinite(swing))
    assert episode.truth[-1][0]["contact_count"] == 0


@pytest.mark.parametrize("field,value", [("theta", np.nan), ("p_head", np.inf)])
def test_non_finite_sensor_holds_in_the_same_tick(field, value):
    def hook(i, obs):
        if ONSET <= obs.t < ONSET + 0.2:
            bad = np.array(getattr(obs, field), float)
            bad[0] = value
            return replace(obs, **{field: bad})
        return obs

    episode, a = _run(hook)
    k = _first_faulty_tick(a)
    assert a["safety_bits"][k, 0] & sf.SENSOR_NONFINITE
    assert not a["safety_bits"][k - 1, 0] & sf.SENSOR_NONFINITE
    _assert_held(a, k)
    assert any(f["kind"] == "sensor_nonfinite" and abs(f["t"] - a["t"][k, 0]) < 1e-9
               for f in episode.faults)
    _assert_never_nan_and_no_contact(episode, a)


def test_frozen_sensor_stream_is_stale_within_one_tick():
    frozen = {}

    def hook(i, obs):
        if obs.t >= ONSET:
            return frozen.setdefault("obs", obs) if obs.t < ONSET + 0.3 else obs
        return obs

    episode, a = _run(hook)
    k = _first_faulty_tick(a)
    stale = np.flatnonzero(a["safety_bits"][:, 0] & sf.SENSOR_STALE)
    assert len(stale) and stale[0] <= k + 2  # the first repeat is one period old: flagged next tick
    _assert_held(a, stale[0])
    _assert_never_nan_and_no_contact(episode, a)


def test_sonar_failure_during_transport_stops_for_good():
    def hook(i, obs):
        return replace(obs, sonar_range=float("nan")) if obs.t >= ONSET else obs

    episode, a = _run(hook)
    stops = [f for f in episode.faults if f["kind"] == "all_stop"]
    assert stops and a["stopped"][-1, 0]
    n = int(round((stops[0]["t"] - ONSET) / 0.01))
    assert n <= 10  # LoopConfig.sonar_invalid_ticks
    _assert_never_nan_and_no_contact(episode, a)


def test_sonar_below_hard_minimum_stops():
    def hook(i, obs):
        return replace(obs, sonar_range=0.05, sonar_valid=True) if obs.t >= ONSET else obs

    episode, a = _run(hook)
    k = _first_faulty_tick(a)
    assert a["safety_bits"][k, 0] & sf.SONAR_TOO_CLOSE and a["stopped"][k, 0]
    _assert_held(a, k)
    _assert_never_nan_and_no_contact(episode, a)
