"""`digfuzz run SCENARIO` (one closed-loop episode: trajectory files, plot, verdict) and
`digfuzz campaign` (success rates over jittered seeds, written to docs/results.md).

This module wires the layers together, so it may import all of them: the language loads
and compiles the ruleset, the simulator builds the scenario, the runtime controls it.
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ..contract import GIVE_UP, TRIES
from ..experiments.campaign import default_workers
from ..experiments.stats import wilson_interval
from ..sim.__main__ import import_pybullet_quietly, scenario_name

DEFAULT_RULESET = "arm_digging"


@dataclass
class Run:
    scenario: object
    episode: object
    verdict: object
    ctx: object
    seconds: float
    seed: int = 0
    ruleset: str | None = None


def ruleset_path(name_or_path: str | None, machine: str = "lab") -> Path:
    """A rule file, or a shipped ruleset by name; None: the shipped default for ``machine``."""
    from .. import rulesets

    if not name_or_path:
        return rulesets.path(rulesets.default_for(machine))
    p = Path(name_or_path)
    return p if p.suffix == ".fz" or p.exists() else rulesets.path(name_or_path)


@functools.lru_cache(maxsize=4)
def compiled(path: str, machine: str = "lab"):
    """(ruleset, kernel) for a rule file checked against ``machine``'s profile (a contract
    mismatch is a SemanticError with positioned diagnostics, exit 1), compiled once."""
    import digfuzz

    from ..dsl import load

    ruleset = load(path, machine=machine)
    return ruleset, digfuzz.compile(ruleset)


def context(scenario, ctl):
    """The verdict's view of a scenario: plans, the true geometry of rocks/obstacles, and
    what the ruleset's roles are (its obstacle fact, its give-up count)."""
    from ..experiments.verdicts import Context

    from ..sim.config import Scale

    scale = Scale.between(scenario.env_config.machine)
    kw = {"name": scenario.name, "label": scenario.label,
          "length_scale": scale.factor("length"), "force_scale": scale.factor("force")}
    cfg = ctl.cfg
    if cfg.dig is not None:
        kw["planned"] = cfg.dig.plan.waypoints()
        kw["dig_start"] = tuple(cfg.dig.plan.start)
        rocks = scenario.env_config.rocks
        if rocks:
            rk = rocks[0]
            half_r = rk.size[0] / 2
            half_z = rk.size[0] / 2 if rk.shape == "sphere" else rk.size[2] / 2
            x, _, z = rk.position
            kw["rock_box"] = (x - half_r, x + half_r, z - half_z, z + half_z)
        kio = cfg.dig.kio
        sig = cfg.dig.kernel.signature
        kw["obstacle_fact"] = kio.obstacle_col
        # the count at which the give-up rules can fire (none: the verdict's default)
        n = sig.gate(sig.role(GIVE_UP).target, sig.role(TRIES).target)
        if n is not None:
            kw["n_tries"] = n
    if cfg.transport is not None:
        kw["dd"] = cfg.swing.dd
        kw["d0"] = cfg.swing.d0
        kw["dump_angle"] = cfg.transport.theta_goal
        kw["dump_z"] = cfg.transport.z_goal
        kw["has_obstacle"] = any(o.kind != "target" for o in scenario.env_config.obstacles)
    return Context(**kw)


def prepare(name: str, seed: int, ruleset: str | None = None, law: str = "impedance",
            gui: bool = False):
    """(env, controller, loop config, verdict context, scenario) for one jittered run."""
    from dataclasses import replace

    from ..sim.scenarios import load_scenario

    scenario = load_scenario(name, jitter_seed=seed)
    if gui:
        scenario = replace(scenario, env_config=replace(scenario.env_config, gui=True))
    return (*prepare_scenario(scenario, ruleset, law), scenario)


