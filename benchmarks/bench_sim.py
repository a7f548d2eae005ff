"""Simulator speed: real-time factor and control steps/s of one ExcavatorEnv in DIRECT mode.

Run: .venv/bin/python benchmarks/bench_sim.py [--seconds 20] [--rates 1000/1000 1000/250]
Reports the wall-clock real-time factor and the same on this process's CPU time (the honest
figure when other jobs share the cores). Three loads: the machine moving in free air, digging in soil (FEE on every physics step),
and swinging past a board (sonar + clearance queries). Sensors at 100 Hz, sonar at 20 Hz.
"""

from __future__ import annotations

import argparse
import os
import time

from digfuzz.sim.env import Command, EnvConfig, ExcavatorEnv
from digfuzz.sim.kinematics import ik
from digfuzz.sim.scenarios import load_scenario


def case_free(hz: int, act: int):
    return EnvConfig(physics_hz=hz, actuation_hz=act, soil=None), lambda k: Command(joint_velocity=(0.05, -0.05, 0.05) if (k // 200) % 2 else (-0.05, 0.05, -0.05))


def case_dig(hz: int, act: int):
    start = (0.0, *ik(2.1, -0.1, -2.05))
    cfg = EnvConfig(physics_hz=hz, actuation_hz=act, soil="sandy_loam", initial_theta=start)
    return cfg, lambda k: Command(joint_velocity=(0.0, 0.12 if (k // 300) % 2 == 0 else -0.12, 0.0))


def case_swing(hz: int, act: int):
    base = load_scenario("T-2").env_config
    cfg = EnvConfig(physics_hz=hz, actuation_hz=act, soil=base.soil, obstacles=base.obstacles, initial_theta=base.initial_theta)
    return cfg, lambda k: Command(swing_velocity=0.3 if (k // 400) % 2 == 0 else -0.3)


CASES = {"free": case_free, "dig": case_dig, "swing": case_swing}


def measure(name: str, hz: int, act: int, seconds: float) -> tuple[float, float, float]:
    """(real-time factor on the wall clock, the same on this process's CPU time, steps/s)."""
    cfg, policy = CASES[name](hz, act)
    with ExcavatorEnv(cfg) as env:
        env.reset(0)
        steps = int(seconds * cfg.control_hz)
        t0, c0 = time.perf_counter(), time.process_time()
        for k in range(steps):
            env.step(policy(k))
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return seconds / wall, seconds / cpu, steps / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per case")
    parser.add_argument("--rates", nargs="+", default=["1000/1000", "1000/500", "1000/200", "500/500"],
                        help="physics_hz/actuation_hz pairs")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"{'case':6s} {'physics':>8s} {'actuate':>8s} {'RTF wall':>9s} {'RTF cpu':>8s} {'steps/s':>8s}")
    for pair in args.rates:
        hz, act = (int(x) for x in pair.split("/"))
        for name in CASES:
            rtf, rtf_cpu, sps = measure(name, hz, act, args.seconds)
            print(f"{name:6s} {hz:6d}Hz {act:6d}Hz {rtf:8.1f}x {rtf_cpu:7.1f}x {sps:8.0f}")


if __name__ == "__main__":
    main()
