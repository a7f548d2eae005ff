"""T-5 (sonar with dropouts, phantom echoes and a +10 cm bias) at the fresh seeds where far
phantoms around a dropout were believed (1072: two that disagreed; 2162: two that agreed
within the gate) and the bucket swung on into the board, and where a far phantom inside the
former fixed 0.25 m gate was blended in (11032: 0.23 m beyond the estimate at 0.12 m from the
board, which then seemed 8 cm farther) (docs/runtime.md, Transport)."""

from __future__ import annotations

from digfuzz.experiments.episode import run_one


import pytest


@pytest.mark.parametrize("seed", [1072, 2162, 11032])
def test_t5_seeds_with_phantoms_around_dropouts_never_touch_the_board(seed):
    run = run_one("T-5", seed)
    assert run.verdict.metrics["contacts"] == 0, run.verdict.line()
    assert run.verdict.ok, run.verdict.line()
