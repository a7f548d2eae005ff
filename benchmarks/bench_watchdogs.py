"""The watchdogs' cost per control tick (``runtime.watchdogs.watchdog_step``) on one core, for
a batch of quiet digging rows and for rows on the way back whose pace is judged (``paced``,
the tip stepping nearer its target every tick), at N = 1 and 64 rows.

Run: .venv/bin/python benchmarks/bench_watchdogs.py [--rows 1 64] [--ticks 2000] [--repeat 7]

Each case steps the watchdogs ``--ticks`` times from a fresh state, ``--repeat`` times; the
best repeat, per tick. The loop's whole tick is about 1 ms (benchmarks/bench_row_tick.py).
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np

DT = 0.01  # s, the loop's control period
STEP = 1e-4  # m per tick the tip nears its target (1 cm/s): a progress step every 200 ticks


def per_tick(rows: int, paced: bool, ticks: int, repeat: int) -> float:
    """s per tick of watchdog_step for ``rows`` rows."""
    from digfuzz.runtime import cycle
    from digfuzz.runtime import watchdogs as wd
    from digfuzz.sim.config import LAB

    cfg = wd.WatchdogConfig.for_machine(LAB)
    quiet = dict(p_head=np.full((rows, 3), 1e6), p_rod=np.full((rows, 3), 0.3e6),
                 theta=np.tile(np.array(LAB.home), (rows, 1)), phase=np.full(rows, cycle.DIG),
                 swing_torque=np.full(rows, np.nan), cfg=cfg, target=np.full((rows, 3), 1.0),
                 paced=np.full(rows, paced), deadline=30.0)

    def run():
        state = wd.init_watchdogs(rows, cfg)
        for k in range(ticks):
            state = wd.watchdog_step(state, now=k * DT, point=np.full((rows, 3), STEP * k),
                                     **quiet)[0]

    return min(timeit.repeat(run, number=1, repeat=repeat)) / ticks


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, nargs="+", default=[1, 64])
    ap.add_argument("--ticks", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    print("| rows | digging (not paced) | way back (paced) |")
    print("|---|---|---|")
    for rows in args.rows:
        quiet, paced = (per_tick(rows, p, args.ticks, args.repeat) for p in (False, True))
        print(f"| {rows} | {quiet * 1e6:.0f} µs | {paced * 1e6:.0f} µs |")


if __name__ == "__main__":
    main()
