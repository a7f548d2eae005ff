"""The reference interpreter: a deliberately plain evaluator of a ruleset's AST.

It implements docs/semantics.md one row at a time with Python floats, loops and
``math``, and shares no numeric code with the JAX kernel; differential tests hold
the two to each other (float64 within 1e-9). Mamdani outputs are integrated
exactly when the output set is piecewise linear (every breakpoint collected
explicitly), otherwise on the documented midpoint grid (``reference_defuzz``).

    state, outputs, trace = evaluate(ruleset, {"depth": 0.3, ...})

``state`` is ``{"counts": [...], "prev": [...], "since": [...], "hold": [...]}`` (counter
counts, the counted rules' strengths last tick, or at least T while disarmed (§6), ticks
since each counter last counted (None: no gap running), previous output values).
``trace`` has ``"rules"`` (α in ``ruleset.rules`` order), ``"facts"``, ``"events"``,
``"counters"`` (declaration order) and ``"status"`` (per output: 1 no_rule_fired,
2 sensor_fault, 4 clamped).
"""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ..dsl import ast, vocabulary
from ..dsl.check_numbers import SMALLEST_NORMAL
from ..dsl.expand import expand
from . import reference_defuzz as rd
from . import reference_math as rm
from .formula_keys import with_formula_keys
from .reference_formula import evaluate_formula
from .status import CLAMPED, NO_RULE_FIRED, SENSOR_FAULT

EXACT_AGGREGATIONS = vocabulary.EXACT_AGGREGATIONS


@dataclass(frozen=True)
class OutputPlan:
    var: ast.OutputVar
    sugeno: bool
    defuzzifier: str
    exact: bool  # Mamdani and piecewise linear: integrate in closed form
    terms: dict[str, ast.Term]


@dataclass(frozen=True)
class Plan:
    """What evaluation needs, worked out once per ruleset."""

    ruleset: ast.RuleSet  # expanded
    ops: dict[str, str | int]
    input_terms: dict[str, dict[str, ast.Term]]
    outputs: tuple[OutputPlan, ...]
    order: tuple[int, ...]  # rule indices in evaluation (topological) order
    rule_index: dict[int | str, int]  # rule number / name -> index
    # the blocks whose activation method is not general, with their rules' indices
    activations: tuple[tuple[ast.Activation, tuple[int, ...]], ...] = ()


def _operators(rs: ast.RuleSet) -> dict[str, str | int]:
    ops = vocabulary.operator_defaults()
    ops.update({s.key: s.value for s in rs.operators})
    return ops


def _output_plan(var: ast.OutputVar, ops: Mapping[str, str | int]) -> OutputPlan:
    sugeno = bool(var.terms) and vocabulary.output_kind(t.shape for t in var.terms) == "sugeno"
    how = vocabulary.chosen_defuzzifier(var.defuzzifier, ops["defuzzifier"], sugeno)
    exact = (not sugeno and all(t.shape in rm.PIECEWISE_LINEAR for t in var.terms)
             and ops["implication"] in vocabulary.EXACT_IMPLICATIONS
             and ops["aggregation"] in EXACT_AGGREGATIONS and var.grid is None)
    return OutputPlan(var, sugeno, how, exact, {t.name: t for t in var.terms})


def topological_order(rules: Sequence[ast.Rule], facts: set[str]) -> tuple[int, ...]:
    """Rules concluding a fact before rules reading it; ties keep source order (Kahn,
    always taking the lowest ready index)."""
    concluders: dict[str, set[int]] = {}
    for i, r in enumerate(rules):
        for c in r.conclusions:
            if c.target in facts:
                concluders.setdefault(c.target, set()).add(i)
    needs = [set().union(*(concluders.get(f, set()) for f in ast.facts_read(r.premise))) - {i}
             for i, r in enumerate(rules)]
    done: list[int] = []
    left = set(range(len(rules)))
    while left:
        ready = [i for i in sorted(left) if not (needs[i] & left)]
        if not ready:
            raise ValueError("the fact dependencies of the rules form a cycle")
        done.append(ready[0])
        left.remove(ready[0])
    return tuple(done)


@functools.lru_cache(maxsize=256)
def prepare(ruleset: ast.RuleSet) -> Plan:
    rs = with_formula_keys(expand(ruleset))
    ops = _operators(rs)
    rules = rs.rules
    index: dict[int | str, int] = {}
    for i, r in enumerate(rules):
        if r.number is not None:
            index[r.number] = i
        if r.name:
            index[r.name] = i
    return Plan(
        ruleset=rs, ops=ops,
        input_terms={v.name: {t.name: t for t in v.terms} for v in rs.inputs},
        outputs=tuple(_output_plan(v, ops) for v in rs.outputs),
        order=topological_order(rules, {f.name for f in rs.facts}),
        rule_index=index,
        activations=_activations(rs.blocks),
    )


