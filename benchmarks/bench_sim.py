"""Simulator speed and the fast physics' fidelity, one ExcavatorEnv in DIRECT mode.

Speed: .venv/bin/python benchmarks/bench_sim.py [--seconds 10] [--modes reference fast ...]
Every mode runs the same four loads in one process: the machine moving in free air, digging in
soil, swinging past a board (sonar + clearance queries), and pushing the arm into an immovable
rock (stalled at relief half the time: contact solving); sensors at 100 Hz, sonar at 20 Hz.
Reported: CPU microseconds per control tick (`ExcavatorEnv.step`, this process's CPU time, the
fairer figure when other jobs share the cores), the same as a real-time factor, and each mode's
cost relative to the first one. The best of `--repeat` runs is kept.

Fidelity: .venv/bin/python benchmarks/bench_sim.py --validate S-b S-c S-d --seeds 0 1 2 3 4
runs the closed loop (the shipped ruleset, `digfuzz run`'s path) in every mode on the same seeds
and prints a markdown table of the verdict, the peak head pressures the controller read, the
peak bucket-rock contact force and the peak anchor load.

A mode is PHYSICS[/HZ[/SOLVER_ITERATIONS]]: "reference", "fast", "fast/1000", "reference/500";
HZ is EnvConfig.fast_physics_hz for "fast" (its physics rate away from contacts) and physics_hz
for "reference"; a field left out keeps the EnvConfig default.
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace

from digfuzz.sim.env import Command, EnvConfig, ExcavatorEnv
from digfuzz.sim.kinematics import ik
from digfuzz.sim.scenarios import load_scenario


def case_free():
    return EnvConfig(soil=None), lambda k: Command(joint_velocity=(0.05, -0.05, 0.05) if (k // 200) % 2 else (-0.05, 0.05, -0.05))


def case_dig():
    start = (0.0, *ik(2.1, -0.1, -2.05))
    cfg = EnvConfig(soil="sandy_loam", initial_theta=start)
    return cfg, lambda k: Command(joint_velocity=(0.0, 0.12 if (k // 300) % 2 == 0 else -0.12, 0.0))


def case_swing():
    base = load_scenario("T-2").env_config
    cfg = EnvConfig(soil=base.soil, obstacles=base.obstacles, initial_theta=base.initial_theta)
    return cfg, lambda k: Command(swing_velocity=0.3 if (k // 400) % 2 == 0 else -0.3)


def case_push():
    from digfuzz.sim.rocks import RockSpec

    rock = RockSpec(shape="box", size=(0.2, 0.5, 0.2), position=(1.2, 0.0, -0.05))  # immovable
    cfg = EnvConfig(soil=None, rocks=(rock,), initial_theta=(0.0, 0.25, 1.35, 1.2))
    return cfg, lambda k: Command(joint_velocity=(0.0, 0.4 if (k // 300) % 2 == 0 else -0.1, 0.0))


CASES = {"free": case_free, "dig": case_dig, "swing": case_swing, "push": case_push}


def mode_overrides(mode: str) -> dict:
    """EnvConfig fields of a mode string PHYSICS[/HZ[/SOLVER_ITERATIONS]]."""
    parts = mode.split("/")
    out: dict = {"physics": parts[0]}
    if len(parts) > 1 and parts[1]:  # fast: the motors' substep rate (near contacts: physics_hz)
        out["fast_physics_hz" if parts[0] == "fast" else "physics_hz"] = int(parts[1])
    if len(parts) > 2 and parts[2]:
        out["solver_iterations"] = int(parts[2])
    return out


def measure(name: str, mode: str, seconds: float) -> float:
    """CPU microseconds per control tick of one load in one mode."""
    cfg, policy = CASES[name]()
    cfg = replace(cfg, **mode_overrides(mode))
    with ExcavatorEnv(cfg) as env:
        env.reset(0)
        for k in range(20):  # warm the caches (soil factors, contact pairs)
            env.step(policy(k))
        steps = int(seconds * cfg.control_hz)
        c0 = time.process_time()
        for k in range(steps):
            env.step(policy(k))
        return (time.process_time() - c0) / steps * 1e6


def speed(modes, seconds: float, repeat: int) -> None:
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; CPU us per control tick "
          f"(10 ms), best of {repeat}")
    best: dict = {}
    for _ in range(repeat):
        for mode in modes:
            for name in CASES:
                us = measure(name, mode, seconds)
                best[mode, name] = min(best.get((mode, name), us), us)
    print(f"| case | mode | us/tick | RTF (cpu) | cost vs {modes[0]} |")
    print("|---|---|---|---|---|")
    for name in CASES:
        for mode in modes:
            us = best[mode, name]
            print(f"| {name} | {mode} | {us:.0f} | {1e4 / us:.0f}x | {us / best[modes[0], name]:.2f} |")


def run_closed_loop(name: str, seed: int, mode: str) -> dict:
    """One `digfuzz run NAME --seed SEED` episode in `mode`; verdict and peak loads."""
    import numpy as np

    from digfuzz.experiments import episode
    from digfuzz.runtime.loop import run_episode
    from digfuzz.experiments.verdicts import judge

    env, ctl, loop_cfg, ctx, scenario = episode.prepare(name, seed)
    env.close()
    env = ExcavatorEnv(replace(scenario.env_config, **mode_overrides(mode)))
    peak = {"contact": 0.0, "reference_ticks": 0, "step_cpu": 0.0}
    step = env.step

    def stepped(cmd):
        c0 = time.process_time()
        obs = step(cmd)
        peak["step_cpu"] += time.process_time() - c0
        peak["reference_ticks"] += bool(getattr(env, "_in_reference", False))
        if env.world.rocks:  # pybullet reports contact impulse / whole step: x substeps for N
            pts = env.client.getContactPoints(env.robot.body, env.world.rocks[0].body)
            peak["contact"] = max(peak["contact"], sum(p[9] for p in pts) * env.inner)
        return obs

    env.step = stepped
    c0 = time.process_time()
    try:
        episode = run_episode([env], ctl, Command, cfg=loop_cfg, seeds=[seed])
    finally:
        env.close()
    cpu = time.process_time() - c0
    verdict = judge(episode, ctx)
    rocks = episode.truth[-1][0]["rocks"]
    rock = rocks[0] if rocks else {}
    return {"ok": verdict.ok, "reason": verdict.reason, "p_head": episode.arrays()["p_head"][:, 0].max(axis=0),
            "contact": peak["contact"], "anchor": rock.get("peak_anchor_force", float("nan")),
            "freed": rock.get("freed"), "in_bucket": rock.get("in_bucket"), "ticks": len(episode.truth),
            "reference_ticks": peak["reference_ticks"], "step_cpu": peak["step_cpu"],
            "cpu": cpu, "metrics": verdict.metrics}


def validate(names, seeds, modes) -> None:
    print("| scenario | seed | mode | verdict | peak p_head boom / arm / bucket (MPa) | peak contact (kN) "
          "| peak anchor load (kN) | rock freed / in bucket | ticks (near contact) | env.step us/tick |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in names:
        for seed in seeds:
            for mode in modes:
                r = run_closed_loop(name, seed, mode)
                p = " / ".join(f"{x / 1e6:.1f}" for x in r["p_head"])
                print(f"| {name} | {seed} | {mode} | {'PASS' if r['ok'] else 'FAIL'} ({r['reason']}) | {p} "
                      f"| {r['contact'] / 1e3:.1f} | {r['anchor'] / 1e3:.1f} | {r['freed']} / {r['in_bucket']} "
                      f"| {r['ticks']} ({r['reference_ticks']}) | {r['step_cpu'] / r['ticks'] * 1e6:.0f} |", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per load and mode")
    parser.add_argument("--repeat", type=int, default=2, help="runs per load and mode (the best is kept)")
    parser.add_argument("--modes", nargs="+", default=["reference", "fast"],
                        help="PHYSICS[/HZ[/SOLVER_ITERATIONS]], the first is the baseline")
    parser.add_argument("--validate", nargs="*", metavar="SCENARIO",
                        help="closed-loop fidelity table instead of speed (default S-b S-c S-d)")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    args = parser.parse_args()
    if args.validate is not None:
        validate(args.validate or ["S-b", "S-c", "S-d"], args.seeds, args.modes)
    else:
        speed(args.modes, args.seconds, args.repeat)


if __name__ == "__main__":
    main()
