"""Properties -> checks: what a property claims, as margins computed on the probe.

Every check maps a batch of *situations* to (applies, margin): `applies` where the premise
holds (degree >= 0.5; no premise: everywhere), `margin` how far the claim is from failing
(in the claim's unit: universe units of the output, ticks, ...). A situation violates the
property where it applies and the margin is < 0 (or <= 0 for a strict claim: `<`, `>`, and
an event's level reaching its threshold). The sweep and the search share these functions,
so the two methods judge alike.

A situation is an input row plus the state the tick starts from: the counts of the
counters (premises read them) and the held values of `default hold` outputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..dsl import ast
from .probe import Probe, Reads, counter_limits, dependencies, rule_index

PREMISE_HOLDS = 0.5
# Monotone claims allow this much of the output's width against float32 rounding.
MONOTONE_TOLERANCE = 1e-4


@dataclass
class Situation:
    """Rows of inputs and the starting state's counts and held values."""

    x: np.ndarray  # (N, n_inputs)
    counts: np.ndarray  # (N, n_counters) int
    hold: np.ndarray  # (N, n_outputs)


class Check:
    """One property, ready to evaluate on a Probe."""

    def __init__(self, probe: Probe, index: int):
        rs = probe.ruleset
        self.probe = probe
        self.index = index
        self.expect: ast.Expect = rs.expects[index]
        self.reads: Reads = probe.plan.reads[index]
        e = self.expect
        self.kind = e.kind
        self.inputs, self.counters = dependencies(rs, e)
        self.limits = counter_limits(rs)
        self.strict = (e.op in ("<", ">")) or e.kind == "never"
        outs = {o.name: o for o in rs.outputs}
        self.output = outs.get(e.target)
        self.column = probe.output_names.index(e.target) if self.output else None
        self.wrt = probe.input_names.index(e.wrt) if e.wrt else None
        if e.kind in ("never", "after"):
            self.threshold = next(v.threshold for v in rs.events if v.name == e.target)
        if e.kind == "after":
            counter = next(c for c in rs.counters if c.name == e.counter)
            self.counter_col = probe.counter_names.index(counter.name)
            self.rule_threshold = counter.threshold
            self.rule_label = rs.rules[rule_index(rs, counter.rule)].label
        if e.kind == "monotone":
            width = self.output.universe.hi - self.output.universe.lo
            self.tolerance = MONOTONE_TOLERANCE * width

    @property
    def name(self) -> str:
        return self.expect.label

    # --- evaluation ---------------------------------------------------------------------

    def _state(self, s: Situation, **extra) -> dict:
        return self.probe.state(len(s.x), counts=s.counts, hold=s.hold, **extra)

    def _premise(self, y: np.ndarray) -> np.ndarray:
        if self.reads.premise is None:
            return np.ones(y.shape[0], bool)
        return y[:, self.reads.premise] >= PREMISE_HOLDS

    def pointwise(self, s: Situation) -> tuple[np.ndarray, np.ndarray]:
        """(applies, margin) for bound, range, never and slope claims."""
        e = self.expect
        _, y = self.probe.step(s.x, self._state(s))
        applies = self._premise(y)
        if e.kind == "bound":
            v = y[:, self.column]
            margin = (e.value - v) if e.op in ("<", "<=") else (v - e.value)
        elif e.kind == "range":
            v = y[:, self.column]
            margin = np.minimum(v - e.range.lo, e.range.hi - v)
        elif e.kind == "never":
            margin = self.threshold - y[:, self.reads.event]
        elif e.kind == "slope":
            d = self.probe.derivative(s.x, self._state(s), self.wrt)[:, self.column]
            margin = np.where(np.isfinite(d), e.value - np.abs(d), -np.inf)
        else:
            raise ValueError(f"{e.kind} is not a pointwise claim")
        return applies, margin

    def values(self, s: Situation) -> np.ndarray:
        """The output the claim is about, per row (for reports)."""
        _, y = self.probe.step(s.x, self._state(s))
        return y[:, self.column] if self.column is not None else y[:, self.reads.event]

    def pairs(self, a: Situation, b: Situation, between: list[Situation] = ()):
        """(applies, margin) of a monotone claim on pairs a -> b, a's `wrt` below b's,
        otherwise equal; the premise must hold at a, b and every situation `between`."""
        _, ya = self.probe.step(a.x, self._state(a))
        _, yb = self.probe.step(b.x, self._state(b))
        applies = self._premise(ya) & self._premise(yb) & (a.x[:, self.wrt] < b.x[:, self.wrt])
        for m in between:
            _, ym = self.probe.step(m.x, self._state(m))
            applies &= self._premise(ym)
        da = ya[:, self.column]
        db = yb[:, self.column]
        rise = db - da
        margin = (rise if self.expect.direction == "increasing" else -rise) + self.tolerance
        return applies, margin

    def along(self, s: Situation, line: int):
        """(applies, margin) of a monotone claim on neighbours along lines of `line`
        consecutive rows (the sweep's last axis): row i against row i + 1 of its line."""
        _, y = self.probe.step(s.x, self._state(s))
        holds = self._premise(y)
        v = y[:, self.column]
        n = len(v)
        last = (np.arange(n) % line) == line - 1
        nxt = np.minimum(np.arange(n) + 1, n - 1)
        rise = v[nxt] - v
        margin = (rise if self.expect.direction == "increasing" else -rise) + self.tolerance
        applies = holds & holds[nxt] & ~last
        return applies, margin

    def after(self, s: Situation, max_ticks: int | None = None):
        """(applies, margin) of an `after N C within M ticks: E` claim from the tick in which
        C's count has just reached N (count N, disarmed, no gap time passed), the inputs held:
        applies where C's rule fires at or above C's threshold in the first tick; the margin
        is the ticks to spare (M - the tick E is raised in), -1 where E is not raised while
        the rule keeps firing for M ticks. A row whose rule stops firing first is let off."""
        e = self.expect
        n = len(s.x)
        counts = s.counts.copy()
        counts[:, self.counter_col] = e.count
        prev = np.zeros((n, len(self.probe.counter_names)))
        prev[:, self.counter_col] = 1.0
        since = np.full((n, len(self.probe.counter_names)), np.iinfo(np.int32).max, np.int64)
        since[:, self.counter_col] = 0
        state = self.probe.state(n, counts=counts, hold=s.hold, prev=prev, since=since)
        applies = np.zeros(n, bool)
        raised_at = np.full(n, -1)
        live = np.ones(n, bool)  # the rule has kept firing and E is not raised yet
        ticks = e.ticks if max_ticks is None else min(e.ticks, max_ticks)
        for t in range(1, ticks + 1):
            state, y = self.probe.step(s.x, state)
            firing = y[:, self.reads.rule] >= self.rule_threshold
            if t == 1:
                applies = firing.copy()
                live &= applies
            raised = y[:, self.reads.event] >= self.threshold
            raised_at[live & raised] = t
            live &= ~raised & firing
            if not live.any():
                break
        margin = np.where(raised_at > 0, e.ticks - raised_at, -1).astype(float)
        margin[~live & (raised_at < 0)] = 0.0  # the rule stopped firing: let off
        margin[live] = -1.0 if ticks == e.ticks else 0.0
        return applies, margin

    def violated(self, applies, margin) -> np.ndarray:
        bad = margin <= 0 if self.strict else margin < 0
        return applies & bad


def checks_of(probe: Probe) -> list[Check]:
    return [Check(probe, k) for k in range(len(probe.ruleset.expects))]