def prepare_scenario(scenario, ruleset: str | None = None, law: str = "impedance", kernel=None):
    """(env, controller, loop config, verdict context) for a loaded scenario. ``kernel``: a
    KernelLike to dig with (e.g. runtime.kernels.load_module) instead of compiling ``ruleset``."""
    from ..runtime import setup
    from ..sim.config import get_machine
    from ..sim.env import ExcavatorEnv
    from ..sim.sonar import default_offset

    env_cfg = scenario.env_config
    offset = env_cfg.sonar.mount_offset or default_offset(env_cfg.sonar, get_machine(env_cfg.machine))
    if scenario.dig is not None and kernel is None:
        kernel = compiled(str(ruleset_path(ruleset, env_cfg.machine)), env_cfg.machine)[1]
    ctl, loop_cfg = setup.build(scenario, kernel, sonar_offset=offset, law=law)
    env = ExcavatorEnv(env_cfg)
    return env, ctl, loop_cfg, context(scenario, ctl)


def run_one(name: str, seed: int = 0, ruleset: str | None = None, law: str = "impedance",
            gui: bool = False) -> Run:
    from ..runtime.loop import run_episode
    from ..experiments.verdicts import judge
    from ..sim.env import Command

    env, ctl, loop_cfg, ctx, scenario = prepare(name, seed, ruleset, law, gui)
    start = time.perf_counter()
    try:
        episode = run_episode([env], ctl, Command, cfg=loop_cfg, seeds=[seed])
    finally:
        env.close()
    return Run(scenario, episode, judge(episode, ctx), ctx, time.perf_counter() - start, seed, ruleset)


def trace_names(run: Run) -> dict[str, list[str]]:
    """Column labels for the trajectory CSV (rule labels, joint names...)."""
    names = {"p_head": ["boom", "arm", "bucket"], "p_rod": ["boom", "arm", "bucket"],
             "theta": ["1", "2", "3", "4"], "theta_dot": ["1", "2", "3", "4"], "tip_rz": ["r", "z"],
             "cmd_joint_velocity": ["boom", "arm", "bucket"]}
    dig = run.ctx.planned is not None
    if dig:
        machine = run.scenario.env_config.machine
        ruleset = compiled(str(ruleset_path(run.ruleset, machine)), machine)[0]
        names["dig_rules"] = [r.label for r in ruleset.rules]
        names["dig_facts"] = [f.name for f in ruleset.facts]
        names["dig_events"] = [e.name for e in ruleset.events]
        names["dig_target"] = ["r", "z"]
    return names


def save(run: Run, out_dir, stem: str | None = None) -> dict[str, Path]:
    """Trajectory files and the plot of one run; returns every path written."""
    from ..experiments import log, plots

    stem = stem or f"{run.ctx.name}_seed{run.seed}"
    meta = {"scenario": run.ctx.name, "label": run.ctx.label, "verdict": run.verdict.line(),
            "ok": run.verdict.ok, "metrics": run.verdict.metrics}
    paths = log.write_episode(run.episode, out_dir, stem, names=trace_names(run), meta=meta)
    png = Path(out_dir) / f"{stem}.png"
    title = f"{run.ctx.name} ({run.ctx.label}): {'PASS' if run.verdict.ok else 'FAIL'}"
    if run.ctx.planned is not None:
        plots.plot_dig(run.episode, run.ctx, png, title=title)
    else:
        plots.plot_transport(run.episode, run.ctx, png, title=title)
    paths["png"] = png
    return paths


def on_machine(names, machine: str | None) -> list[str]:
    """The scenario names on ``machine`` ("S-a" -> "S-a@20t"); as given without one. A name
    that names another machine is a usage error (exit 2)."""
    from ..sim.scenarios import on_machine as join

    try:
        return list(names) if machine is None else [join(name, machine) for name in names]
    except ValueError as err:
        print(f"digfuzz: error: --machine {machine}: {err}", file=sys.stderr)
        raise SystemExit(2) from None


