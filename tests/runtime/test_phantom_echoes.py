"""T-5 (sonar with dropouts, phantom echoes and a +10 cm bias) at the fresh seed where two
disagreeing far readings around a dropout were believed as "two in a row" and the bucket
swung on into the board (docs/runtime.md, Transport)."""

from __future__ import annotations

from digfuzz.cli.run_cmds import run_one


def test_t5_seed_1072_never_touches_the_board():
    run = run_one("T-5", 1072)
    assert run.verdict.metrics["contacts"] == 0, run.verdict.line()
    assert run.verdict.ok, run.verdict.line()
