"""Campaign workers: the same digging campaign on 1 local worker and on 2, in one run, and
the speed-up; the rows must be equal.

Run: .venv/bin/python benchmarks/bench_campaign_workers.py [--seeds 2] [--workers 2] [--repeat 3]
     [--mode command|in-process]

The campaign is S-a..S-d on ``--seeds`` seeds (8 episodes at 2), with the local backend,
writing its Parquet file to a temporary folder; the persistent compilation cache is on and
warmed by a first uncounted run. ``--mode command`` (the default) times the whole
`digfuzz campaign --workers N` command in a fresh process, what a user waits for: imports,
the ruleset's compile (from the cache), the pool's start and the episodes.
``--mode in-process`` calls runner.run_experiment from this warm process: the 1-worker run
then starts from a process that has everything loaded, the 2-worker one pays its workers'
start. Prints each timing, the episodes' summed wall time, and the ratio of the 1-worker
time to the N-worker time (the best and the median of ``--repeat`` alternating pairs: on a
shared machine the best is the one least disturbed).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCENARIOS = ("S-a", "S-b", "S-c", "S-d")


def campaign(workers: int, seeds: int, folder: Path, mode: str):
    from digfuzz.experiments import results
    from digfuzz.experiments.backends import Local
    from digfuzz.experiments.runner import run_experiment
    from digfuzz.experiments.spec import Experiment

    path = folder / f"w{workers}-{time.monotonic_ns()}.parquet"
    start = time.perf_counter()
    if mode == "command":
        cmd = [sys.executable, "-c", "import sys; from digfuzz.cli import main; sys.exit(main())",
               "campaign", "--name", "bench", "--scenarios", *SCENARIOS, "--seeds", str(seeds),
               "--workers", str(workers), "--quiet", "--out", str(path)]
        subprocess.run(cmd, check=True, capture_output=True)
    else:
        exp = Experiment("bench", SCENARIOS, tuple(range(seeds)))
        run_experiment(exp, results.ResultsStore(path), Local(workers))
    seconds = time.perf_counter() - start
    table = results.read_table(path)
    keep = [c for c in table.column_names if c not in ("wall_seconds", "finished_at", "git_revision")]
    return seconds, sum(table.column("wall_seconds").to_pylist()), repr(table.select(keep).to_pylist())


def table_len(seeds: int) -> int:
    return len(SCENARIOS) * seeds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3, help="timed pairs (best and median reported)")
    ap.add_argument("--mode", choices=("command", "in-process"), default="command")
    args = ap.parse_args()

    from digfuzz.experiments.cache import enable_compile_cache
    from digfuzz.sim.__main__ import import_pybullet_quietly

    print(f"compile cache: {enable_compile_cache()}; mode {args.mode}")
    import_pybullet_quietly()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        campaign(1, 1, folder, "in-process")  # warm: the cache entries and this process's kernel
        times: dict[int, list[float]] = {1: [], args.workers: []}
        reference = None
        for _ in range(args.repeat):
            for workers in (1, args.workers):
                seconds, episodes, rows = campaign(workers, args.seeds, folder, args.mode)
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
