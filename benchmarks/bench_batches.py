"""Campaign throughput: episodes one after another against batches of episodes (the
jittered copies of one scenario stepped together: experiments.batch), in one run.

Run: .venv/bin/python benchmarks/bench_batches.py [--seeds 250] [--first-seed 2000]
     [--workers 2] [--rows 8] [--against-rows 32] [--compare-seeds 16] [--one-core-seeds 32]
     [--one-core CPU] [--skip-1000] [--quick]

1. "one core": S-a on ``--one-core-seeds`` seeds in this process pinned to one CPU, one
   after another, in batches of ``--against-rows`` and of ``--rows``, alternating twice;
   simulated seconds per wall second of each, the results checked identical.
2. "campaign": ``digfuzz campaign`` (a fresh process, as a user runs it) on S-a..S-d x
   ``--compare-seeds`` seeds with ``--workers``, ``--batch-rows 1`` (one episode per job, the
   path before batches) against ``--batch-rows ROWS``; the result files' rows checked equal.
3. "1000 episodes": ``digfuzz campaign`` on S-a..S-d x ``--seeds`` seeds with ``--workers``,
   ``--batch-rows`` of ``--against-rows`` then of ``--rows``: each command's wall time
   (workers' start and compile included), the rows checked equal, the pass counts read from
   the results file.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from digfuzz.experiments.batch import BATCH_ROWS

DIGGING = ("S-a", "S-b", "S-c", "S-d")
IGNORED = ("wall_seconds", "finished_at", "git_revision")  # machine, clock and checkout


def one_core(seeds, rows: int, against: int) -> tuple[float, float, float]:
    """(simulated s per wall s alone, in batches of ``against``, of ``rows``) for S-a in this
    process, alternating twice."""
    from digfuzz.experiments.batch import batches, run_batch
    from digfuzz.experiments.campaign import init_worker, kernels_needed, run_episode

    init_worker(kernels_needed(["S-a"], None, load=False))
    for n in (against, rows):
        run_batch("S-a", seeds[:n])  # the batch shape's compile, outside the timing
    alone_t = other_t = batch_t = 0.0
    for _ in range(2):
        t = time.perf_counter()
        alone = [run_episode("S-a", s) for s in seeds]
        alone_t += time.perf_counter() - t
        t = time.perf_counter()
        other = [r for chunk in batches(seeds, against) for r in run_batch("S-a", chunk)]
        other_t += time.perf_counter() - t
        t = time.perf_counter()
        batched = [r for chunk in batches(seeds, rows) for r in run_batch("S-a", chunk)]
        batch_t += time.perf_counter() - t
        assert batched == alone and other == alone, "a batched S-a episode differs from its run alone"
    sim = 2 * sum(r.sim_seconds for r in alone)
    return sim / alone_t, sim / other_t, sim / batch_t


def campaign(out: Path, seeds, workers: int, rows: int) -> float:
    """Seconds the ``digfuzz campaign`` command took on the digging scenarios."""
    cmd = [sys.executable, "-m", "digfuzz", "campaign", "--scenarios", *DIGGING,
           "--seeds", str(len(seeds)), "--first-seed", str(seeds[0]), "--workers", str(workers),
           "--batch-rows", str(rows), "--quiet", "--out", str(out)]
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def rows_of(path: Path) -> list[dict]:
    from digfuzz.experiments.results import read_results

    return [{k: v for k, v in vars(r).items() if k not in IGNORED} for r in read_results(path)]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=250)
    p.add_argument("--first-seed", type=int, default=2000)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--rows", type=int, default=BATCH_ROWS)
    p.add_argument("--against-rows", type=int, default=32, help="the batch size to compare with")
    p.add_argument("--compare-seeds", type=int, default=16)
    p.add_argument("--one-core-seeds", type=int, default=32)  # a full batch of each size
    p.add_argument("--one-core", type=int, default=0, metavar="CPU")
    p.add_argument("--skip-1000", action="store_true")
    p.add_argument("--quick", action="store_true", help="smoke run: few seeds")
    args = p.parse_args(argv)
    if args.quick:
        args.seeds, args.compare_seeds, args.one_core_seeds, args.rows, args.against_rows = 4, 2, 4, 4, 2
    os.environ.setdefault("JAX_CPU_ENABLE_ASYNC_DISPATCH", "false")  # as the campaign's workers
    first = args.first_seed
    print(f"load average at start: {os.getloadavg()[0]:.1f}", flush=True)

    pinned = hasattr(os, "sched_setaffinity")
    if pinned:
        saved = os.sched_getaffinity(0)
        os.sched_setaffinity(0, {args.one_core})
    seeds = list(range(first, first + args.one_core_seeds))
    alone, other, batched = one_core(seeds, args.rows, args.against_rows)
    print(f"one core, S-a x {len(seeds)} seeds: real-time factor one after another {alone:.1f}x, "
          f"in batches of {args.against_rows} {other:.1f}x, of {args.rows} {batched:.1f}x; "
          f"results identical", flush=True)
    if pinned:
        os.sched_setaffinity(0, saved)

    with tempfile.TemporaryDirectory() as tmp:
        seeds = list(range(first, first + args.compare_seeds))
        one, batch = Path(tmp) / "one.parquet", Path(tmp) / "batch.parquet"
        ta = campaign(one, seeds, args.workers, 1)
        tb = campaign(batch, seeds, args.workers, args.rows)
        same = rows_of(one) == rows_of(batch)
        print(f"campaign command, {4 * len(seeds)} digging episodes on {args.workers} workers: "
              f"--batch-rows 1 {ta:.1f} s, --batch-rows {args.rows} {tb:.1f} s, ratio "
              f"{ta / tb:.2f}; rows {'identical' if same else 'DIFFER'}", flush=True)
        if not args.skip_1000:
            seeds = list(range(first, first + args.seeds))
            runs = {}
            for rows in (args.against_rows, args.rows):
                path = Path(tmp) / f"big{rows}.parquet"
                runs[rows] = (campaign(path, seeds, args.workers, rows), rows_of(path))
            (t_other, other), (t, rows) = runs[args.against_rows], runs[args.rows]
            counts = {n: sum(r["ok"] for r in rows if r["scenario"] == n) for n in DIGGING}
            print(f"{len(rows)} digging episodes (seeds {first}-{first + args.seeds - 1}), "
                  f"digfuzz campaign --workers {args.workers}: --batch-rows {args.against_rows} "
                  f"{t_other:.0f} s, --batch-rows {args.rows} {t:.0f} s wall, ratio {t_other / t:.2f}; "
                  f"rows {'identical' if other == rows else 'DIFFER'}; passed "
                  + ", ".join(f"{n} {c}/{args.seeds}" for n, c in counts.items()), flush=True)
    print(f"load average at end: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