def _activations(blocks: Sequence[ast.Block]) -> tuple[tuple[ast.Activation, tuple[int, ...]], ...]:
    found, first = [], 0
    for b in blocks:
        if b.activation is not None and b.activation.method != vocabulary.ACTIVATIONS[0]:
            found.append((b.activation, tuple(range(first, first + len(b.rules)))))
        first += len(b.rules)
    return tuple(found)


def _setting(a: ast.Activation, key: str):
    value = getattr(a, key)
    return vocabulary.ACTIVATION_DEFAULTS[key] if value is None else value


def _triggered(a: ast.Activation, degrees: dict[int, float]) -> dict[int, float]:
    """§4.1: rule index -> the strength it concludes with, for the triggered rules of one
    block (degrees: index -> strength, in rule order)."""
    positive = [i for i, d in degrees.items() if d > 0.0]
    if a.method == "proportional":
        total = math.fsum(degrees[i] for i in positive)
        return {i: degrees[i] / total for i in positive}
    if a.method == "threshold":
        value = float(_setting(a, "value"))
        return {i: d for i, d in degrees.items()
                if _compare_float(d, _setting(a, "comparison"), value)}
    count = int(_setting(a, "count"))
    if a.method in ("first", "last"):
        above = float(_setting(a, "above"))
        order = positive if a.method == "first" else positive[::-1]
        return {i: degrees[i] for i in [i for i in order if degrees[i] >= above][:count]}
    sign = -1.0 if a.method == "highest" else 1.0
    ranked = sorted(positive, key=lambda i: (sign * degrees[i], i))
    return {i: degrees[i] for i in ranked[:count]}


def _compare_float(d: float, op: str, v: float) -> bool:
    return {"<": d < v, "<=": d <= v, "==": d == v, "!=": d != v, ">=": d >= v, ">": d > v}[op]


def activate(plan: Plan, alphas: Sequence[float]) -> tuple[list[float], list[bool]]:
    """(strengths, triggered) after every block's activation method: a general block
    triggers all its rules with their own strengths; a rule not triggered concludes nothing."""
    alphas, triggered = list(alphas), [True] * len(alphas)
    for a, ids in plan.activations:
        chosen = _triggered(a, {i: alphas[i] for i in ids})
        for i in ids:
            triggered[i] = i in chosen
            alphas[i] = chosen.get(i, 0.0)
    return alphas, triggered


def initial_state(ruleset: ast.RuleSet | Plan) -> dict[str, list[float]]:
    plan = ruleset if isinstance(ruleset, Plan) else prepare(ruleset)
    rs = plan.ruleset
    return {
        "counts": [0] * len(rs.counters),
        "prev": [0.0] * len(rs.counters),
        "since": [None] * len(rs.counters),
        "hold": [(v.universe.lo + v.universe.hi) / 2.0 for v in rs.outputs],
    }


# --- one tick -----------------------------------------------------------------------------------


class _Tick:
    """The degrees known so far in one row's tick."""

    def __init__(self, plan: Plan, x: dict[str, float], counts: Sequence[int]):
        self.plan = plan
        self.x = x
        self.tnorm = rm.T_NORMS[plan.ops["and"]]
        self.snorm = rm.S_NORMS[plan.ops["or"]]
        self.facts: dict[str, float] = {}
        self.counts = {c.name: counts[k] for k, c in enumerate(plan.ruleset.counters)}

    def degree(self, e: ast.Expr) -> float:
        if isinstance(e, ast.Is):
            if e.term is None:
                mu = 1.0
            else:
                t = self.plan.input_terms[e.var][e.term]
                mu = rm.membership(t.shape, t.params, self.x[e.var])
            return rm.apply_hedges(e.hedges, mu)
        if isinstance(e, ast.FactRef):
            return self.facts.get(e.name, 0.0)
        if isinstance(e, ast.CounterCmp):
            return 1.0 if _compare(self.counts[e.counter], e.op, e.value) else 0.0
        if isinstance(e, ast.Not):
            return 1.0 - self.degree(e.operand)
        if isinstance(e, ast.And):
            return rm.fold(self.tnorm, [self.degree(o) for o in e.operands], 1.0)
        if isinstance(e, ast.Or):
            return rm.fold(self.snorm, [self.degree(o) for o in e.operands], 0.0)
        raise TypeError(f"not an expression: {e!r}")


def _compare(c: int, op: str, k: int) -> bool:
    return {">=": c >= k, ">": c > k, "<=": c <= k, "<": c < k, "==": c == k}[op]