def cmd_run(args) -> int:
    from ..experiments.cache import enable_compile_cache

    enable_compile_cache()
    import_pybullet_quietly()
    (name,) = on_machine([args.scenario], args.machine)
    run = run_one(name, args.seed, args.ruleset, args.law, args.gui)
    paths = save(run, args.out, f"{name}_seed{args.seed}")
    print(run.verdict.line())
    print(f"wrote {', '.join(str(p) for p in paths.values())}")
    return 0 if run.verdict.ok else 1


def campaign(scenarios, seeds, ruleset=None, law="impedance", progress=None, workers: int = 1):
    """{scenario: [Verdict per seed]} (digfuzz.experiments.run_campaign does the work;
    ``progress(EpisodeResult)`` as each episode finishes)."""
    from ..experiments import Plan, run_campaign

    plan = Plan(tuple(scenarios), tuple(seeds), ruleset, law, workers)
    return run_campaign(plan, progress).verdicts()


def results_markdown(results, seeds, law: str, seconds: float, title: str = "# Closed-loop results",
                     workers: int = 1, ruleset: str | None = None) -> str:
    """The docs/results.md table. ``results``: {scenario: [Verdict per seed]}; ``seconds``:
    the campaign's wall time on ``workers`` worker processes (1: in-process)."""
    rs = Path(ruleset).name if ruleset and Path(ruleset).suffix == ".fz" else f"{ruleset or DEFAULT_RULESET}.fz"
    lines = [title, "",
             (f"Generated by `digfuzz campaign --seeds {len(seeds)}` (seeds {seeds[0]}..{seeds[-1]}, "
              f"swing law `{law}`, ruleset `{rs}`), {seconds:.0f} s wall time with "
              f"{workers} worker{'s' if workers != 1 else ''} on this machine."),
             "Each seed draws the scenario's jitter ranges (docs/sim-api.md); criteria are in",
             "docs/runtime.md and `digfuzz.experiments.verdicts`.", "",
             "| scenario | label | passed | success rate (95 % interval) | mean of key metrics | "
             "failures (seed: reason) |",
             "|---|---|---|---|---|---|"]
    for name, verdicts in results.items():
        ok = sum(v.ok for v in verdicts)
        lo, hi = wilson_interval(ok, len(verdicts))
        fails = "; ".join(f"{s}: {v.reason}" for s, v in zip(seeds, verdicts) if not v.ok) or "-"
        lines.append(f"| {name} | {_label(name)} | {ok}/{len(verdicts)} | "
                     f"{100.0 * ok / max(len(verdicts), 1):.0f} % ({100 * lo:.1f}-{100 * hi:.1f} %) | "
                     f"{_key_metrics(verdicts)} | {fails} |")
    return "\n".join(lines) + "\n"


KEY_METRICS = ("rms_m", "dz_max_m", "dz_min_m", "distinct_tries", "stop_clearance_m",
               "min_clearance_m", "raises")


def _key_metrics(verdicts) -> str:
    import math

    out = []
    for key in KEY_METRICS:
        vals = [float(v.metrics[key]) for v in verdicts if key in v.metrics]
        vals = [x for x in vals if math.isfinite(x)]
        if vals:
            out.append(f"{key} {sum(vals) / len(vals):.3f}")
    return ", ".join(out) or "-"


def _label(name: str) -> str:
    from ..sim.scenarios import load_scenario

    return load_scenario(name).label


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1 (otherwise a usage error)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def cmd_campaign(args) -> int:
    import_pybullet_quietly()
    from ..experiments import Plan, run_campaign
    from ..sim.scenarios import list_scenarios

    names = on_machine(args.scenarios or list_scenarios(), args.machine)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    workers = args.workers or default_workers()

    if args.vary is not None:
        return _varied_campaign(args, names, seeds, workers)

    def progress(result):
        print(f"  {result.line()}  [seed {result.seed}, {result.wall_seconds:.1f} s]", flush=True)

    done = run_campaign(Plan(tuple(names), tuple(seeds), args.ruleset, args.law, workers), progress)
    title = f"## Swing law `{args.law}`" if args.append else "# Closed-loop results"
    text = results_markdown(done.verdicts(), seeds, args.law, done.wall_seconds, title,
                            workers=done.workers, ruleset=args.ruleset)
    _emit(text, args)
    return 0


