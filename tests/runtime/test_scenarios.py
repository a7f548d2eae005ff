"""Closed-loop acceptance: the shipped ruleset and the transport controller against the
simulator's scenarios, over jittered seeds. By default 3 seeds per scenario; the full 10
run under ``-m slow``. Success criteria live in digfuzz.experiments.verdicts."""

from __future__ import annotations

import numpy as np
import pytest

from digfuzz.experiments.episode import run_one

FAST_SEEDS = (0, 1, 2)
FULL_SEEDS = tuple(range(10))
SCENARIOS = ("S-a", "S-b", "S-c", "S-d", "T-1", "T-2", "T-3", "T-4", "T-5")
# Scenarios that do not pass honestly yet, with why (see docs/results.md); strict, so a fix
# shows up as an XPASS failure and the mark must go.
KNOWN_FAILURES: dict[str, str] = {}


def _runs(name, seeds):
    return [run_one(name, seed) for seed in seeds]


def _check(name, seeds):
    runs = _runs(name, seeds)
    for run in runs:
        a = run.episode.arrays()
        assert np.all(np.isfinite(a["cmd_joint_velocity"])), "a NaN joint command left the loop"
        swing = np.where(np.isfinite(a["cmd_swing_torque"]), a["cmd_swing_torque"],
                         a["cmd_swing_velocity"])
        assert np.all(np.isfinite(swing)), "a row had neither a swing torque nor a velocity"
    failed = [f"seed {r.seed}: {r.verdict.line()}" for r in runs if not r.verdict.ok]
    assert not failed, "\n".join(failed)


def _params(names):
    return [pytest.param(n, marks=pytest.mark.xfail(reason=KNOWN_FAILURES[n], strict=True))
            if n in KNOWN_FAILURES else n for n in names]


@pytest.mark.parametrize("name", _params(SCENARIOS))
def test_scenario_on_three_seeds(name):
    _check(name, FAST_SEEDS)


@pytest.mark.slow
@pytest.mark.parametrize("name", _params(SCENARIOS))
def test_scenario_on_ten_seeds(name):
    _check(name, FULL_SEEDS)
