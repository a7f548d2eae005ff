"""`python -m digfuzz.sim`: list scenarios, or run them with the scripted path and write PNGs."""

from __future__ import annotations

import argparse
import contextlib
import difflib
import os
import sys
from pathlib import Path

from ..argtypes import seed


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="sim_command", metavar="SIMCOMMAND", required=True)
    sub.add_parser("list", help="list the scenario files").set_defaults(func=cmd_list)
    run_all = sub.add_parser("run-all", help="run every scenario with the scripted planned path, write PNGs")
    run_all.add_argument("--out", required=True, help="output directory for the PNGs")
    run_all.add_argument("--seed", type=seed, default=0, help="sensor-noise seed")
    run_all.add_argument("--jitter-seed", type=seed, default=None, help="sample the scenario jitter ranges")
    run_all.add_argument("--only", nargs="*", default=None, type=scenario_name,
                         help="scenario names to run (default: all)")
    run_all.add_argument("--camera", action="store_true", help="also write a camera image per scenario")
    run_all.set_defaults(func=cmd_run_all)


def import_pybullet_quietly() -> None:
    """Import pybullet without its "pybullet build time: ..." banner, which its C extension
    prints straight to the process's stderr (stdout in some builds) when first imported."""
    if "pybullet" not in sys.modules:
        with silenced_fds():
            import pybullet  # noqa: F401


@contextlib.contextmanager
def silenced_fds(fds=(1, 2)):
    """Point the given file descriptors at the null device for the block (what C code writes
    there is lost), flushing Python's and the C library's buffers on the way in and out."""
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            stream.flush()
    saved = []
    try:
        try:
            for fd in fds:
                saved.append((fd, os.dup(fd)))
            with open(os.devnull, "wb") as null:
                _flush_c_stdio()
                for fd, _ in saved:
                    os.dup2(null.fileno(), fd)
        except OSError:  # a closed fd or no null device: leave the output as it is
            pass
        yield
    finally:
        _flush_c_stdio()
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)


def _flush_c_stdio() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except Exception:  # noqa: BLE001 - no C library to flush (Windows): the banner may show
        pass


def scenario_name(text: str) -> str:
    """argparse type: a known scenario name, or one on a known machine ("S-a@20t");
    otherwise a usage error that lists them."""
    import_pybullet_quietly()  # the scenario module needs the simulator
    from .config import MACHINES
    from .scenarios import list_scenarios, split_name

    known = list_scenarios()
    try:
        base, machine = split_name(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    if machine is not None and machine not in MACHINES:
        raise argparse.ArgumentTypeError(
            f"unknown machine {machine!r} in scenario {text!r}; known machines: {', '.join(MACHINES)}")
    if base in known:
        return text
    by_lower = {k.lower(): k for k in known}
    close = difflib.get_close_matches(text.lower(), list(by_lower), n=1)
    hint = f" (did you mean {by_lower[close[0]]!r}?)" if close else ""
    raise argparse.ArgumentTypeError(
        f"unknown scenario {text!r}{hint}; known scenarios: {', '.join(known)}")


def cmd_list(args) -> int:
    import_pybullet_quietly()
    from .scenarios import list_scenarios, load_scenario

    for name in list_scenarios():
        print(f"{name:5s} {load_scenario(name).description}")
    return 0


def cmd_run_all(args) -> int:
    import_pybullet_quietly()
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
    for stream in (sys.stdout, sys.stderr):  # what a console cannot encode comes out escaped
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
