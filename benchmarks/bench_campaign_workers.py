"""Campaign workers: the same digging campaign on 1 local worker (this process) and on 2
(spawned worker processes), in one run, and the speed-up; the rows must be equal.

Run: .venv/bin/python benchmarks/bench_campaign_workers.py [--seeds 2] [--workers 2] [--repeat 3]

The campaign is S-a..S-d on ``--seeds`` seeds (8 episodes at 2), through
digfuzz.experiments.runner.run_experiment with the local backend, writing its Parquet file
to a temporary folder. The persistent compilation cache is on and warmed by a first
uncounted run, so each timing is what a rerun of `digfuzz campaign` costs: the pool's start
(spawn, imports, the cached kernel read) and the episodes. Prints each timing, the
episodes' summed wall time, and the ratio of the 1-worker time to the N-worker time (the
best and the median of ``--repeat`` alternating pairs: on a shared machine the best is the
one least disturbed).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

SCENARIOS = ("S-a", "S-b", "S-c", "S-d")


def campaign(workers: int, seeds: int, folder: Path):
    from digfuzz.experiments import results
    from digfuzz.experiments.backends import Local
    from digfuzz.experiments.runner import run_experiment
    from digfuzz.experiments.spec import Experiment

    exp = Experiment("bench", SCENARIOS, tuple(range(seeds)))
    path = folder / f"w{workers}-{time.monotonic_ns()}.parquet"
    start = time.perf_counter()
    run_experiment(exp, results.ResultsStore(path), Local(workers))
    seconds = time.perf_counter() - start
    table = results.read_table(path)
    keep = [c for c in table.column_names if c not in ("wall_seconds", "finished_at")]
    return seconds, sum(table.column("wall_seconds").to_pylist()), repr(table.select(keep).to_pylist())


def table_len(seeds: int) -> int:
    return len(SCENARIOS) * seeds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3, help="timed pairs (best and median reported)")
    args = ap.parse_args()

    from digfuzz.experiments.cache import enable_compile_cache
    from digfuzz.sim.__main__ import import_pybullet_quietly

    print(f"compile cache: {enable_compile_cache()}")
    import_pybullet_quietly()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        campaign(1, 1, folder)  # warm: the cache entries and this process's kernel
        times: dict[int, list[float]] = {1: [], args.workers: []}
        reference = None
        for _ in range(args.repeat):
            for workers in (1, args.workers):
                seconds, episodes, rows = campaign(workers, args.seeds, folder)
                reference = reference or rows
                assert rows == reference, "rows differ between worker counts"
                times[workers].append(seconds)
                print(f"{workers} worker(s): {seconds:.1f} s for {table_len(args.seeds)} episodes "
                      f"(episodes' own wall time {episodes:.1f} s)")
    for label, pick in (("best", min), ("median", statistics.median)):
        one, many = pick(times[1]), pick(times[args.workers])
        print(f"speed-up {args.workers} workers vs 1 ({label} of {args.repeat}): {one / many:.2f}x "
              f"({one:.1f} s -> {many:.1f} s)")


if __name__ == "__main__":
    main()
