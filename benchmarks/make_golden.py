"""Write the golden tables: the reference interpreter's answers for every shipped ruleset.

    .venv/bin/python benchmarks/make_golden.py            # all shipped rulesets
    .venv/bin/python benchmarks/make_golden.py arm_digging

Writes ``src/digfuzz/rulesets/golden/<name>.csv``; ``tests/rulesets/test_golden.py``
asserts that both the reference and the float64 kernel reproduce it (1e-6). Rerun
it only after a deliberate change of a ruleset or of docs/semantics.md, and review
the diff of the table.

The input cases (fixed, documented, seeded):

* ``centre``, ``all_lo``, ``all_hi``: every input at its universe midpoint / ends;
* ``lo:<input>`` / ``hi:<input>``: one input at an end, the others at the centre;
* ``random:<k>``: 64 rows uniform in the universes (numpy ``default_rng(SEED)``);
* ``outside:<k>``: 8 rows up to half a universe outside it (clamping);
* ``fault``: the centre row with the first input NaN;
* ``walk:<k>``: 4 sequences of 12 ticks, a seeded random walk, state carried (counters,
  hold); every other case is a single tick from the initial state.

Columns: ``case, tick``, then ``in:<input>``, ``out:<output>``, ``status:<output>``,
``event:<event>`` (0/1), ``counter:<counter>``; numbers written with ``repr``.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from digfuzz import rulesets
from digfuzz.compiler import reference as ref
from digfuzz.dsl import load

SEED = 20261214
GOLDEN = Path(rulesets.directory()) / "golden"


def cases(rs) -> list[tuple[str, list[dict[str, float]]]]:
    """(case name, ticks) in a fixed order; each tick is one input row."""
    lo = {v.name: v.universe.lo for v in rs.inputs}
    hi = {v.name: v.universe.hi for v in rs.inputs}
    mid = {n: (lo[n] + hi[n]) / 2 for n in lo}
    out = [("centre", [dict(mid)]), ("all_lo", [dict(lo)]), ("all_hi", [dict(hi)])]
    for n in lo:
        out.append((f"lo:{n}", [{**mid, n: lo[n]}]))
        out.append((f"hi:{n}", [{**mid, n: hi[n]}]))
    rng = np.random.default_rng(SEED)
    for k in range(64):
        out.append((f"random:{k}", [{n: float(rng.uniform(lo[n], hi[n])) for n in lo}]))
    for k in range(8):
        row = {}
        for n in lo:
            w = hi[n] - lo[n]
            side = rng.integers(0, 2)
            row[n] = float(lo[n] - rng.uniform(0, w / 2) if side else hi[n] + rng.uniform(0, w / 2))
        out.append((f"outside:{k}", [row]))
    first = rs.inputs[0].name
    out.append(("fault", [{**mid, first: float("nan")}]))
    for k in range(4):
        row, ticks = {n: float(rng.uniform(lo[n], hi[n])) for n in lo}, []
        for _ in range(12):
            for n in lo:
                step = rng.normal(0, 0.2 * (hi[n] - lo[n]))
                row[n] = float(min(max(row[n] + step, lo[n]), hi[n]))
            ticks.append(dict(row))
        out.append((f"walk:{k}", ticks))
    return out


def header(rs) -> list[str]:
    return (["case", "tick"] + [f"in:{v.name}" for v in rs.inputs]
            + [f"out:{v.name}" for v in rs.outputs] + [f"status:{v.name}" for v in rs.outputs]
            + [f"event:{e.name}" for e in rs.events] + [f"counter:{c.name}" for c in rs.counters])


def table(rs) -> list[list]:
    rows = []
    for name, ticks in cases(rs):
        state = None
        for t, row in enumerate(ticks):
            state, outputs, trace = ref.evaluate(rs, row, state)
            rows.append([name, t] + [repr(row[v.name]) for v in rs.inputs]
                        + [repr(outputs[v.name]) for v in rs.outputs] + list(trace["status"])
                        + [int(e) for e in trace["events"]] + list(trace["counters"]))
    return rows


def write(name: str) -> Path:
    rs = load(rulesets.path(name))
    target = GOLDEN / f"{name}.csv"
    with target.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header(rs))
        w.writerows(table(rs))
    return target


def main(argv: list[str]) -> int:
    for name in argv or rulesets.names():
        print(write(name))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
