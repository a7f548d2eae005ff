"""`digfuzz demo --out DIR` (what `make demo` runs): the paper's digging cases S-a...S-d and
the transport cases T-1...T-3 in closed loop with the shipped ruleset; each writes its plot,
trajectory files and a one-line verdict, and ``index.md`` lists what was written. The runs
also go into a results file (``--report``/demo_results.parquet, the campaign's schema) and
the report page is built from it as ``digfuzz report`` builds one (docs/report.md).
"""

from __future__ import annotations

import time
from datetime import UTC, datetime
from pathlib import Path

from ..argtypes import seed
from ..sim.__main__ import import_pybullet_quietly, scenario_name

DEMO_SCENARIOS = ("S-a", "S-b", "S-c", "S-d", "T-1", "T-2", "T-3")
DEMO_EXPERIMENT = "demo"
DEMO_RESULTS = "demo_results.parquet"
DEMO_LAW = "impedance"  # run_one's default swing law


def cmd_demo(args) -> int:
    from ..experiments.cache import enable_compile_cache
    from ..experiments.episode import run_one, save

    enable_compile_cache()
    import_pybullet_quietly()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    rows = []
    for name in args.scenarios or DEMO_SCENARIOS:
        run = run_one(name, args.seed, args.ruleset)
        paths = save(run, out, f"{name}_seed{args.seed}")
        print(f"{run.verdict.line()}  [{run.seconds:.1f} s]", flush=True)
        rows.append((name, run, paths))
    passed = sum(r.verdict.ok for _, r, _ in rows)
    lines = ["# digfuzz demo", "",
             (f"Seed {args.seed}, shipped ruleset, {time.perf_counter() - start:.0f} s; "
              f"{passed}/{len(rows)} scenarios passed."), "",
             "| scenario | verdict | plot | trajectory |", "|---|---|---|---|"]
    for name, run, paths in rows:
        verdict = run.verdict.line().split(": ", 1)[1]
        lines.append(f"| {name} | {verdict} | [{paths['png'].name}]({paths['png'].name}) | "
                     f"[{paths['csv'].name}]({paths['csv'].name}), [{paths['npz'].name}]({paths['npz'].name}) |")
    index = out / "index.md"
    index.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"{passed}/{len(rows)} passed; wrote {index}")
    begun = time.perf_counter()
    report = write_report([run for _, run, _ in rows], args.ruleset, Path(args.report))
    print(f"wrote {report}  [{time.perf_counter() - begun:.1f} s]")
    return 0  # the demo ran; the verdicts are its findings, not an error


def result_rows(runs, ruleset: str, sha256: str):
    """The demo's runs as rows of a results file (experiments.results), one per run."""
    from ..experiments.results import RunRow, provenance
    from ..experiments.runner import config_hash
    from ..experiments.spec import BASELINE, RunSpec

    prov = provenance()
    rows = []
    for run in runs:
        spec = RunSpec(DEMO_EXPERIMENT, run.ctx.name, run.seed, ruleset, DEMO_LAW, BASELINE, sha256)
        t = run.episode.arrays()["t"][:, 0]
        rows.append(RunRow(spec.run_key, spec.experiment, spec.scenario, spec.machine, spec.seed,
                           spec.variation, spec.ruleset, spec.law, bool(run.verdict.ok), run.verdict.reason,
                           float(len(t) * (t[1] - t[0])), float(run.seconds),
                           tuple((k, v.item() if hasattr(v, "item") else v) for k, v in run.verdict.metrics.items()),
                           sha256, prov.digfuzz_version, prov.git_revision, config_hash(spec, run.scenario),
                           datetime.now(UTC)))
    return rows


def write_report(runs, ruleset: str | None, out: Path) -> Path:
    """The demo's runs as a results file in ``out``, and the report page built from it."""
    from ..experiments import results
    from ..experiments.episode import DEFAULT_RULESET, compiled, ruleset_path
    from ..experiments.report import build_report
    from ..experiments.spec import DEFAULT_MACHINE

    rs = compiled(str(ruleset_path(ruleset, DEFAULT_MACHINE)), DEFAULT_MACHINE)[0]
    path = results.write(out / DEMO_RESULTS, result_rows(runs, ruleset or DEFAULT_RULESET, rs.source_sha256 or ""))
    return build_report(path, out, ruleset=ruleset, runs=runs).path


def register(subparsers) -> None:
    p = subparsers.add_parser("demo", help="run the paper's scenarios in closed loop; plots and verdicts")
    p.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    p.add_argument("--report", default="out/report", metavar="DIR",
                   help="folder of the results file and report page (default out/report)")
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--ruleset", help="rule file or shipped name (default arm_digging)")
    p.add_argument("--scenarios", nargs="*", type=scenario_name, help=f"default: {' '.join(DEMO_SCENARIOS)}")
    p.set_defaults(func=cmd_demo)