def _clamp_inputs(rs: ast.RuleSet, row: Mapping[str, float]) -> tuple[dict[str, float], bool, bool]:
    """(clamped values, faulted, any clamped)."""
    raw = {v.name: float(row[v.name]) for v in rs.inputs}
    if not all(math.isfinite(v) for v in raw.values()):
        return raw, True, False
    x, clamped = {}, False
    for v in rs.inputs:
        u = 0.0 if abs(raw[v.name]) < SMALLEST_NORMAL else raw[v.name]  # §1.2: read as 0
        c = min(max(u, v.universe.lo), v.universe.hi)
        clamped |= c != u
        x[v.name] = c
    return x, False, clamped


def _run_rules(plan: Plan, tick: _Tick) -> list[float]:
    rules = plan.ruleset.rules
    agg = rm.S_NORMS[plan.ops["aggregation"]]
    alphas = [0.0] * len(rules)
    concluded: dict[str, list[tuple[int, float]]] = {}
    facts = {f.name for f in plan.ruleset.facts}
    for i in plan.order:
        r = rules[i]
        w = 1.0 if r.weight is None else r.weight
        alphas[i] = w * tick.degree(r.premise)
        for c in r.conclusions:
            if c.target in facts:
                concluded.setdefault(c.target, []).append((i, alphas[i]))
                # A fact is final once all its rules ran; fold in rule (source) order.
                tick.facts[c.target] = rm.fold(agg, [a for _, a in sorted(concluded[c.target])], 0.0)
    return alphas


def _hits(plan: Plan, alphas: Sequence[float], triggered: Sequence[bool], output: str):
    """(degree, term name) of every conclusion on `output` of a triggered rule, in rule order:
    its hedges applied to its rule's strength."""
    return [(rm.apply_hedges(c.hedges, alphas[i]), c.term)
            for i, r in enumerate(plan.ruleset.rules) if triggered[i]
            for c in r.conclusions if c.target == output]


def _output_value(plan: Plan, op: OutputPlan, alphas: Sequence[float], triggered: Sequence[bool],
                  x: Mapping[str, float]):
    lo, hi = op.var.universe.lo, op.var.universe.hi
    hits = _hits(plan, alphas, triggered, op.var.name)
    if op.sugeno:
        # §5.2: rules sharing a Sugeno term add up unless the ruleset writes an aggregation.
        written = [str(s.value) for s in plan.ruleset.operators if s.key == "aggregation"]
        agg = rm.S_NORMS[written[0] if written else vocabulary.SUGENO_AGGREGATION]
        weights, values = [], []
        for t in op.var.terms:
            weights.append(rm.fold(agg, [a for a, term in hits if term == t.name], 0.0))
            values.append(_sugeno_z(t, plan.ruleset.inputs, x))
        return rd.sugeno_value(weights, values, op.defuzzifier, lo, hi)
    conclusions = [(a, op.terms[term].shape, op.terms[term].params) for a, term in hits]
    if op.defuzzifier == vocabulary.TSUKAMOTO:
        return rd.tsukamoto_value(conclusions)
    impl, agg_name = str(plan.ops["implication"]), str(plan.ops["aggregation"])
    if op.exact:
        segs = rd.exact_segments(conclusions, lo, hi, impl, agg_name)
        return rd.defuzz_segments(segs, op.defuzzifier)
    size = int(op.var.grid or plan.ops["resolution"])
    ys, mus = rd.grid_values(conclusions, lo, hi, size, impl, agg_name)
    return rd.defuzz_grid(ys, mus, lo, hi, op.defuzzifier)


def _sugeno_z(t: ast.Term, inputs: Sequence[ast.InputVar], x: Mapping[str, float]) -> float:
    if t.shape == "function":
        return evaluate_formula(str(t.formula), x)
    if t.shape == "linear":
        return t.params[0] + math.fsum(c * x[v.name] for c, v in zip(t.params[1:], inputs))
    return t.params[0]  # constant c, singleton v


def evaluate(ruleset: ast.RuleSet | Plan, row: Mapping[str, float], state: dict | None = None):
    """One tick of one row: (new state, outputs name -> value, trace)."""
    plan = ruleset if isinstance(ruleset, Plan) else prepare(ruleset)
    rs = plan.ruleset
    state = copy.deepcopy(state) if state is not None else initial_state(plan)
    x, faulted, clamped = _clamp_inputs(rs, row)
    n_out = len(rs.outputs)
    if faulted:
        outputs = {op.var.name: _fallback(op, state["hold"][k]) for k, op in enumerate(plan.outputs)}
        trace = {"rules": [0.0] * len(rs.rules), "facts": [0.0] * len(rs.facts),
                 "events": [False] * len(rs.events), "counters": list(state["counts"]),
                 "status": [NO_RULE_FIRED | SENSOR_FAULT] * n_out}
        return state, outputs, trace

    tick = _Tick(plan, x, state["counts"])
    alphas, triggered = activate(plan, _run_rules(plan, tick))
    agg = rm.S_NORMS[plan.ops["aggregation"]]
    events = []
    for e in rs.events:
        level = rm.fold(agg, [alphas[i] for i, r in enumerate(rs.rules)
                              if any(c.target == e.name for c in r.conclusions)], 0.0)
        events.append(level >= e.threshold)
    _update_counters(plan, tick, alphas, state)

    outputs, status = {}, []
    for k, op in enumerate(plan.outputs):
        value = _output_value(plan, op, alphas, triggered, {**x, **outputs})  # §5.2
        bits = CLAMPED if clamped else 0
        if value is None:
            value = _fallback(op, state["hold"][k])
            bits |= NO_RULE_FIRED
        outputs[op.var.name] = value
        status.append(bits)
    state["hold"] = [outputs[v.name] for v in rs.outputs]
    trace = {"rules": alphas, "facts": [tick.facts.get(f.name, 0.0) for f in rs.facts],
             "events": events, "counters": list(state["counts"]), "status": status}
    return state, outputs, trace


