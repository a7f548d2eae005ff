"""XLA's CPU threading in a closed-loop process: jax's defaults (async dispatch, the Eigen
thread pool) against one inline thread (JAX_CPU_ENABLE_ASYNC_DISPATCH=false, XLA_FLAGS
--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1), in one run.

Run: .venv/bin/python benchmarks/bench_loop_threads.py [--scenario S-a] [--seed 0] [--pairs 4]

The settings are process-wide and read when jax is imported, so each measurement is its own
process: default, inline, default, inline... (``--pairs`` of them), each running one warm-up
episode and then a timed one of the same scenario and seed; the timed episode's wall time,
its kernel-call time (cProfile of Tick.__call__) and its trajectory's checksum are printed.
Medians and the ratio come last; the checksums must all be equal.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

CHILD = r"""
import cProfile, hashlib, json, pstats, sys, time
from digfuzz.experiments.episode import prepare
from digfuzz.runtime.loop import run_episode
from digfuzz.sim.env import Command
name, seed = sys.argv[1], int(sys.argv[2])
for timed in (False, True):
    env, ctl, cfg, ctx, _ = prepare(name, seed)
    prof = cProfile.Profile()
    start = time.perf_counter()
    if timed:
        prof.enable()
    episode = run_episode([env], ctl, Command, cfg=cfg, seeds=[seed])
    prof.disable()
    wall = time.perf_counter() - start
    env.close()
stats = pstats.Stats(prof).stats
kernel = sum(v[3] for k, v in stats.items() if k[0].endswith("kernel.py") and k[2] == "__call__")
digest = hashlib.sha256(episode.arrays()["tip_rz"].tobytes()).hexdigest()[:16]
print(json.dumps({"wall": wall, "ticks": len(episode.ticks), "kernel": kernel, "sha": digest}))
"""

INLINE = {"JAX_CPU_ENABLE_ASYNC_DISPATCH": "false",
          "XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"}


def run(mode: str, scenario: str, seed: int) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in INLINE}
    if mode == "inline":
        env.update(INLINE)
    done = subprocess.run([sys.executable, "-c", CHILD, scenario, str(seed)], env=env,
                          capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="S-a")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--pairs", type=int, default=4)
    args = parser.parse_args()
    results: dict[str, list[dict]] = {"default": [], "inline": []}
    for _ in range(args.pairs):
        for mode in results:
            r = run(mode, args.scenario, args.seed)
            results[mode].append(r)
            print(f"{mode:8s} wall {r['wall']:.3f} s  kernel {r['kernel']:.3f} s  "
                  f"RTF {r['ticks'] * 0.01 / r['wall']:.1f}x  sha {r['sha']}", flush=True)
    shas = {r["sha"] for rs in results.values() for r in rs}
    assert len(shas) == 1, f"trajectories differ: {shas}"
    med = {m: (statistics.median(r["wall"] for r in rs), statistics.median(r["kernel"] for r in rs))
           for m, rs in results.items()}
    ticks = results["inline"][0]["ticks"]
    for mode, (wall, kernel) in med.items():
        print(f"median {mode:8s}: episode {wall:.3f} s (RTF {ticks * 0.01 / wall:.1f}x), "
              f"kernel calls {kernel:.3f} s ({kernel / ticks * 1e6:.0f} µs per tick)")
    print(f"default / inline: episode {med['default'][0] / med['inline'][0]:.2f}x, "
          f"kernel call {med['default'][1] / med['inline'][1]:.2f}x; trajectories identical")


if __name__ == "__main__":
    main()