def _emit(text: str, args) -> None:
    """A campaign's markdown to ``--write`` (appended with ``--append``) or to stdout."""
    if args.write:
        target = Path(args.write)
        if args.append and target.exists():
            text = target.read_text(encoding="utf-8") + "\n" + text
        target.write_text(text, encoding="utf-8")
        print(f"wrote {args.write}")
    else:
        sys.stdout.write(text)


def _varied_campaign(args, names, seeds, workers) -> int:
    """``campaign --vary``: the decision each episode took under each variation."""
    from ..experiments.robustness import VariedPlan, run_varied
    from ..experiments.variations import VARIATIONS

    plan = VariedPlan(tuple(names), tuple(seeds), tuple(args.vary or VARIATIONS), args.ruleset,
                      args.law, workers)
    done = run_varied(plan, lambda d: print(f"  {d.line()}", flush=True))
    text = (f"## Beyond the scenarios' ranges\n\nGenerated by `digfuzz campaign --vary` "
            f"({', '.join(plan.variations)}).\n\n" + done.markdown())
    _emit(text, args)
    return 0 if all(d.ok for d in done.decisions) else 1


def variation_name(value: str) -> str:
    """argparse type: a known variation name (the error lists them)."""
    import argparse

    from ..experiments.variations import VARIATIONS

    if value not in VARIATIONS:
        raise argparse.ArgumentTypeError(f"unknown variation {value!r}; known: {', '.join(VARIATIONS)}")
    return value


def machine_names() -> list[str]:
    from ..sim.config import MACHINES

    return sorted(MACHINES)


def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="run one scenario in closed loop; write trajectory, plot, verdict")
    p.add_argument("scenario", type=scenario_name,
                   help="scenario name (digfuzz sim list): S-a ... T-5, or on a machine: S-a@20t")
    p.add_argument("--machine", choices=machine_names(),
                   help="run the scenario on this machine (its lengths scaled; docs/sim-api.md)")
    p.add_argument("--ruleset", help=f"rule file or shipped name (default {DEFAULT_RULESET})")
    p.add_argument("--seed", type=int, default=0, help="jitter seed (default 0)")
    p.add_argument("--law", choices=("impedance", "apf"), default="impedance",
                   help="swing law: the paper's eq. 3 or the APF baseline")
    p.add_argument("--gui", action="store_true", help="open the pybullet GUI")
    p.add_argument("--out", default="out/run", help="output folder (default out/run)")
    p.set_defaults(func=cmd_run)

    c = subparsers.add_parser("campaign", help="success rate of every scenario over jittered seeds")
    c.add_argument("--seeds", type=positive_int, default=10, help="seeds per scenario (default 10)")
    c.add_argument("--first-seed", type=int, default=0)
    c.add_argument("--scenarios", nargs="*", type=scenario_name, help="default: all")
    c.add_argument("--machine", choices=machine_names(),
                   help="run every scenario on this machine (S-a -> S-a@20t; docs/sim-api.md)")
    c.add_argument("--ruleset")
    c.add_argument("--law", choices=("impedance", "apf"), default="impedance")
    c.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="worker processes, one episode at a time each (default: the CPUs this "
                        f"process may use, {default_workers()} here); 1 runs in this process")
    c.add_argument("--write", metavar="FILE", help="write the markdown table here (e.g. docs/results.md)")
    c.add_argument("--append", action="store_true", help="append a section to --write instead of replacing it")
    c.add_argument("--vary", nargs="*", metavar="VARIATION", type=variation_name,
                   help="run each scenario under these variations beyond its ranges (none named: "
                        "all of them; docs/runtime.md) and report the decision each episode took")
    c.set_defaults(func=cmd_campaign)
