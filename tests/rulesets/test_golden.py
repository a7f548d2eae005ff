"""Golden tables: the reference and the float64 kernel reproduce the stored answers.

The tables come from benchmarks/make_golden.py (the reference interpreter over a
fixed, documented set of input cases); see its docstring to regenerate them.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from digfuzz import rulesets
from digfuzz.compiler import reference as ref
from digfuzz.dsl import load

GOLDEN = Path(rulesets.directory()) / "golden"
TOL = 1e-6


def read_table(name: str):
    with (GOLDEN / f"{name}.csv").open(encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


def by_case(table) -> dict[str, list[dict]]:
    cases: dict[str, list[dict]] = {}
    for row in table:
        cases.setdefault(row["case"], []).append(row)
    return cases


def expected(rs, row):
    outs = {v.name: float(row[f"out:{v.name}"]) for v in rs.outputs}
    status = [int(row[f"status:{v.name}"]) for v in rs.outputs]
    events = [bool(int(row[f"event:{e.name}"])) for e in rs.events]
    counters = [int(row[f"counter:{c.name}"]) for c in rs.counters]
    return outs, status, events, counters


def inputs(rs, row) -> dict[str, float]:
    return {v.name: float(row[f"in:{v.name}"]) for v in rs.inputs}


def test_every_shipped_ruleset_has_a_golden_table():
    assert rulesets.names(), "no shipped rulesets"
    missing = [n for n in rulesets.names() if not (GOLDEN / f"{n}.csv").is_file()]
    assert not missing, f"run benchmarks/make_golden.py for {missing}"


@pytest.mark.parametrize("name", rulesets.names())
def test_reference_reproduces_golden(name):
    rs = load(rulesets.path(name))
    for case, rows in by_case(read_table(name)).items():
        state = None
        for row in rows:
            state, outs, trace = ref.evaluate(rs, inputs(rs, row), state)
            want, status, events, counters = expected(rs, row)
            for n, v in want.items():
                assert outs[n] == pytest.approx(v, abs=TOL), (case, row["tick"], n)
            assert (trace["status"], trace["events"], trace["counters"]) == (status, events, counters), case


@pytest.mark.parametrize("name", rulesets.names())
def test_kernel_reproduces_golden(name):
    compiler = pytest.importorskip("digfuzz.compiler")
    rs = load(rulesets.path(name))
    k = compiler.compile_ruleset(rs, dtype="float64")
    cases = list(by_case(read_table(name)).items())
    # Every case is one batch row; shorter cases repeat their last tick and stop counting.
    n_ticks = max(len(rows) for _, rows in cases)
    state = k.init_state(len(cases))
    for t in range(n_ticks):
        current = [rows[min(t, len(rows) - 1)] for _, rows in cases]
        x = np.array([[float(r[f"in:{v.name}"]) for v in rs.inputs] for r in current])
        state, y, trace = k.step_traced(state, x)
        outs = k.named(y)
        for j, ((case, rows), row) in enumerate(zip(cases, current)):
            if t >= len(rows):
                continue
            want, status, events, counters = expected(rs, row)
            for n, v in want.items():
                got = float(np.asarray(outs[n])[j])
                assert math.isfinite(got) and abs(got - v) <= TOL, (case, t, n, got, v)
            assert np.asarray(trace.status)[j].tolist() == status, (case, t)
            assert [bool(e) for e in np.asarray(trace.events)[j].tolist()] == events, (case, t)
            assert [int(c) for c in np.asarray(trace.counters)[j].tolist()] == counters, (case, t)
