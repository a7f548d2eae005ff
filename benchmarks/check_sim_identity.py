"""Bit-identity check of the simulator: digests of fixed episodes, to compare across commits.

    .venv/bin/python benchmarks/check_sim_identity.py --record DIR     # closed loop, writes DIR
    .venv/bin/python benchmarks/check_sim_identity.py --compare DIR    # replay, compares to DIR
    .venv/bin/python benchmarks/check_sim_identity.py --compare DIR --closed-loop

Cases: the closed loop (the shipped ruleset, `digfuzz run`'s path) of S-a..S-d seeds 0 and 1
on the lab machine and S-c@20t seed 0, and bench_sim's four loads in the reference and fast
modes. Per case: the sha256 of every observation's float64 bytes, tick by tick, another of
every tick's ground truth (`env.info()`), and for the closed loop the verdict and metrics.
`--record` also stores each closed-loop episode's commands; `--compare` replays them through
the env alone (no controller: the check does not move when the controller does) unless
`--closed-loop` reruns the whole loop. Any differing digest is printed and the exit code is 1.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import pickle
import struct
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path

import numpy as np

CLOSED_LOOP = tuple((name, seed) for name in ("S-a", "S-b", "S-c", "S-d") for seed in (0, 1)) + (("S-c@20t", 0),)
BENCH_MODES = ("reference", "fast")
BENCH_TICKS = 600  # control ticks per bench load and mode
OBS_FIELDS = ("t", "p_head", "p_rod", "theta", "theta_dot", "tip", "tip_rz", "sonar_range", "sonar_valid", "fill")
COMMAND_FIELDS = ("cylinder_velocity", "joint_velocity", "swing_torque", "swing_velocity")


def feed(h, value) -> None:
    """Every bit of ``value`` (arrays, floats, containers) into the hash ``h``, with its type."""
    if isinstance(value, np.ndarray):
        h.update(f"a{value.dtype.str}{value.shape}".encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, (bool, np.bool_)):
        h.update(b"T" if value else b"F")
    elif isinstance(value, (float, np.floating)):
        h.update(b"f" + struct.pack("<d", float(value)))
    elif isinstance(value, (int, np.integer)):
        h.update(f"i{int(value)}".encode())
    elif value is None:
        h.update(b"N")
    elif isinstance(value, str):
        h.update(b"s" + value.encode() + b"\0")
    elif isinstance(value, dict):
        h.update(f"d{len(value)}".encode())
        for key in sorted(value):
            feed(h, key)
            feed(h, value[key])
    elif isinstance(value, (list, tuple)):
        h.update(f"l{len(value)}".encode())
        for v in value:
            feed(h, v)
    else:
        raise TypeError(f"cannot digest {type(value).__name__}")


class Digest:
    """Running digests of one episode's observations and ground truth."""

    def __init__(self):
        self.obs, self.info, self.ticks = hashlib.sha256(), hashlib.sha256(), 0

    def add_obs(self, obs) -> None:
        for name in OBS_FIELDS:
            feed(self.obs, np.asarray(getattr(obs, name), dtype=np.float64))
        self.ticks += 1

    def add_info(self, info: dict) -> None:
        feed(self.info, info)

    def result(self) -> dict:
        return {"ticks": self.ticks, "obs": self.obs.hexdigest(), "info": self.info.hexdigest()}


def closed_loop(name: str, seed: int) -> tuple[dict, list]:
    """One `digfuzz run NAME --seed SEED` episode: its digests, verdict, metrics and commands."""
    from digfuzz.experiments import episode as ep
    from digfuzz.experiments.verdicts import judge
    from digfuzz.runtime.loop import run_episode
    from digfuzz.sim.env import Command

    env, ctl, loop_cfg, ctx, _scenario = ep.prepare(name, seed)
    digest, commands = Digest(), []
    step = env.step

    def stepped(cmd):
        commands.append({f: getattr(cmd, f) for f in COMMAND_FIELDS})
        obs = step(cmd)
        digest.add_obs(obs)
        return obs

    env.step = stepped
    try:
        episode = run_episode([env], ctl, Command, cfg=loop_cfg, seeds=[seed])
    finally:
        env.close()
    for per_row in episode.truth:
        digest.add_info(per_row[0])
    verdict = judge(episode, ctx)
    out = digest.result()
    out["verdict"] = f"{'PASS' if verdict.ok else 'FAIL'} ({verdict.reason})"
    out["metrics"] = {k: (v if not isinstance(v, float) or math.isfinite(v) else repr(v))
                      for k, v in sorted(verdict.metrics.items())}
    return out, commands


