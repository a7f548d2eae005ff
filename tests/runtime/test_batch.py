"""N machines in one loop: one controller step (and one kernel call) per tick for the whole
batch, and each row behaves exactly as it does alone."""

from __future__ import annotations

import numpy as np

from digfuzz.experiments.episode import prepare
from digfuzz.runtime.loop import run_episode
from digfuzz.sim.env import Command


def test_batched_transport_rows_match_single_runs():
    envs, singles = [], []
    for seed in (0, 1):
        env, ctl, loop_cfg, _, _ = prepare("T-2", seed)
        envs.append(env)
        single_env, single_ctl, _, _, _ = prepare("T-2", seed)
        try:
            singles.append(run_episode([single_env], single_ctl, Command, cfg=loop_cfg,
                                       seeds=[seed]).arrays())
        finally:
            single_env.close()
    try:
        # the two jittered scenarios differ only in the board's place: one controller serves both
        batch = run_episode(envs, ctl, Command, cfg=loop_cfg, seeds=[0, 1]).arrays()
    finally:
        for env in envs:
            env.close()
    for row, single in enumerate(singles):
        n = len(single["t"])
        assert np.array_equal(batch["theta"][:n, row], single["theta"][:, 0])
        assert np.array_equal(batch["cmd_swing_torque"][:n, row], single["cmd_swing_torque"][:, 0],
                              equal_nan=True)
