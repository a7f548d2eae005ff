"""The search method: hypothesis draws situations (an input row and a starting state, a
pair of rows along one input, or a tick sequence) and shrinks a failing one to a minimal
counterexample (hypothesis.find, seeded: the same seed finds the same example).

Inputs are drawn as `strategies.inputs` draws them, focused on the values where the atoms
of the property's premise (and of its counted rule, for `after`) hold. Counts are drawn
from 0 to one past the largest compared value, held values anywhere in their universe: a
superset of the reachable states. `no E while P` runs tick sequences from such a state.
"""

from __future__ import annotations

import random
import time
from dataclasses import dataclass

import numpy as np
from hypothesis import HealthCheck, Phase, find, settings
from hypothesis import strategies as st
from hypothesis.errors import NoSuchExample

from .checks import PREMISE_HOLDS, Check, Situation
from .probe import rule_index
from . import strategies as fz

DEFAULT_EXAMPLES = 300
BETWEEN = 8  # premise checks between the two rows of a monotone pair


@dataclass
class SearchResult:
    examples: int
    applicable: int
    worst_margin: float | None
    counterexample: dict | None  # the shrunk example, as the report prints it
    seconds: float
    seed: int

    @property
    def passed(self) -> bool:
        return self.counterexample is None


def _focus(check: Check) -> dict[str, list[float]]:
    rs = check.probe.ruleset
    exprs = [check.expect.premise] if check.expect.premise is not None else []
    if check.kind == "after":
        counter = next(c for c in rs.counters if c.name == check.expect.counter)
        exprs.append(rs.rules[rule_index(rs, counter.rule)].premise)
    if check.kind == "never":  # the rules raising the event
        exprs += [r.premise for r in rs.rules
                  if any(c.target == check.expect.target for c in r.conclusions)]
    return fz.focus_values(rs, exprs)


def _situation(check: Check, rows: list[dict], counts: dict, hold: dict) -> Situation:
    p = check.probe
    x = np.array([[r[n] for n in p.input_names] for r in rows], float)
    c = np.array([[counts[n] for n in p.counter_names]] * len(rows), np.int64).reshape(
        len(rows), len(p.counter_names))
    h = np.array([[hold[n] for n in p.output_names]] * len(rows), float).reshape(
        len(rows), len(p.output_names))
    return Situation(x, c, h)


def strategy(check: Check):
    rs = check.probe.ruleset
    focus = _focus(check)
    state = st.tuples(fz.counts(rs, check.limits), fz.held(rs))
    if check.kind == "monotone":
        var = next(v for v in fz.expand(rs).inputs if v.name == check.expect.wrt)
        ends = st.tuples(fz.value(var, focus.get(var.name)), fz.value(var, focus.get(var.name)))
        return st.tuples(fz.inputs(rs, focus), ends, state)
    if check.kind == "never":
        return st.tuples(fz.tick_sequences(rs, focus=focus), state)
    return st.tuples(fz.inputs(rs, focus), state)


class _Judge:
    """Evaluates one drawn example; remembers the worst margin among applicable ones."""

    def __init__(self, check: Check):
        self.check = check
        self.examples = 0
        self.applicable = 0
        self.worst: float | None = None

    def margin(self, example) -> tuple[bool, float]:
        c = self.check
        if c.kind == "monotone":
            row, (a, b), (counts, hold) = example
            a, b = min(a, b), max(a, b)
            name = c.expect.wrt
            ra, rb = {**row, name: a}, {**row, name: b}
            mids = [{**row, name: a + (b - a) * k / (BETWEEN + 1)} for k in range(1, BETWEEN + 1)]
            between = [_situation(c, [m], counts, hold) for m in mids] if a < b else []
            applies, margin = c.pairs(_situation(c, [ra], counts, hold),
                                      _situation(c, [rb], counts, hold), between)
            return bool(applies[0]), float(margin[0])
        if c.kind == "never":
            ticks, (counts, hold) = example
            s = _situation(c, ticks, counts, hold)
            state = c.probe.state(1, counts=s.counts[:1], hold=s.hold[:1])
            applies, worst = False, np.inf
            for t in range(len(ticks)):
                state, y = c.probe.step(s.x[t : t + 1], state)
                if c.reads.premise is None or y[0, c.reads.premise] >= PREMISE_HOLDS:
                    applies = True
                    worst = min(worst, c.threshold - y[0, c.reads.event])
                    if worst <= 0:
                        break
            return applies, float(worst)
        row, (counts, hold) = example
        s = _situation(c, [row], counts, hold)
        applies, margin = c.after(s) if c.kind == "after" else c.pointwise(s)
        return bool(applies[0]), float(margin[0])

    def __call__(self, example) -> bool:
        applies, margin = self.margin(example)
        self.examples += 1
        if not applies:
            return False
        self.applicable += 1
        if self.worst is None or margin < self.worst:
            self.worst = margin
        return bool(self.check.violated(np.array([True]), np.array([margin]))[0])


def describe(check: Check, example) -> dict:
    """A counterexample as the report prints it: rows in input order, the starting state."""
    names = check.probe.input_names
    out: dict = {}
    if check.kind == "never":
        ticks, (counts, hold) = example
        # consecutive equal rows as (row, how many ticks)
        runs: list = []
        for row in ticks:
            r = {n: row[n] for n in names}
            if runs and runs[-1][0] == r:
                runs[-1][1] += 1
            else:
                runs.append([r, 1])
        out["ticks"] = [{"inputs": r, "ticks": k} for r, k in runs]
    elif check.kind == "monotone":
        row, (a, b), (counts, hold) = example
        out["inputs"] = {n: row[n] for n in names}
        out["from"], out["to"] = min(a, b), max(a, b)
    else:
        row, (counts, hold) = example
        out["inputs"] = {n: row[n] for n in names}
    if counts:
        out["counts"] = dict(counts)
    held = {o.name: hold[o.name] for o in check.probe.ruleset.outputs if o.default == "hold"}
    if held:
        out["hold"] = held
    return out


def search(check: Check, examples: int = DEFAULT_EXAMPLES, seed: int = 0) -> SearchResult:
    t0 = time.perf_counter()
    judge = _Judge(check)
    options = settings(max_examples=examples, database=None, deadline=None,
                       suppress_health_check=list(HealthCheck),
                       phases=[Phase.generate, Phase.shrink])
    try:
        found = find(strategy(check), judge, settings=options, random=random.Random(seed))
    except NoSuchExample:
        found = None
    counterexample = None
    if found is not None:
        counterexample = describe(check, found)
        applies, margin = judge.margin(found)
        counterexample["margin"] = margin
        counterexample["value"] = _value(check, found)
    return SearchResult(judge.examples, judge.applicable, judge.worst, counterexample,
                        time.perf_counter() - t0, seed)


def _value(check: Check, example) -> float | None:
    """The output the claim is about at the counterexample (pointwise claims only)."""
    if check.kind in ("bound", "range", "slope"):
        row, (counts, hold) = example
        return float(check.values(_situation(check, [row], counts, hold))[0])
    return None