def _fallback(op: OutputPlan, held: float) -> float:
    if op.var.default == ast.NAN:
        return math.nan
    return held if op.var.default == ast.HOLD else float(op.var.default)


def _update_counters(plan: Plan, tick: _Tick, alphas: Sequence[float], state: dict) -> None:
    """§6: count armed crossings of T, re-arm below R, not within N ticks of the last count;
    a rule held at T or above without re-arming counts again M (repeat) ticks after the last
    count; reset reads this tick's facts, last tick's counts. ``prev`` encodes the armed flag
    as ``prev < T``; ``since`` holds the ticks since the last count, None when no gap runs."""
    counts, prev, since = list(state["counts"]), list(state["prev"]), list(state["since"])
    for k, c in enumerate(plan.ruleset.counters):
        a = alphas[plan.rule_index[c.rule]]
        t = c.threshold
        r = t if c.rearm is None else c.rearm
        armed = prev[k] < t
        edge = armed and a >= t
        held = not armed and a >= t
        armed = (a < r) if edge else (armed or a < r)
        elapsed = None if since[k] is None else since[k] + 1
        again = held and bool(c.repeat) and elapsed is not None and elapsed >= c.repeat
        counted = (edge and _outside_gap(elapsed, c.gap)) or again
        reset = c.reset is not None and tick.degree(c.reset) >= vocabulary.RESET_THRESHOLD
        counts[k] = 0 if reset else counts[k] + int(counted)
        prev[k] = a if armed else max(a, t)
        since[k] = None if reset else 0 if counted else elapsed
    state["counts"], state["prev"], state["since"] = counts, prev, since


def _outside_gap(elapsed: int | None, gap: int | None) -> bool:
    """Whether an edge `elapsed` ticks after the last count may count (None: no last count)."""
    return elapsed is None or gap is None or elapsed >= gap


def evaluate_batch(ruleset: ast.RuleSet | Plan, rows: Sequence[Mapping[str, float]],
                   state: Sequence[dict] | None = None):
    """Independent rows (each its own machine): (states per row, outputs name -> list,
    trace key -> per-row list)."""
    plan = ruleset if isinstance(ruleset, Plan) else prepare(ruleset)
    states = list(state) if state is not None else [None] * len(rows)
    new_states, outs, traces = [], [], []
    for row, st in zip(rows, states):
        s, o, t = evaluate(plan, row, st)
        new_states.append(s)
        outs.append(o)
        traces.append(t)
    names = [v.name for v in plan.ruleset.outputs]
    outputs = {n: [o[n] for o in outs] for n in names}
    trace = {k: [t[k] for t in traces] for k in ("rules", "facts", "events", "counters", "status")}
    return new_states, outputs, trace


def output_membership(ruleset: ast.RuleSet | Plan, row: Mapping[str, float], output: str):
    """μ_Y as a plain function of y for one (unfaulted) row: for dense checks in tests."""
    plan = ruleset if isinstance(ruleset, Plan) else prepare(ruleset)
    x, faulted, _ = _clamp_inputs(plan.ruleset, row)
    assert not faulted, "a faulted row has no output set"
    state = initial_state(plan)
    alphas, triggered = activate(plan, _run_rules(plan, _Tick(plan, x, state["counts"])))
    op = next(o for o in plan.outputs if o.var.name == output)
    hits = [(a, op.terms[term]) for a, term in _hits(plan, alphas, triggered, output)]
    imp = rm.IMPLICATIONS[plan.ops["implication"]]
    aggname = plan.ops["aggregation"]
    agg = rm.S_NORMS[aggname]

    def mu(y: float) -> float:
        vals = [imp(a, rm.membership(t.shape, t.params, y)) for a, t in hits]
        return math.fsum(vals) if aggname in ("normalized_sum", "unbounded_sum") else rm.fold(agg, vals, 0.0)
    return mu
