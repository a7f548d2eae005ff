"""`digfuzz sim ...`: the simulator's commands (the same as `python -m digfuzz.sim`)."""

from __future__ import annotations


def register(subparsers) -> None:
    from ..sim.__main__ import add_arguments

    parser = subparsers.add_parser("sim", help="excavator simulator: scenarios, scripted runs, plots")
    add_arguments(parser)
