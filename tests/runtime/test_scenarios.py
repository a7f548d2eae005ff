"""Closed-loop acceptance: the shipped ruleset and the transport controller against the
simulator's scenarios, over jittered seeds. By default 3 seeds per scenario; the full 10
run under ``-m slow``. Success criteria live in digfuzz.runtime.verdicts."""

from __future__ import annotations

import numpy as np
import pytest

from digfuzz.cli.run_cmds import run_one

FAST_SEEDS = (0, 1, 2)
FULL_SEEDS = tuple(range(10))
SCENARIOS = ("S-a", "S-b", "S-c", "S-d", "T-1", "T-2", "T-3", "T-4", "T-5")
# Scenarios that do not pass honestly yet, with why (see docs/results.md); strict, so a fix
# shows up as an XPASS failure and the mark must go.
KNOWN_FAILURES: dict[str, str] = {
    "S-c": "the lip at the bucket's tip meets the stone's near face first and pushes it along the "
           "chord (toward the machine and down); the anchor counts that load 1/K_p (3.7), so even "
           "at relief (11.7 kN along the chord, 3.2 kN effective) it stays below the breakout "
           "(0.3-0.8 x 13.2 kN): the stone breaks in 2 of 10 seeds, and then is shoved out of the "
           "mouth and settles in the soil. Without the lip the floor would scoop it, but rule 4 "
           "then re-counts one contact, rule 5 gives up within 0.4 s and S-b fails to pass over",
    "S-d": "one physical contact often crosses rule 4's counting threshold several times, and "
           "rule 4 falls to 0 between those crossings (the obstacle fact needs a fast p3 rise in "
           "each 50 ms sample), so no `rearm below` level separates them (0.1 changes none of "
           "seeds 0-2); or digging deeper wedges the bucket under the stone: the return comes "
           "after 0-2 distinct tries, not 3 (0 of 10 seeds in docs/results.md)",
}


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
