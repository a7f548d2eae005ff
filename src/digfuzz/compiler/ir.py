"""The compiler's intermediate representation: indices, dense tables, a static program.

An IR has two halves. `static` is the structure the kernel is traced from, a frozen,
hashable `static.Static` (ints, vocabulary names, tuples and nodes only, no ruleset text);
`params` holds every number, a `params.Params` pytree of float64 arrays (the kernel casts
them to its dtype). Names live apart, for the runtime, traces and dumps. `IR.validate()`
checks the invariants the kernel relies on.

static layout (compiler/static.py; lower.py records every field):
  ops           Ops(conjunction, disjunction, implication, aggregation): vocabulary names
  in_groups     (InputGroup(shape, terms, inputs), ...); params.in_terms[g] (n_g, arity)
  premises      one premise tree per rule: Is(term, hedges) | IsAny(hedges) | FactIs(fact) |
                CounterCmp(counter, op, value) | Not(operand) | And(operands) | Or(operands)
  order (topological rule order), levels ((rule ids)...), facts_after ((fact ids)...)
  fact_rules, event_rules   ((rule ids)...)
  counters      (Counter(rule, reset premise or None), ...)
  hedged_rows   (HedgedRow(rule, hedges), ...): row n_rules + k of the conclusion strengths
                is hedges(strength of rule), the k-th hedged conclusion (semantics.md §5)
  activations   (ActivationBlock(method, rules, count, comparison), ...): the blocks whose
                activation method is not general (semantics.md §4.1); params.activation_thr
  outputs       (Output(kind exact|grid|sugeno, defuzzifier, hold, nan, resolution, n_terms,
                  conclusions ((row, term)...; row a rule, or n_rules + k for hedged_rows[k]),
                  combine, aggregation (the S-norm over rules sharing a term), pairs, outer,
                  groups (TermGroup(shape, terms)...: grid outputs; a tsukamoto one inverts
                  them), formulas (Formula(term, tree)...: Sugeno `function` terms,
                  formula_ops.py), cells (CellLayout(lo, hi, terms, lines, monotone): exact
                  max outputs on the per-cell fast path, else None)), ...)
params layout (compiler/params.py; its docstrings give every table's shape):
  Params(in_lo, in_hi, in_terms (one table per in_groups[g]), weights, event_thr,
         counter_thr, counter_rearm (R, = counter_thr where no rearm is given),
         counter_gap (N, whole ticks in [0, MAX_GAP_TICKS], 0 where no gap is given),
         counter_repeat (M, whole ticks in [0, MAX_GAP_TICKS], 0 where no repeat is given),
         activation_thr, out_lo, out_hi, out_default,
         outputs (OutputParams per output: xs, ys, yl, yr (exact), groups (grid: one table
                  per Output.groups[g]), coef (sugeno); None or () where the kind has none))
Tables are named as paths into it in messages and dumps: `in_terms[0]`, `outputs[1].xs`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..contract.signature import Signature
from ..dsl import vocabulary as voc
from ..errors import CompileError, Diagnostic
from .formula_ops import is_formula_key
from .params import OUTPUT_TABLES, OutputParams, Params
from .static import (COMBINES, EXACT, GRID, OUTPUT_KINDS, SUGENO, And, CounterCmp, FactIs, Is,
                     IsAny, Not, Or, Static, walk)


def invalid_ir(problems) -> CompileError:
    """The invalid-ir CompileError listing `problems` (one diagnostic each)."""
    return CompileError([Diagnostic("error", f"invalid IR: {p}", code="invalid-ir")
                         for p in problems])


@dataclass(frozen=True, eq=False)
class IR:
    name: str
    static: Static
    params: Params
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    input_term_names: tuple[str, ...]  # "var.term", input term order
    output_term_names: tuple[tuple[str, ...], ...]
    rule_labels: tuple[str, ...]
    fact_names: tuple[str, ...] = ()
    event_names: tuple[str, ...] = ()
    counter_names: tuple[str, ...] = ()
    input_scale: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # NaN: none
    output_scale: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    input_units: tuple[str | None, ...] = ()
    output_units: tuple[str | None, ...] = ()
    # the public contract (contract.Signature), built by lower(); None for a hand-made IR
    signature: Signature | None = None

    def __post_init__(self):
        if not isinstance(self.static, Static):
            problem = (f"static is a {type(self.static).__name__}, not a compiler.static."
                       "Static (an IR of an older layout): lower the ruleset again")
            raise invalid_ir([problem])
        if not isinstance(self.params, Params):
            problem = (f"params is a {type(self.params).__name__}, not a compiler.params."
                       "Params (an IR of an older layout): lower the ruleset again")
            raise invalid_ir([problem])

    @property
    def n_inputs(self) -> int:
        return len(self.input_names)

    @property
    def n_rules(self) -> int:
        return self.static.n_rules

    def validate(self) -> IR:
        problems = list(_problems(self))
        if problems:
            raise invalid_ir(problems)
        return self


# --- invariants ----------------------------------------------------------------------------


def _shape(arr, key, shape):
    if arr is None:
        yield f"missing parameter table {key}"
    elif tuple(np.shape(arr)) != tuple(shape):
        yield f"{key} has shape {tuple(np.shape(arr))}, expected {tuple(shape)}"
    elif not np.all(np.isfinite(arr)):
        yield f"{key} holds a non-finite number"


def _ticks_problems(ticks, n_counters, key="counter_gap"):
    """Whole tick counts the kernel can cast to int32 and compare exactly (§6)."""
    shape_problems = list(_shape(ticks, key, (n_counters,)))
    if shape_problems:
        yield from shape_problems
    elif np.any(ticks < 0) or np.any(ticks > voc.MAX_GAP_TICKS) or np.any(ticks != np.round(ticks)):
        yield f"{key} must hold whole numbers in [0, {voc.MAX_GAP_TICKS}], got {ticks.tolist()}"


def _premise_problems(premise, counts, where):
    """Problems of one premise tree (static.walk: no recursion)."""
    n_terms, n_facts, n_counters = counts
    for node in walk(premise):
        if isinstance(node, (Is, IsAny)):
            if isinstance(node, Is) and not 0 <= node.term < n_terms:
                yield f"{where}: input term index {node.term} out of range"
            for h in node.hedges:
                if h not in voc.HEDGES:
                    yield f"{where}: unknown hedge {h!r}"
        elif isinstance(node, FactIs):
            if not 0 <= node.fact < n_facts:
                yield f"{where}: fact index {node.fact} out of range"
        elif isinstance(node, CounterCmp):
            if not 0 <= node.counter < n_counters:
                yield f"{where}: counter index {node.counter} out of range"
            if node.op not in voc.COUNTER_OPS:
                yield f"{where}: unknown comparison {node.op!r}"
        elif isinstance(node, (And, Or)):
            if len(node.operands) < 1:
                yield f"{where}: empty {type(node).__name__.lower()}"
        elif not isinstance(node, Not):
            yield f"{where}: unknown premise node {node!r}"


def _order_problems(st: Static):
    """Facts are computed before they are read: linear in rules + facts (a chain of
    thousands of facts is as cheap as a flat ruleset)."""
    n_rules, fact_rules = st.n_rules, st.fact_rules
    placed = [r for level in st.levels for r in level]
    if sorted(placed) != list(range(n_rules)):
        yield "levels do not place every rule exactly once"
        return
    permutation = sorted(st.order) == list(range(n_rules))
    if not permutation:
        yield "order is not a permutation of the rules"
    used = [st.facts_used(r) for r in range(n_rules)]
    ready = {f for f, rules in enumerate(fact_rules) if not rules}
    done: set[int] = set()
    for level, facts in zip(st.levels, st.facts_after):
        for r in level:
            missing = used[r] - ready
            if missing:
                yield f"rule {r} reads fact(s) {sorted(missing)} before they are computed (cycle?)"
        done.update(level)
        for f in facts:
            if not set(fact_rules[f]) <= done:
                yield f"fact {f} is computed before all its rules ran"
            ready.add(f)
    if not permutation:
        return
    position = {r: i for i, r in enumerate(st.order)}
    last = [max((position[c] for c in rules if c in position), default=-1) for rules in fact_rules]
    for r in range(n_rules):
        for f in sorted(used[r]):
            if 0 <= f < len(last) and last[f] > position[r]:
                yield f"order runs rule {r} before a rule concluding fact {f}"


def _cell_problems(where, cells, xs, n_t):
    n_bounds = 2 + (xs.size if xs is not None else 0)
    k = xs.shape[1] if xs is not None else 0
    if any(not 0 <= i < n_bounds for i in cells.lo + cells.hi):
        yield f"{where}: cell bound index out of range"
    if any(not 0 <= t <= n_t for row in cells.terms for t in row) or any(
            not 0 <= i <= n_t * (k + 1) for row in cells.lines for i in row):
        yield f"{where}: cell term or line index out of range"


def _kind_tables(kind) -> set[str]:
    """The OutputParams fields an output of `kind` holds (the others are None or ())."""
    return {EXACT: {"xs", "ys", "yl", "yr"}, SUGENO: {"coef"}, GRID: {"groups"}}.get(kind, set())


def _output_table_problems(o, out, op):
    if not isinstance(op, OutputParams):
        yield f"params.outputs[{o}] is a {type(op).__name__}, not an OutputParams"
        return
    held = _kind_tables(out.kind)
    for f in OUTPUT_TABLES + ("groups",):
        present = bool(op.groups) if f == "groups" else getattr(op, f) is not None
        if present and f not in held:
            yield f"outputs[{o}].{f} is given, but a {out.kind} output has no such table"
    if out.kind == GRID and len(op.groups) != len(out.groups):
        yield (f"outputs[{o}].groups has {len(op.groups)} table(s) for the output's "
               f"{len(out.groups)} term group(s)")
    if out.kind == EXACT:
        n_t, name = out.n_terms, f"outputs[{o}]"
        k = op.xs.shape[1] if op.xs is not None and np.ndim(op.xs) == 2 else 0
        yield from _shape(op.xs, f"{name}.xs", (n_t, k))
        yield from _shape(op.ys, f"{name}.ys", (n_t, k))
        yield from _shape(op.yl, f"{name}.yl", (n_t,))
        yield from _shape(op.yr, f"{name}.yr", (n_t,))


def table_problems(static: Static, params: Params):
    """Problems of the outputs' tables' layout: one OutputParams per output holding the
    tables of its kind, exact ones shaped as its terms (what refresh_structure reads)."""
    if len(params.outputs) != len(static.outputs):
        yield (f"params.outputs has {len(params.outputs)} entries for {len(static.outputs)} "
               "output(s)")
        return
    for o, out in enumerate(static.outputs):
        yield from _output_table_problems(o, out, params.outputs[o])


def _output_problems(o, out, op, n_rows, n_inputs):
    where = f"output {o}"
    if out.kind not in OUTPUT_KINDS:
        yield f"{where}: unknown kind {out.kind!r}"
        return
    if out.defuzzifier not in voc.output_defuzzifiers(out.kind):
        yield f"{where}: defuzzifier {out.defuzzifier!r} does not fit a {out.kind} output"
    if out.aggregation not in voc.S_NORMS:
        yield f"{where}: aggregation {out.aggregation!r} is not in the vocabulary"
    if out.combine not in COMBINES:
        yield f"{where}: combine {out.combine!r} is not one of {COMBINES}"
    for r, t in out.conclusions:
        if not (0 <= r < n_rows and 0 <= t < out.n_terms):
            yield f"{where}: conclusion ({r}, {t}) out of range"
    n_t = out.n_terms
    name = f"outputs[{o}]"
    if out.kind == EXACT:
        xs, ys = op.xs, op.ys
        if xs is not None and xs.size and np.any(np.diff(xs, axis=1) < 0):
            yield f"{where}: breakpoints are not sorted"
        if ys is not None and (np.any(ys < 0) or np.any(ys > 1)):
            yield f"{where}: membership values outside [0, 1]"
        if out.cells is not None:
            yield from _cell_problems(where, out.cells, xs, n_t)
        for a, b in out.pairs:
            if not (0 <= a < n_t and 0 <= b < n_t and a != b):
                yield f"{where}: crossing pair ({a}, {b}) out of range"
    elif out.kind == SUGENO:
        yield from _shape(op.coef, f"{name}.coef", (n_t, 1 + n_inputs))
        if any(not 0 <= f.term < n_t for f in out.formulas):
            yield f"{where}: a formula's term index is out of range"
    elif out.kind == GRID:
        if out.resolution < 2:
            yield f"{where}: grid resolution {out.resolution} < 2"
        seen = sorted(t for g in out.groups for t in g.terms)
        if seen != list(range(n_t)):
            yield f"{where}: grid groups do not cover its terms exactly once"
        for g, (group, table) in enumerate(zip(out.groups, op.groups)):
            if table.ndim != 2 or table.shape[0] != len(group.terms):
                yield f"{name}.groups[{g}] has shape {table.shape}, not one row per term"


def _problems(ir: IR):
    st, p = ir.static, ir.params
    n_in, n_out = len(ir.input_names), len(ir.output_names)
    ops = st.ops
    for key, value, allowed in (("and", ops.conjunction, voc.T_NORMS),
                                ("or", ops.disjunction, voc.S_NORMS),
                                ("implication", ops.implication, voc.IMPLICATIONS),
                                ("aggregation", ops.aggregation, voc.S_NORMS)):
        if value not in allowed:
            yield f"operator {key} = {value!r} is not in the vocabulary"
    yield from _shape(p.in_lo, "in_lo", (n_in,))
    yield from _shape(p.in_hi, "in_hi", (n_in,))
    if p.in_lo is not None and p.in_hi is not None and p.in_lo.shape == p.in_hi.shape and \
            np.any(p.in_lo >= p.in_hi):
        yield "an input universe is empty (lo >= hi)"
    if len(p.in_terms) != len(st.in_groups):
        yield (f"params.in_terms has {len(p.in_terms)} table(s) for {len(st.in_groups)} "
               "input group(s)")
    term_ids = []
    for g, group in enumerate(st.in_groups):
        shape, ids, var_ids = group.shape, group.terms, group.inputs
        if shape not in voc.SHAPES and not is_formula_key(shape):
            yield f"input group {g}: unknown shape {shape!r}"
        if len(ids) != len(var_ids) or any(not 0 <= v < n_in for v in var_ids):
            yield f"input group {g}: variable index out of range"
        term_ids.extend(ids)
        arr = p.in_terms[g] if g < len(p.in_terms) else None
        if arr is None or arr.ndim != 2 or arr.shape[0] != len(ids):
            yield f"input group {g}: parameter table in_terms[{g}] does not match its terms"
        elif shape == "triangle" and np.any(np.diff(arr, axis=1) < 0):
            yield f"input group {g}: triangle breakpoints are not sorted"
    n_terms = len(ir.input_term_names)
    if sorted(term_ids) != list(range(n_terms)):
        yield "input groups do not cover the input terms exactly once"
    n_rules, n_counters = st.n_rules, len(st.counters)
    counts = (n_terms, len(st.fact_rules), n_counters)
    for r, premise in enumerate(st.premises):
        yield from _premise_problems(premise, counts, f"rule {r}")
    for c, counter in enumerate(st.counters):
        if not 0 <= counter.rule < n_rules:
            yield f"counter {c}: rule index {counter.rule} out of range"
        if counter.reset is not None:
            yield from _premise_problems(counter.reset, counts, f"counter {c} reset")
    yield from _shape(p.weights, "weights", (n_rules,))
    yield from _shape(p.event_thr, "event_thr", (len(st.event_rules),))
    for key in ("counter_thr", "counter_rearm"):
        yield from _shape(getattr(p, key), key, (n_counters,))
    for key in ("counter_gap", "counter_repeat"):
        if getattr(p, key) is None:
            yield f"missing parameter table {key}"
        else:
            yield from _ticks_problems(getattr(p, key), n_counters, key)
    for rules in st.fact_rules + st.event_rules:
        if any(not 0 <= r < n_rules for r in rules):
            yield "a fact or event lists a rule index out of range"
    yield from _order_problems(st)
    if len(st.outputs) != n_out:
        yield "output tables do not match the output names"
    for key in ("out_lo", "out_hi", "out_default"):
        yield from _shape(getattr(p, key), key, (n_out,))
    yield from _shape(p.activation_thr, "activation_thr", (len(st.activations),))
    for k, block in enumerate(st.activations):
        if block.method not in voc.ACTIVATIONS[1:] or \
                block.comparison not in voc.ACTIVATION_COMPARISONS or block.count < 1 or \
                any(not 0 <= r < n_rules for r in block.rules):
            yield f"activation {k}: unknown method or comparison, or a rule out of range"
    for k, row in enumerate(st.hedged_rows):
        if not 0 <= row.rule < n_rules or any(h not in voc.HEDGES for h in row.hedges):
            yield f"conclusion row {k}: rule index out of range or unknown hedge"
    layout = list(table_problems(st, p))
    yield from layout
    if layout:
        return
    for o, out in enumerate(st.outputs):
        yield from _output_problems(o, out, p.outputs[o], n_rules + len(st.hedged_rows), n_in)
