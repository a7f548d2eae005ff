"""Where a closed-loop row-tick goes in a batch on one core, and the real-time factor each
part alone would allow: S-a (the 100x goal's scenario) in batches, the simulator's step, the
controller tick, the ground truth and the rest, beside a bare ``stepSimulation`` of the same
world.

Run: .venv/bin/python benchmarks/bench_row_tick.py [--rows 8 32] [--first-seed 2000]
     [--one-core 0] [--passes 2]

One process, pinned to ``--one-core`` (sched_setaffinity before jax starts), jax's CPU dispatch
on the calling thread. Each batch of ``--rows`` S-a seeds runs once to compile its shape, then
``--passes`` times timed; every part is timed inside the loop by wrapping it (perf_counter
twice a call). A row-tick is one row's 10 ms control step; the real-time factor of a part is
10 ms over its µs per row-tick. "Bare Bullet" steps the S-a world's pybullet client with the
machine's motors as the env leaves them, at the fast mode's physics rate and, for scale, at
200 and 100 Hz (numSubSteps per 10 ms tick).
"""

from __future__ import annotations

import argparse
import os
import time

TICK_S = 0.01  # s, the loop's control period
PARTS = ("env.step", "controller", "info", "stack", "record")


def _timed(acc: dict, name: str, fn):
    def wrapped(*args, **kwargs):
        t = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            acc[name] += time.perf_counter() - t
    return wrapped


def row_tick_split(rows: int, first_seed: int, passes: int) -> dict[str, float]:
    """µs per row-tick of each part and in all, for S-a batches of ``rows`` seeds."""
    from digfuzz.experiments.batch import run_batch
    from digfuzz.experiments.campaign import init_worker, kernels_needed
    from digfuzz.runtime import loop
    from digfuzz.sim.env import ExcavatorEnv

    acc = dict.fromkeys(PARTS, 0.0)
    saved = ExcavatorEnv.step, ExcavatorEnv.info, loop.control_tick, loop.stack, loop._record
    ExcavatorEnv.step = _timed(acc, "env.step", ExcavatorEnv.step)
    ExcavatorEnv.info = _timed(acc, "info", ExcavatorEnv.info)
    loop.control_tick = _timed(acc, "controller", loop.control_tick)
    loop.stack = _timed(acc, "stack", loop.stack)
    loop._record = _timed(acc, "record", loop._record)
    try:
        init_worker(kernels_needed(["S-a"], None, load=False))
        seeds = list(range(first_seed, first_seed + rows))
        run_batch("S-a", seeds)  # the batch shape's compile, outside the timing
        acc.update(dict.fromkeys(PARTS, 0.0))
        wall = sim = 0.0
        for _ in range(passes):
            t = time.perf_counter()
            results = run_batch("S-a", seeds)
            wall += time.perf_counter() - t
            sim += sum(r.sim_seconds for r in results)
    finally:
        ExcavatorEnv.step, ExcavatorEnv.info, loop.control_tick, loop.stack, loop._record = saved
    row_ticks = sim / TICK_S
    out = {name: acc[name] / row_ticks * 1e6 for name in PARTS}
    out["rest"] = wall / row_ticks * 1e6 - sum(out.values())
    out["total"] = wall / row_ticks * 1e6
    return out


def bare_bullet(seed: int, rates=(None, 200, 100), ticks: int = 2000) -> list[tuple[int, float]]:
    """(physics Hz, µs of ``stepSimulation`` per 10 ms tick) in S-a's world after reset."""
    from digfuzz.sim.env import EnvConfig
    from digfuzz.sim.scenarios import make_env

    out = []
    for hz in rates:
        env = make_env("S-a", seed) if hz is None else make_env("S-a", seed, fast_physics_hz=hz)
        env.reset(seed=seed)
        step = env.client.stepSimulation
        t = time.perf_counter()
        for _ in range(ticks):
            step()
        out.append((hz or EnvConfig().fast_physics_hz, (time.perf_counter() - t) / ticks * 1e6))
        env.close()
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", type=int, nargs="+", default=[8, 32])
    p.add_argument("--first-seed", type=int, default=2000)
    p.add_argument("--one-core", type=int, default=0, help="the CPU this process runs on")
    p.add_argument("--passes", type=int, default=2)
    args = p.parse_args(argv)
    os.sched_setaffinity(0, {args.one_core})  # before jax sizes its thread pools
    import jax

    jax.config.update("jax_cpu_enable_async_dispatch", False)
    print(f"S-a, one core (CPU {args.one_core}), seeds from {args.first_seed}, "
          f"µs per row-tick (real-time factor it alone allows)")
    header = ["rows", "total", *PARTS, "rest"]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for rows in args.rows:
        split = row_tick_split(rows, args.first_seed, args.passes)
        cells = [f"{split[k]:.0f} ({TICK_S * 1e6 / split[k]:.0f}x)" if split[k] > 0
                 else f"{split[k]:.1f}" for k in ("total", *PARTS, "rest")]
        print(f"| {rows} | " + " | ".join(cells) + " |")
    print("\nbare stepSimulation of S-a's world, µs per 10 ms tick (real-time factor):")
    for hz, us in bare_bullet(args.first_seed):
        print(f"  {hz} Hz: {us:.1f} µs ({TICK_S * 1e6 / us:.0f}x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
