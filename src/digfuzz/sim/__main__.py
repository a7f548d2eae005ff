"""`python -m digfuzz.sim`: list scenarios, or run them with the scripted path and write PNGs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="sim_command", metavar="SIMCOMMAND", required=True)
    sub.add_parser("list", help="list the scenario files").set_defaults(func=cmd_list)
    run_all = sub.add_parser("run-all", help="run every scenario with the scripted planned path, write PNGs")
    run_all.add_argument("--out", required=True, help="output directory for the PNGs")
    run_all.add_argument("--seed", type=int, default=0, help="sensor-noise seed")
    run_all.add_argument("--jitter-seed", type=int, default=None, help="sample the scenario jitter ranges")
    run_all.add_argument("--only", nargs="*", default=None, help="scenario names to run (default: all)")
    run_all.add_argument("--camera", action="store_true", help="also write a camera image per scenario")
    run_all.set_defaults(func=cmd_run_all)


def cmd_list(args) -> int:
    from .scenarios import list_scenarios, load_scenario

    for name in list_scenarios():
        print(f"{name:5s} {load_scenario(name).description}")
    return 0


def cmd_run_all(args) -> int:
    from .env import ExcavatorEnv
    from .planned import run_scenario
    from .render import plot_trace, summary
    from .scenarios import list_scenarios, load_scenario

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = args.only or list_scenarios()
    for name in names:
        scenario = load_scenario(name, jitter_seed=args.jitter_seed)
        trace = run_scenario(scenario, seed=args.seed)
        plot_trace(trace, scenario, str(out / f"{name}.png"))
        if args.camera:
            with ExcavatorEnv(scenario.env_config) as env:
                env.reset(args.seed)
                env.render_png(str(out / f"{name}-camera.png"))
        print(summary(trace, scenario))
    print(f"wrote {len(names)} plots to {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m digfuzz.sim", description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
