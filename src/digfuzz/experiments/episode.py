"""One closed-loop episode, wired from every layer: the ruleset loaded against the
scenario's machine and compiled (once per process), the scenario built, the runtime's
controller set up, the episode run and judged; its trajectory files and plot.

``prepare`` and ``prepare_scenario`` are what campaigns, tests and benchmarks build an
episode with; ``run_one`` and ``save`` are ``digfuzz run``.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from pathlib import Path

from ..contract import GIVE_UP, TRIES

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
    from ..sim.config import Scale
    from .verdicts import Context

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
    from ..sim.env import Command
    from .verdicts import judge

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
    from . import log, plots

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
