"""`digfuzz campaign`: an experiment (a TOML spec file, or the flags) run on a backend, its
rows written to a Parquet results file as runs finish (a rerun of the same command runs only
what the file lacks), then summarised; `--summary FILE` summarises a results file alone.

Argument parsing, printing and exit codes only: digfuzz.experiments does the work
(docs/experiments.md).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..argtypes import positive_int, seconds, seed
from ..experiments.batch import BATCH_ROWS
from ..experiments.campaign import default_workers
from ..sim.__main__ import import_pybullet_quietly, scenario_name

DEFAULT_OUT_DIR = Path("out/campaign")
DEFAULT_SEEDS = 10
FLAG_NAME = "campaign"  # the experiment name of a campaign given by flags
VARY_NAME = "vary"  # ... and of one given with --vary
SPEC_FLAGS = ("seeds", "first_seed", "scenarios", "machine", "ruleset", "law", "vary", "name")


def variation_name(value: str) -> str:
    """argparse type: a known variation name (the error lists them)."""
    from ..experiments.variations import VARIATIONS

    if value not in VARIATIONS:
        raise argparse.ArgumentTypeError(f"unknown variation {value!r}; known: {', '.join(VARIATIONS)}")
    return value


def experiment_of(args):
    """The Experiment the spec file or the flags describe (SpecError for a bad one)."""
    from ..experiments.spec import Experiment
    from ..experiments.spec_toml import load_experiment
    from ..experiments.variations import VARIATIONS
    from ..sim.scenarios import list_scenarios

    if args.spec is not None:
        given = [f"--{f.replace('_', '-')}" for f in SPEC_FLAGS if getattr(args, f) is not None]
        if given:
            usage(f"{args.spec} describes the experiment; {', '.join(given)} cannot change it")
        return load_experiment(args.spec)
    count = args.seeds or DEFAULT_SEEDS
    first = args.first_seed or 0
    vary = args.vary is not None
    return Experiment(name=args.name or (VARY_NAME if vary else FLAG_NAME),
                      scenarios=tuple(args.scenarios or list_scenarios()),
                      seeds=tuple(range(first, first + count)),
                      rulesets=(args.ruleset,) if args.ruleset else (),
                      law=args.law or "impedance",
                      variations=tuple(args.vary or VARIATIONS) if vary else ("none",),
                      machines=(args.machine,) if args.machine else ())


def usage(message: str):
    print(f"digfuzz campaign: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def cmd_campaign(args) -> int:
    from ..experiments.results import ResultsError
    from ..experiments.spec import SpecError

    try:
        if args.summary is not None:
            return _summary(args)
        return _campaign(args)
    except (SpecError, ResultsError) as err:
        print(f"digfuzz: error: {err}", file=sys.stderr)
        return 1


def _campaign(args) -> int:
    from ..experiments import backends, progress
    from ..experiments.cache import enable_compile_cache
    from ..experiments.results import ResultsStore, read_results
    from ..experiments.runner import run_experiment

    import_pybullet_quietly()  # a spec file's scenarios load the simulator
    experiment = experiment_of(args)
    backend = backends.backend(args.backend, args.workers, args.address, args.batch_rows)
    out = Path(args.out) if args.out else DEFAULT_OUT_DIR / f"{experiment.name}.parquet"
    store = ResultsStore(out, flush_seconds=args.flush_seconds)
    runs = experiment.runs()
    skipped = len(store.done_keys() & {r.run_key for r in runs})
    print(f"{experiment.name}: {len(runs)} runs, {skipped} already in {out}", file=sys.stderr)
    if skipped < len(runs):
        enable_compile_cache()
    try:
        with progress.reporter(len(runs), skipped, args.quiet) as report:
            outcome = run_experiment(experiment, store, backend, report)
    except KeyboardInterrupt:  # the runner flushed what finished; say where it is
        kept = len(store.done_keys() & {r.run_key for r in runs})
        where = (f"are kept in {out} and its parts ({store.parts_dir.name}); the same command "
                 "goes on from there") if kept else "were kept: none had finished"
        print(f"interrupted: {kept} of {len(runs)} runs of {experiment.name} {where}",
              file=sys.stderr)
        return 130
    keys = {r.run_key for r in runs}
    rows = [r for r in read_results(out) if r.run_key in keys]
    print(f"wrote {out} ({len(rows)} runs of {experiment.name}: {outcome.ran} run now, "
          f"{outcome.skipped} from before)")
    _print_summary(rows, experiment.name)
    if args.write:
        fresh = outcome.skipped == 0 and outcome.ran > 0
        _write_markdown(rows, args, experiment.law, outcome.wall_seconds if fresh else None,
                        outcome.workers if fresh else None)
    varied_failed = args.vary is not None and not all(r.ok for r in rows)
    return 1 if varied_failed else 0


def _summary(args) -> int:
    from ..experiments.results import read_results

    given = [f"--{f.replace('_', '-')}" for f in SPEC_FLAGS if getattr(args, f) is not None]
    if args.spec is not None or given:
        usage(f"--summary reads a results file; it takes no spec file or {', '.join(given) or 'spec flags'}")
    rows = read_results(args.summary)
    _print_summary(rows, str(args.summary))
    if args.write:
        laws = sorted({r.law for r in rows}) or ["impedance"]
        _write_markdown(rows, args, ", ".join(laws), None, None)
    return 0


def _print_summary(rows, title: str) -> None:
    from rich.console import Console

    from ..experiments.summary import summary_table

    Console(highlight=False).print(summary_table(rows, title))


def _write_markdown(rows, args, law: str, wall: float | None, workers: int | None) -> None:
    """docs/results.md text from ``rows``; the wall time and workers from the rows where this
    command did not run them all itself."""
    from ..experiments.summary import results_markdown_of, span

    import_pybullet_quietly()  # the table's labels load the scenarios
    if wall is None or workers is None:
        wall, workers = span(rows)
    title = f"## Swing law `{law}`" if args.append else "# Closed-loop results"
    text = results_markdown_of(rows, law, wall, workers, title)
    target = Path(args.write)
    if args.append and target.exists():
        text = target.read_text(encoding="utf-8") + "\n" + text
    target.write_text(text, encoding="utf-8")
    print(f"wrote {args.write}")


def register(subparsers, machine_names) -> None:
    from ..experiments.backends import BACKENDS

    c = subparsers.add_parser("campaign", help="success rate of every scenario over jittered seeds, "
                                               "results in Parquet (docs/experiments.md)")
    c.add_argument("spec", nargs="?", metavar="FILE.toml",
                   help="an experiment spec file, or a shipped one by name (robustness; "
                        "docs/experiments.md); otherwise the flags describe it")
    c.add_argument("--name", help=f"the experiment's name (default {FLAG_NAME}, with --vary {VARY_NAME})")
    c.add_argument("--seeds", type=positive_int, default=None, metavar="N",
                   help=f"seeds per scenario (default {DEFAULT_SEEDS})")
    c.add_argument("--first-seed", type=seed, default=None, metavar="SEED", help="the first seed (default 0)")
    c.add_argument("--scenarios", nargs="*", type=scenario_name, help="default: all")
    c.add_argument("--machine", choices=machine_names,
                   help="run every scenario on this machine (S-a -> S-a@20t; docs/sim-api.md)")
    c.add_argument("--ruleset", help="rule file or shipped name (default: the machine's shipped one)")
    c.add_argument("--law", choices=("impedance", "apf"), default=None, help="swing law (default impedance)")
    c.add_argument("--vary", nargs="*", metavar="VARIATION", type=variation_name,
                   help="run each scenario under these variations beyond its ranges (none named: "
                        "all of them; docs/runtime.md) and report the decision each episode took")
    c.add_argument("--out", metavar="FILE.parquet",
                   help=f"the results file (default {DEFAULT_OUT_DIR}/EXPERIMENT.parquet); runs it "
                        "holds already are not run again")
    c.add_argument("--backend", choices=BACKENDS, default="local",
                   help="local: worker processes on this machine; ray: Ray tasks (pip install "
                        "'digfuzz[ray]')")
    c.add_argument("--address", help="with --backend ray: a running cluster's address (default: "
                                     "start a local Ray instance)")
    c.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="runs at once (default: the CPUs this process may use, "
                        f"{default_workers()} here, or with --backend ray the cluster's); 1 runs "
                        "in this process")
    c.add_argument("--batch-rows", type=positive_int, default=BATCH_ROWS, metavar="N",
                   help=f"runs of one scenario stepped together in one process (default "
                        f"{BATCH_ROWS}; 1: one run at a time; the rows do not depend on it)")
    c.add_argument("--flush-seconds", type=seconds, default=10.0, metavar="S",
                   help="write finished runs to the results file's parts at least this often "
                        "(default 10 s): what a killed campaign can lose and run again")
    c.add_argument("--quiet", action="store_true",
                   help="one line per finished run instead of the progress bar")
    c.add_argument("--summary", metavar="FILE.parquet",
                   help="print the success table of a results file and run nothing")
    c.add_argument("--write", metavar="FILE", help="write the markdown table here (e.g. docs/results.md)")
    c.add_argument("--append", action="store_true", help="append a section to --write instead of replacing it")
    c.set_defaults(func=cmd_campaign)
