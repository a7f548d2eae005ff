"""The compiler's intermediate representation: indices, dense tables, a static program.

An IR has two halves. `static` is the structure the kernel is traced from (JSON-like
lists, dicts, ints and vocabulary names only, no ruleset text); `params` holds every
number as a float64 array (the kernel casts them to its dtype). Names live apart, for the
runtime, traces and dumps. `IR.validate()` checks the invariants the kernel relies on.

static layout:
  ops           {"and", "or", "implication", "aggregation"}: vocabulary names
  in_groups     [[shape, [input term ids], [input var ids]], ...]; params in_p{g} (n_g, arity)
  exprs         premise programs, rules first then counter resets:
                ["is", term, [hedges]] | ["any", [hedges]] | ["fact", f] |
                ["cmp", counter, op, value] | ["not", e] | ["and", [e...]] | ["or", [e...]]
  n_rules, order (topological rule order), levels ([[rule ids]...]), facts_after
  fact_rules, event_rules   [[rule ids]...]
  counters      [[rule id, reset expr id or -1], ...]
  concl_rows    [[rule, [hedges]]...]: row n_rules + k of the conclusion strengths is
                hedges(strength of rule), the k-th hedged conclusion (semantics.md §5)
  activations   [[method, [rule ids], count, comparison]...]: the blocks whose activation
                method is not general (semantics.md §4.1); params activation_thr (one each)
  outputs       [{"kind": exact|grid|sugeno, "defuzzifier", "hold", "nan", "resolution",
                  "n_terms", "conclusions": [[row, term]...] (row: a rule, or n_rules + k
                  for concl_rows[k]), "combine", "pairs",
                  "outer", "groups": [[shape, [term ids]]...],
                  "aggregation" (sugeno outputs: the S-norm over rules sharing a term),
                  "formulas" (sugeno outputs: [[term id, encoded formula]...], formula_ops.py),
                  (a grid output whose "defuzzifier" is tsukamoto inverts its groups' terms),
                  "cells" (exact max outputs): {"lo", "hi": bound sources, "terms", "lines",
                  "monotone" when every cell has one falling (slot 0) and one rising line}}]
params: in_lo, in_hi, in_p{g}, weights, event_thr, counter_thr,
  counter_rearm (R, = counter_thr where no rearm is given),
  counter_gap (N, whole ticks in [0, MAX_GAP_TICKS], 0 where no gap is given),
  counter_repeat (M, whole ticks in [0, MAX_GAP_TICKS], 0 where no repeat is given), out_lo, out_hi,
  out_default, o{i}_x/_y/_yl/_yr (exact), o{i}_g{g} (grid), o{i}_coef (sugeno).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..contract.signature import Signature
from ..dsl import vocabulary as voc
from ..errors import CompileError, Diagnostic
from .formula_ops import is_formula_key


@dataclass
class IR:
    name: str
    static: dict
    params: dict[str, np.ndarray]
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

    @property
    def n_inputs(self) -> int:
        return len(self.input_names)

    @property
    def n_rules(self) -> int:
        return self.static["n_rules"]

    def validate(self) -> IR:
        problems = list(_problems(self))
        if problems:
            raise CompileError([Diagnostic("error", f"invalid IR: {p}", code="invalid-ir")
                                for p in problems])
        return self


# --- invariants ----------------------------------------------------------------------------


def _shape(params, key, shape):
    arr = params.get(key)
    if arr is None:
        yield f"missing parameter table {key}"
    elif tuple(arr.shape) != tuple(shape):
        yield f"{key} has shape {tuple(arr.shape)}, expected {tuple(shape)}"
    elif not np.all(np.isfinite(arr)):
        yield f"{key} holds a non-finite number"


def _ticks_problems(ticks, n_counters, key="counter_gap"):
    """Whole tick counts the kernel can cast to int32 and compare exactly (§6)."""
    shape_problems = list(_shape({key: ticks}, key, (n_counters,)))
    if shape_problems:
        yield from shape_problems
    elif np.any(ticks < 0) or np.any(ticks > voc.MAX_GAP_TICKS) or np.any(ticks != np.round(ticks)):
        yield f"{key} must hold whole numbers in [0, {voc.MAX_GAP_TICKS}], got {ticks.tolist()}"


def _expr_problems(expr, counts, where):
    """Problems of one premise program, walked with an explicit stack (no recursion)."""
    n_terms, n_facts, n_counters = counts
    stack = [expr]
    while stack:
        expr = stack.pop()
        kind = expr[0]
        if kind in ("is", "any"):
            hedges = expr[2] if kind == "is" else expr[1]
            if kind == "is" and not 0 <= expr[1] < n_terms:
                yield f"{where}: input term index {expr[1]} out of range"
            for h in hedges:
                if h not in voc.HEDGES:
                    yield f"{where}: unknown hedge {h!r}"
        elif kind == "fact":
            if not 0 <= expr[1] < n_facts:
                yield f"{where}: fact index {expr[1]} out of range"
        elif kind == "cmp":
            if not 0 <= expr[1] < n_counters:
                yield f"{where}: counter index {expr[1]} out of range"
            if expr[2] not in voc.COUNTER_OPS:
                yield f"{where}: unknown comparison {expr[2]!r}"
        elif kind == "not":
            stack.append(expr[1])
        elif kind in ("and", "or"):
            if len(expr[1]) < 1:
                yield f"{where}: empty {kind}"
            stack.extend(reversed(expr[1]))
        else:
            yield f"{where}: unknown op code {kind!r}"


def facts_used(expr) -> set[int]:
    """Fact ids an IR expression reads (an explicit stack: no recursion on deep premises)."""
    found, stack = set(), [expr]
    while stack:
        e = stack.pop()
        if e[0] == "fact":
            found.add(e[1])
        elif e[0] == "not":
            stack.append(e[1])
        elif e[0] in ("and", "or"):
            stack.extend(e[1])
    return found


def _order_problems(st):
    """Facts are computed before they are read: linear in rules + facts (a chain of
    thousands of facts is as cheap as a flat ruleset)."""
    n_rules, fact_rules = st["n_rules"], st["fact_rules"]
    placed = [r for level in st["levels"] for r in level]
    if sorted(placed) != list(range(n_rules)):
        yield "levels do not place every rule exactly once"
        return
    permutation = sorted(st["order"]) == list(range(n_rules))
    if not permutation:
        yield "order is not a permutation of the rules"
    used = [facts_used(st["exprs"][r]) for r in range(n_rules)]
    ready = {f for f, rules in enumerate(fact_rules) if not rules}
    done: set[int] = set()
    for level, facts in zip(st["levels"], st["facts_after"]):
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
    position = {r: i for i, r in enumerate(st["order"])}
    last = [max((position[c] for c in rules if c in position), default=-1) for rules in fact_rules]
    for r in range(n_rules):
        for f in sorted(used[r]):
            if 0 <= f < len(last) and last[f] > position[r]:
                yield f"order runs rule {r} before a rule concluding fact {f}"


def _output_problems(o, out, params, n_rules, n_inputs):
    where = f"output {o}"
    if out["defuzzifier"] not in voc.output_defuzzifiers(out["kind"]):
        yield f"{where}: defuzzifier {out['defuzzifier']!r} does not fit a {out['kind']} output"
    for r, t in out["conclusions"]:
        if not (0 <= r < n_rules and 0 <= t < out["n_terms"]):
            yield f"{where}: conclusion ({r}, {t}) out of range"
    n_t = out["n_terms"]
    if out["kind"] == "exact":
        xs = params.get(f"o{o}_x")
        yield from _shape(params, f"o{o}_x", (n_t, xs.shape[1] if xs is not None else 0))
        if xs is not None and xs.size and np.any(np.diff(xs, axis=1) < 0):
            yield f"{where}: breakpoints are not sorted"
        ys = params.get(f"o{o}_y")
        if ys is not None and (np.any(ys < 0) or np.any(ys > 1)):
            yield f"{where}: membership values outside [0, 1]"
        cells = out.get("cells")
        if cells is not None:
            n_bounds = 2 + (xs.size if xs is not None else 0)
            k = xs.shape[1] if xs is not None else 0
            if any(not 0 <= i < n_bounds for i in cells["lo"] + cells["hi"]):
                yield f"{where}: cell bound index out of range"
            if any(not 0 <= t <= n_t for row in cells["terms"] for t in row) or any(
                    not 0 <= i <= n_t * (k + 1) for row in cells["lines"] for i in row):
                yield f"{where}: cell term or line index out of range"
        for a, b in out["pairs"]:
            if not (0 <= a < n_t and 0 <= b < n_t and a != b):
                yield f"{where}: crossing pair ({a}, {b}) out of range"
    elif out["kind"] == "sugeno":
        yield from _shape(params, f"o{o}_coef", (n_t, 1 + n_inputs))
        if out.get("aggregation") not in voc.S_NORMS:
            yield f"{where}: aggregation {out.get('aggregation')!r} is not in the vocabulary"
    elif out["kind"] == "grid":
        if out["resolution"] < 2:
            yield f"{where}: grid resolution {out['resolution']} < 2"
        seen = sorted(t for _, ids in out["groups"] for t in ids)
        if seen != list(range(n_t)):
            yield f"{where}: grid groups do not cover its terms exactly once"
    else:
        yield f"{where}: unknown kind {out['kind']!r}"


def _problems(ir: IR):
    st, p = ir.static, ir.params
    n_in, n_out = len(ir.input_names), len(ir.output_names)
    ops = st["ops"]
    for key, allowed in (("and", voc.T_NORMS), ("or", voc.S_NORMS),
                         ("implication", voc.IMPLICATIONS), ("aggregation", voc.S_NORMS)):
        if ops.get(key) not in allowed:
            yield f"operator {key} = {ops.get(key)!r} is not in the vocabulary"
    yield from _shape(p, "in_lo", (n_in,))
    yield from _shape(p, "in_hi", (n_in,))
    if "in_lo" in p and "in_hi" in p and np.any(p["in_lo"] >= p["in_hi"]):
        yield "an input universe is empty (lo >= hi)"
    term_ids = []
    for g, (shape, ids, var_ids) in enumerate(st["in_groups"]):
        if shape not in voc.SHAPES and not is_formula_key(shape):
            yield f"input group {g}: unknown shape {shape!r}"
        if len(ids) != len(var_ids) or any(not 0 <= v < n_in for v in var_ids):
            yield f"input group {g}: variable index out of range"
        term_ids.extend(ids)
        arr = p.get(f"in_p{g}")
        if arr is None or arr.shape[0] != len(ids):
            yield f"input group {g}: parameter table does not match its terms"
        elif shape == "triangle" and np.any(np.diff(arr, axis=1) < 0):
            yield f"input group {g}: triangle breakpoints are not sorted"
    n_terms = len(ir.input_term_names)
    if sorted(term_ids) != list(range(n_terms)):
        yield "input groups do not cover the input terms exactly once"
    counts = (n_terms, len(st["fact_rules"]), len(st["counters"]))
    for i, e in enumerate(st["exprs"]):
        yield from _expr_problems(e, counts, f"expression {i}")
    yield from _shape(p, "weights", (st["n_rules"],))
    yield from _shape(p, "event_thr", (len(st["event_rules"]),))
    yield from _shape(p, "counter_thr", (len(st["counters"]),))
    if "counter_rearm" in p:
        yield from _shape(p, "counter_rearm", (len(st["counters"]),))
    for key in ("counter_gap", "counter_repeat"):
        if key in p:
            yield from _ticks_problems(p[key], len(st["counters"]), key)
    for rules in st["fact_rules"] + st["event_rules"]:
        if any(not 0 <= r < st["n_rules"] for r in rules):
            yield "a fact or event lists a rule index out of range"
    for c, (rule, reset) in enumerate(st["counters"]):
        if not 0 <= rule < st["n_rules"] or not (reset == -1 or st["n_rules"] <= reset < len(st["exprs"])):
            yield f"counter {c}: rule or reset index out of range"
    yield from _order_problems(st)
    if len(st["outputs"]) != n_out:
        yield "output tables do not match the output names"
    for key in ("out_lo", "out_hi", "out_default"):
        yield from _shape(p, key, (n_out,))
    activations = st.get("activations", [])
    if activations:
        yield from _shape(p, "activation_thr", (len(activations),))
    for k, (method, ids, count, comparison) in enumerate(activations):
        if method not in voc.ACTIVATIONS[1:] or comparison not in voc.ACTIVATION_COMPARISONS \
                or count < 1 or any(not 0 <= r < st["n_rules"] for r in ids):
            yield f"activation {k}: unknown method or comparison, or a rule out of range"
    concl_rows = st.get("concl_rows", [])
    for k, (rule, hedges) in enumerate(concl_rows):
        if not 0 <= rule < st["n_rules"] or any(h not in voc.HEDGES for h in hedges):
            yield f"conclusion row {k}: rule index out of range or unknown hedge"
    for o, out in enumerate(st["outputs"]):
        yield from _output_problems(o, out, p, st["n_rules"] + len(concl_rows), n_in)