def replay(name: str, seed: int, commands: list) -> dict:
    """The recorded commands of one closed-loop episode through its env alone."""
    from digfuzz.sim.env import Command, ExcavatorEnv
    from digfuzz.sim.scenarios import load_scenario

    digest = Digest()
    with ExcavatorEnv(load_scenario(name, jitter_seed=seed).env_config) as env:
        env.reset(seed=seed)
        for kw in commands:
            digest.add_obs(env.step(Command(**kw)))
            digest.add_info(env.info())
    return digest.result()


def bench_case(name: str, mode: str) -> dict:
    """bench_sim's load ``name`` in ``mode`` for BENCH_TICKS control ticks."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_sim

    from digfuzz.sim.env import ExcavatorEnv

    cfg, policy = bench_sim.CASES[name]()
    digest = Digest()
    with ExcavatorEnv(replace(cfg, **bench_sim.mode_overrides(mode))) as env:
        digest.add_obs(env.reset(0))
        for k in range(BENCH_TICKS):
            digest.add_obs(env.step(policy(k)))
            digest.add_info(env.info())
    return digest.result()


def _job(kind: str, args: tuple):
    t0 = time.perf_counter()
    result = {"closed": closed_loop, "replay": replay, "bench": bench_case}[kind](*args)
    return result, time.perf_counter() - t0


def run_all(jobs: dict, workers: int) -> dict:
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
        futures = {key: pool.submit(_job, kind, args) for key, (kind, args) in jobs.items()}
        out = {}
        for key, fut in futures.items():
            out[key], seconds = fut.result()
            print(f"  {key}: {seconds:.1f} s", flush=True)
    return out


def bench_jobs() -> dict:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_sim

    return {f"bench {name} {mode}": ("bench", (name, mode)) for mode in BENCH_MODES for name in bench_sim.CASES}


def record(out_dir: Path, workers: int) -> None:
    jobs = {f"{name} seed {seed}": ("closed", (name, seed)) for name, seed in CLOSED_LOOP} | bench_jobs()
    results = run_all(jobs, workers)
    digests, commands = {}, {}
    for key, value in results.items():
        if isinstance(value, tuple):
            digests[key], commands[key] = value
        else:
            digests[key] = value
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "digests.json").write_text(json.dumps(digests, indent=1, sort_keys=True))
    with open(out_dir / "commands.pickle", "wb") as f:
        pickle.dump(commands, f)
    print(f"recorded {len(digests)} cases")


def compare(ref_dir: Path, workers: int, full: bool) -> int:
    want = json.loads((ref_dir / "digests.json").read_text())
    with open(ref_dir / "commands.pickle", "rb") as f:
        commands = pickle.load(f)
    jobs = {}
    for name, seed in CLOSED_LOOP:
        key = f"{name} seed {seed}"
        jobs[key] = ("closed", (name, seed)) if full else ("replay", (name, seed, commands[key]))
    jobs |= bench_jobs()
    got = run_all(jobs, workers)
    bad = 0
    for key, value in got.items():
        value = value[0] if isinstance(value, tuple) else value
        fields = [f for f in value if f in want[key]]
        diff = [f for f in fields if value[f] != want[key][f]]
        if diff:
            bad += 1
            print(f"DIFFERS {key}: " + ", ".join(f"{f}: {want[key][f]} -> {value[f]}" for f in diff))
    print(f"{len(got) - bad} of {len(got)} cases identical" + ("" if full else " (closed loops replayed)"))
    return 1 if bad else 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--record", type=Path, metavar="DIR", help="run the closed loops and write DIR")
    group.add_argument("--compare", type=Path, metavar="DIR", help="compare against a recorded DIR")
    parser.add_argument("--closed-loop", action="store_true", help="with --compare: rerun the whole loop")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = parser.parse_args()
    if args.record:
        record(args.record, args.workers)
    else:
        sys.exit(compare(args.compare, args.workers, args.closed_loop))


if __name__ == "__main__":
    main()
