"""`digfuzz report RESULTS.parquet` (one self-contained HTML page from a results file) and
`digfuzz plot FILE.fz` (the ruleset's membership functions and control surfaces as PNGs)."""

from __future__ import annotations

import argparse
import sys

from .dsl_cmds import machine_name


def held_value(text: str) -> tuple[str, float]:
    """`--at NAME=VALUE`: an input held at VALUE (universe units) on the control surfaces."""
    name, sep, value = text.partition("=")
    try:
        number = float(value)
    except ValueError:
        number = None
    if not sep or not name or number is None:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE (universe units), got {text!r}")
    return name, number


def fraction(text: str) -> float:
    """`--hold`: a fraction of the universe, 0 to 1."""
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a fraction from 0 to 1, got {text!r}")
    return value


def surface_choice(text: str) -> tuple[str, str, str]:
    """`--surface OUT:X,Y`: output OUT against inputs X and Y."""
    out, sep, rest = text.partition(":")
    inputs = rest.split(",")
    if not sep or not out or len(inputs) != 2 or not all(inputs):
        raise argparse.ArgumentTypeError(f"expected OUTPUT:INPUT,INPUT, got {text!r}")
    return out, inputs[0], inputs[1]


def _unknown(names, known, what: str) -> str | None:
    bad = [n for n in names if n not in known]
    return f"unknown {what} {', '.join(map(repr, bad))}; known: {', '.join(known)}" if bad else None


def surfaces_for(ruleset, kernel, args):
    """The control surfaces asked for (default: each output's two most read inputs), or an
    error message naming what the ruleset lacks."""
    from ..experiments.report.ruleset_figures import SurfaceSpec, default_surfaces

    inputs = [v.name for v in ruleset.inputs]
    outputs = [v.name for v in ruleset.outputs]
    problem = _unknown([n for n, _ in args.at], inputs, "input(s) in --at")
    for out, x, y in args.surface or ():
        problem = problem or _unknown([out], outputs, "output in --surface") or _unknown(
            [x, y], inputs, "input(s) in --surface") or (
            f"--surface {out}:{x},{y} names one input twice" if x == y else None)
    if problem:
        return None, problem
    if args.surface:
        return tuple(SurfaceSpec(o, x, y, args.hold, tuple(args.at)) for o, x, y in args.surface), None
    return default_surfaces(ruleset, kernel, args.hold, tuple(args.at)), None


def cmd_plot(args) -> int:
    import digfuzz

    from ..experiments.report.ruleset_figures import write_ruleset_plots

    ruleset = digfuzz.load(args.file, machine=args.machine)
    kernel = digfuzz.compile(ruleset)
    surfaces, problem = surfaces_for(ruleset, kernel, args)
    if problem:
        print(f"digfuzz: error: {args.file}: {problem}", file=sys.stderr)
        return 1
    written = write_ruleset_plots(ruleset, kernel, args.out, surfaces)
    m, n = len(written.membership), len(written.surfaces)
    why = f" (a control surface needs two inputs; {ruleset.name} has {len(ruleset.inputs)})" \
        if not n and len(ruleset.inputs) < 2 else ""
    print(f"wrote {m} membership plot{'s' * (m != 1)} and {n} control "
          f"surface{'s' * (n != 1)} to {args.out}{why}")
    return 0


def cmd_report(args) -> int:
    from ..experiments.cache import enable_compile_cache
    from ..experiments.report import ReportError, build_report
    from ..sim.__main__ import import_pybullet_quietly

    enable_compile_cache()
    import_pybullet_quietly()

    def progress(run):
        print(f"  re-ran {run.verdict.line()}  [{run.seconds:.1f} s]", flush=True)

    try:
        built = build_report(args.results, args.out, ruleset=args.ruleset, surfaces_at=tuple(args.at),
                            progress=progress)
    except ReportError as err:
        print(f"digfuzz: error: {err}", file=sys.stderr)
        return 1
    print(f"wrote {built.path}")
    return 0


def register(subparsers) -> None:
    r = subparsers.add_parser("report", help="an HTML page of a results file: rates, episodes, rules")
    r.add_argument("results", help="results file (Parquet, one row per run; digfuzz campaign)")
    r.add_argument("--out", default="out/report", help="output folder (default out/report)")
    r.add_argument("--ruleset", help="rule file or shipped name to re-run and show "
                                     "(default: the one the results name)")
    r.add_argument("--at", action="append", type=held_value, default=[], metavar="NAME=VALUE",
                   help="hold this input at VALUE (universe units) on the control surfaces")
    r.set_defaults(func=cmd_report)

    p = subparsers.add_parser("plot", help="a ruleset's membership functions and control surfaces as PNGs")
    p.add_argument("file", help="rule file (.fz)")
    p.add_argument("--machine", type=machine_name, metavar="NAME",
                   help="check the contract with this machine (default: the file's machine line)")
    p.add_argument("--out", default="out/plot", help="output folder (default out/plot)")
    p.add_argument("--surface", action="append", type=surface_choice, metavar="OUT:X,Y",
                   help="draw OUT against inputs X and Y (repeatable; default: each output against "
                        "the two inputs its rules read most)")
    p.add_argument("--hold", type=fraction, default=0.5, metavar="FRACTION",
                   help="where the other inputs sit on their universe (0 lo ... 1 hi; default 0.5)")
    p.add_argument("--at", action="append", type=held_value, default=[], metavar="NAME=VALUE",
                   help="hold this input at VALUE (universe units) instead")
    p.set_defaults(func=cmd_plot)
