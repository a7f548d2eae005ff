"""`digfuzz test --differential`: the compiled kernel against the reference interpreter on
the user's own ruleset, as tests/compiler/test_kernel_vs_reference.py holds them to each
other: the float32 kernel within docs/semantics.md §5.3's bound of the float64 reference
evaluated on the same float32-rounded inputs, tick by tick along sequences, so counters and
held values are compared too.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..compiler import compile_ruleset
from ..compiler import reference as ref
from ..dsl import ast, expand
from ..dsl.check_coverage import axis_points

EPS32 = 2.0**-23


@dataclass
class DifferentialResult:
    rows: int
    mismatches: int
    worst: dict | None  # the row with the largest error relative to its bound
    seconds: float

    @property
    def passed(self) -> bool:
        return self.mismatches == 0


def _width(o: ast.OutputVar) -> float:
    return o.universe.hi - o.universe.lo


def float32_bound(rs: ast.RuleSet, out: ast.OutputVar, value: float, alphas, rule_ids) -> float:
    """|y32 - y| <= 16 ε w / min(1, α) + step(y) (semantics.md §5.3); Sugeno outputs take
    the largest |c0 - lo| + Σ|c_i| · max|x| for w, a safe over-estimate."""
    w = _width(out)
    if all(t.shape in ("constant", "linear", "singleton") for t in out.terms):
        big = max(abs(x) for v in rs.inputs for x in (v.universe.lo, v.universe.hi)) or 1.0
        w = max([w] + [abs(t.params[0] - out.universe.lo) + sum(abs(c) for c in t.params[1:]) * big
                       for t in out.terms])
    alpha = max([alphas[i] for i in rule_ids] + [0.0])
    step = float(np.spacing(np.float32(abs(value)))) if np.isfinite(value) else 0.0
    return 16 * EPS32 * w / min(1.0, max(alpha, 1e-6)) + step


def differential(ruleset: ast.RuleSet, sequences: int = 40, ticks: int = 25,
                 seed: int = 0) -> DifferentialResult:
    t0 = time.perf_counter()
    rs = expand(ruleset)
    kernel = compile_ruleset(ruleset)
    rng = np.random.default_rng(seed)
    names = kernel.input_names
    marks = [axis_points(v, v.terms) for v in rs.inputs]
    # a palette per sequence: rows from the marks and from the universes, held for a while
    x = np.empty((sequences, ticks, len(names)))
    for s in range(sequences):
        palette = np.empty((3, len(names)))
        for j, v in enumerate(rs.inputs):
            pick = rng.random(3) < 0.5
            palette[:, j] = np.where(pick, rng.choice(marks[j], 3),
                                     rng.uniform(v.universe.lo, v.universe.hi, 3))
        x[s] = palette[rng.integers(0, 3, ticks)]
    x = x.astype(np.float32).astype(np.float64)  # the same rounded inputs for both
    concluding = {o.name: [i for i, r in enumerate(rs.rules)
                           if any(c.target == o.name for c in r.conclusions)] for o in rs.outputs}
    plan = ref.prepare(ruleset)
    state = kernel.init_state(sequences)
    ref_states = [None] * sequences
    mismatches, worst, worst_ratio = 0, None, -1.0
    for t in range(ticks):
        state, y = kernel.step(state, x[:, t, :].astype(np.float32))
        y = np.asarray(y, np.float64)
        for s in range(sequences):
            row = dict(zip(names, x[s, t]))
            ref_states[s], out, trace = ref.evaluate(plan, row, ref_states[s])
            for o, var in enumerate(rs.outputs):
                bound = float32_bound(rs, var, out[var.name], trace["rules"], concluding[var.name])
                err = abs(y[s, o] - out[var.name])
                ratio = err / bound if bound > 0 else (0.0 if err == 0 else np.inf)
                if ratio > 1:
                    mismatches += 1
                if ratio > worst_ratio:
                    worst_ratio = ratio
                    worst = {"inputs": row, "tick": t, "output": var.name, "kernel": y[s, o],
                             "reference": out[var.name], "error": err, "bound": bound}
    return DifferentialResult(sequences * ticks, mismatches, worst, time.perf_counter() - t0)
