"""Lowering: an expanded, checked RuleSet -> IR (integer indices and dense tables).

Raises CompileError for what a checked ruleset can still get wrong here (a fact cycle,
mixed Mamdani/Sugeno terms on one output, a missing default).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..dsl import ast
from ..dsl import vocabulary as voc
from ..dsl.expand import expand
from ..dsl.formula import parse_formula
from ..errors import CompileError, Diagnostic
from ..span import NO_SPAN
from .formula_keys import with_formula_keys
from .ir import IR
from .params import OutputParams, Params, map_params
from .signature import signature_of
from .static import (EXACT, GRID, SUGENO, ActivationBlock, And, CellLayout, Counter,
                     CounterCmp, FactIs, Formula, HedgedRow, InputGroup, Is, IsAny, Not, Ops, Or,
                     Output, Static, TermGroup, facts_read)


def _fail(message, span=NO_SPAN, code="compile-error"):
    raise CompileError(Diagnostic("error", message, span, code=code))


def operators(ruleset: ast.RuleSet) -> dict:
    ops = voc.operator_defaults()
    written = {setting.key: setting.value for setting in ruleset.operators}
    ops.update(written)
    ops["sugeno_aggregation"] = voc.sugeno_aggregation(written)
    return ops


# --- terms ---------------------------------------------------------------------------------


def pad_points(params, k):
    """points params (x0, y0, ...) padded to k points by repeating the last one."""
    pairs = list(params)
    while len(pairs) < 2 * k:
        pairs += pairs[-2:]
    return pairs


def group_terms(terms):
    """[(shape, [positions])] in order of first appearance, and each group's table."""
    groups: dict[str, list[int]] = {}
    for i, term in enumerate(terms):
        groups.setdefault(term.shape, []).append(i)
    tables = []
    for shape, ids in groups.items():
        rows = [terms[i].params for i in ids]
        if shape == "points":
            k = max(len(r) // 2 for r in rows)
            rows = [pad_points(r, k) for r in rows]
        tables.append(np.asarray(rows, dtype=np.float64).reshape(len(ids), -1))
    return list(groups.items()), tables


def piecewise_table(term):
    """(xs, ys, yl, yr) of a piecewise-linear term (docs/semantics.md §2)."""
    p = term.params
    if term.shape == "triangle":
        return list(p), [0.0, 1.0, 0.0], 0.0, 0.0
    if term.shape == "trapezoid":
        return list(p), [0.0, 1.0, 1.0, 0.0], 0.0, 0.0
    if term.shape == "left_shoulder":
        return list(p), [1.0, 0.0], 1.0, 0.0
    if term.shape == "right_shoulder":
        return list(p), [0.0, 1.0], 0.0, 1.0
    xs, ys = list(p[0::2]), list(p[1::2])
    return xs, ys, ys[0], ys[-1]


def exact_tables(terms):
    rows = [piecewise_table(t) for t in terms]
    k = max(len(r[0]) for r in rows)
    xs = np.asarray([r[0] + [r[0][-1]] * (k - len(r[0])) for r in rows], dtype=np.float64)
    ys = np.asarray([r[1] + [r[1][-1]] * (k - len(r[1])) for r in rows], dtype=np.float64)
    return xs, ys, np.asarray([r[2] for r in rows]), np.asarray([r[3] for r in rows])


MAX_PAIRS = 1_000_000  # overlapping term pairs of one exact output (the crossing candidates)


def overlapping_pairs(xs, yl, yr, span=NO_SPAN, name="?"):
    """Term pairs [a, b] (a < b, in order) whose supports overlap with positive length: only
    they can cross. A sweep over the supports sorted by their left end: the time is
    n log n plus the number of pairs, which is capped at MAX_PAIRS (a positioned
    CompileError, `limit-overlap`, instead of a list too large to hold)."""
    lo = np.where(yl > 0, -np.inf, xs[:, 0]) if len(xs) else np.zeros(0)
    hi = np.where(yr > 0, np.inf, xs[:, -1]) if len(xs) else np.zeros(0)
    order = np.argsort(lo, kind="stable")
    s_lo, s_hi = lo[order], hi[order]
    end = np.searchsorted(s_lo, s_hi, side="left")  # sorted partners j of i: i < j < end[i]
    count = np.maximum(end - np.arange(len(lo)) - 1, 0)
    total = int(count.sum())
    if total > MAX_PAIRS:
        _fail(f"output {name!r} has {total} pairs of overlapping terms, over the limit of "
              f"{MAX_PAIRS}", span, "limit-overlap")
    first = np.repeat(np.arange(len(lo)), count)
    offset = np.arange(total) - np.repeat(np.cumsum(count) - count, count)
    second = first + 1 + offset
    keep = np.maximum(s_lo[first], s_lo[second]) < np.minimum(s_hi[first], s_hi[second])
    a, b = order[first[keep]], order[second[keep]]
    pairs = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))] if len(pairs) else pairs
    return _rows(pairs)


MAX_LAYOUT = 4_000_000  # (cell, term) entries cell_layout may look at


def cell_entries(xs, lo, hi):
    """(cell bound values, cell midpoints, per term the first middle cell and the first
    right cell): the cells lie between consecutive distinct breakpoints inside (lo, hi);
    term t's middle cells (mid in [x_0, x_last)) are [left[t], right[t])."""
    flat = xs.reshape(-1)
    inner = np.unique(flat[(flat > lo) & (flat < hi)])
    values = np.concatenate([[lo], inner, [hi]])
    mids = (values[:-1] + values[1:]) / 2
    return values, inner, mids, np.searchsorted(mids, xs[:, 0], "left"), \
        np.searchsorted(mids, xs[:, -1], "left")


def layout_size(xs, yl, yr, lo, hi) -> int:
    """How many (cell, term) entries cell_layout examines, without building it."""
    if not len(xs):
        return 0
    _, _, mids, left, right = cell_entries(xs, lo, hi)
    n_c = len(mids)
    return int(np.sum(right - left) + np.sum(np.where(yl > 0, left, 0))
               + np.sum(np.where(yr > 0, n_c - right, 0)))


def cell_layout(xs, ys, yl, yr, lo, hi):
    """Static layout of the max-aggregation fast path (exact.cell_intervals): cells between
    consecutive distinct breakpoints inside (lo, hi), each with its active term lines
    (term order). Per term, its line on a cell around mid: the left constant (line 0,
    active when yl > 0) for mid < x_0, segment i (line 1 + i, active when it is not 0
    at both ends) for x_i <= mid < x_(i+1), the right constant (line K, active when
    yr > 0) from x_last on. Vectorised: time linear in the entries, not cells x terms."""
    n_t, k = xs.shape
    flat = xs.reshape(-1)
    _, inner, mids, left, right = cell_entries(xs, lo, hi)
    n_c = len(mids)
    order = np.argsort(flat, kind="stable")
    first = order[np.searchsorted(flat[order], inner, "left")]  # first position of each value
    sources = [0] + (2 + first).tolist() + [1]
    terms = np.arange(n_t)
    parts = []  # (cell, term, line) per active entry
    for mask, start, stop, j in ((yl > 0, np.zeros(n_t, int), left, 0),
                                 (yr > 0, right, np.full(n_t, n_c), k)):
        t = terms[mask]
        cnt = (stop - start)[mask]
        rep = np.repeat(t, cnt)
        cell = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt) + np.repeat(
            start[mask], cnt)
        parts.append((cell, rep, rep * (k + 1) + j))
    cnt = right - left
    rep = np.repeat(terms, cnt)
    cell = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt) + np.repeat(left, cnt)
    seg = np.empty(len(rep), dtype=np.int64)  # x_seg <= mid < x_(seg+1), in chunks
    step = max(1, (1 << 22) // k)
    for i in range(0, len(rep), step):
        r, c = rep[i : i + step], cell[i : i + step]
        seg[i : i + step] = (xs[r] <= mids[c][:, None]).sum(axis=1) - 1
    nonzero = np.maximum(ys[rep, seg], ys[rep, np.minimum(seg + 1, k - 1)]) > 0
    parts.append((cell[nonzero], rep[nonzero], rep[nonzero] * (k + 1) + 1 + seg[nonzero]))
    cell, term, line = (np.concatenate([p[i] for p in parts]) for i in range(3))
    by = np.lexsort((term, cell))
    cell, term, line = cell[by], term[by], line[by]
    counts = np.bincount(cell, minlength=n_c)
    width = max(int(counts.max(initial=0)), 1)
    pad_term, pad_line = n_t, n_t * (k + 1)
    slot = np.arange(len(cell)) - np.repeat(np.cumsum(counts) - counts, counts)
    term_rows = np.full((n_c, width), pad_term, dtype=np.int64)
    line_rows = np.full((n_c, width), pad_line, dtype=np.int64)
    term_rows[cell, slot], line_rows[cell, slot] = term, line
    cells = CellLayout(tuple(sources[:-1]), tuple(sources[1:]), _rows(term_rows),
                       _rows(line_rows))
    return order_monotone(cells, xs, ys)


def _rows(table) -> tuple[tuple[int, ...], ...]:
    return tuple(map(tuple, table.tolist()))


def _line_slope(xs, ys, line):
    """Slope of line `line` of the line table (per term: left constant, K-1 segments,
    right constant; the final pad line is flat)."""
    n_t, k = xs.shape
    t, j = divmod(line, k + 1)
    if t >= n_t or j == 0 or j == k:
        return 0.0
    width = xs[t, j] - xs[t, j - 1]
    return float((ys[t, j] - ys[t, j - 1]) / width) if width > 0 else 0.0


def order_monotone(cells: CellLayout, xs, ys) -> CellLayout:
    """Mark the layout monotone when every cell holds at most two lines, one falling and
    one rising (partitions): slot 0 is then the falling one, and the max of the two clipped
    pieces has a single crossing, so the cell needs no sort (exact._monotone_points)."""
    if len(cells.terms[0]) > 2:
        return cells
    if len(cells.terms[0]) == 1:  # add a flat all-zero slot: every cell then has two
        n_t, k = xs.shape
        cells = dataclasses.replace(cells, terms=tuple(a + (n_t,) for a in cells.terms),
                                    lines=tuple(a + (n_t * (k + 1),) for a in cells.lines))
    terms, lines = [], []
    for t_row, l_row in zip(cells.terms, cells.lines):
        s0, s1 = (_line_slope(xs, ys, line) for line in l_row)
        if s0 <= 0 <= s1:
            terms.append(t_row), lines.append(l_row)
        elif s1 <= 0 <= s0:
            terms.append(t_row[::-1]), lines.append(l_row[::-1])
        else:
            return cells
    return dataclasses.replace(cells, terms=tuple(terms), lines=tuple(lines), monotone=True)


MAX_CELL_TERMS = 3  # beyond this many overlapping terms the per-cell sort grows too big


def fast_cells(xs, ys, yl, yr, lo, hi) -> CellLayout | None:
    """The per-cell fast path's layout when few terms overlap anywhere (the common case of
    partitions); None keeps the output on the general sorted-candidates path."""
    if layout_size(xs, yl, yr, lo, hi) > MAX_LAYOUT:
        return None  # too many overlapping terms to lay out: the general path is as exact
    cells = cell_layout(xs, ys, yl, yr, lo, hi)
    return cells if len(cells.terms[0]) <= MAX_CELL_TERMS else None


# --- expressions and rules -------------------------------------------------------------------


class _Names:
    def __init__(self, ruleset, term_index):
        self.term_index = term_index
        self.facts = {f.name: i for i, f in enumerate(ruleset.facts)}
        self.events = {e.name: i for i, e in enumerate(ruleset.events)}
        self.counters = {c.name: i for i, c in enumerate(ruleset.counters)}
        self.outputs = {o.name: i for i, o in enumerate(ruleset.outputs)}


def lower_expr(expr, names: _Names):
    """A premise's AST as a static premise tree (compiler/static.py)."""
    if isinstance(expr, ast.Is):
        if expr.term is None:
            return IsAny(tuple(expr.hedges))
        key = (expr.var, expr.term)
        if key not in names.term_index:
            _fail(f"unknown term {expr.var}.{expr.term}", expr.span, "unknown-term")
        return Is(names.term_index[key], tuple(expr.hedges))
    if isinstance(expr, ast.FactRef):
        if expr.name not in names.facts:
            _fail(f"{expr.name!r} is not a fact", expr.span, "unknown-fact")
        return FactIs(names.facts[expr.name])
    if isinstance(expr, ast.CounterCmp):
        if expr.counter not in names.counters:
            _fail(f"unknown counter {expr.counter!r}", expr.span, "unknown-counter")
        return CounterCmp(names.counters[expr.counter], expr.op, int(expr.value))
    if isinstance(expr, ast.Not):
        return Not(lower_expr(expr.operand, names))
    node = And if isinstance(expr, ast.And) else Or
    return node(tuple(lower_expr(e, names) for e in expr.operands))


def rule_levels(premises, fact_rules, rules):
    """Level of each rule: 0 without facts, else 1 + the deepest rule concluding them.

    A depth-first walk with an explicit stack, so a chain of thousands of facts (f1 from
    f0, f2 from f1, ...) needs no Python recursion, and each rule is visited once."""
    n = len(rules)
    deps = [sorted({c for f in facts_read(premises[r]) for c in fact_rules[f]})
            for r in range(n)]
    levels: list[int | None] = [None] * n
    on_path = [False] * n
    for root in range(n):
        if levels[root] is not None:
            continue
        on_path[root] = True
        stack = [(root, iter(deps[root]))]
        while stack:
            r, pending = stack[-1]
            child = next(pending, None)
            if child is None:
                stack.pop()
                on_path[r] = False
                levels[r] = 1 + max((levels[c] for c in deps[r]), default=-1)
            elif on_path[child]:
                _fail(f"rules conclude and use facts in a cycle (through rule {rules[child].label})",
                      rules[child].span, "fact-cycle")
            elif levels[child] is None:
                on_path[child] = True
                stack.append((child, iter(deps[child])))
    return levels


def schedule(levels, fact_rules):
    """levels as tuples of rule ids, and the facts that become ready after each (linear in
    rules + facts, whatever the depth)."""
    depth = max(levels, default=-1) + 1
    by_level: list[list[int]] = [[] for _ in range(depth)]
    for r, lv in enumerate(levels):
        by_level[lv].append(r)
    facts_after: list[list[int]] = [[] for _ in range(depth)]
    for f, rules in enumerate(fact_rules):
        if rules:
            facts_after[max(levels[r] for r in rules)].append(f)
    return tuple(map(tuple, by_level)), tuple(map(tuple, facts_after))


def rule_index(rules):
    """Counter references (a rule number or name) -> rule id; the first rule wins."""
    index: dict = {}
    for i, rule in enumerate(rules):
        if rule.number is not None:
            index.setdefault(("number", rule.number), i)
        if rule.name is not None:
            index.setdefault(("name", rule.name), i)
    return index


def find_rule(ref, rules, span, index=None):
    index = rule_index(rules) if index is None else index
    key = ("number", ref) if isinstance(ref, int) else ("name", ref) if isinstance(ref, str) else None
    if key in index:
        return index[key]
    _fail(f"counter refers to an unknown rule {ref!r}", span, "unknown-rule")


# --- outputs ---------------------------------------------------------------------------------


def output_kind(out: ast.OutputVar, ops) -> str:
    shapes = {t.shape for t in out.terms}
    kind = voc.output_kind(shapes)
    if shapes and kind == "sugeno":
        return SUGENO
    if kind is None:
        _fail(f"output {out.name!r} mixes Sugeno and Mamdani terms", out.span, "mixed-output")
    if shapes <= set(voc.PIECEWISE_LINEAR) and ops["aggregation"] in voc.EXACT_AGGREGATIONS and \
            ops["implication"] in voc.EXACT_IMPLICATIONS and out.defuzzifier != voc.TSUKAMOTO \
            and out.grid is None:
        return EXACT
    return GRID


def output_defuzzifier(out, kind, ops):
    if out.defuzzifier is not None and out.defuzzifier not in voc.output_defuzzifiers(kind):
        _fail(f"defuzzifier {out.defuzzifier!r} does not fit output {out.name!r}",
              out.span, "bad-defuzzifier")
    return voc.chosen_defuzzifier(out.defuzzifier, ops["defuzzifier"], kind == SUGENO)


def sugeno_coef(term, n_inputs):
    row = np.zeros(1 + n_inputs)
    if term.shape == "function":
        return row  # its value comes from the output's formulas
    if term.shape == "linear":
        row[: len(term.params)] = term.params
    else:
        row[0] = term.params[0]
    return row


def encode_formula(node, input_index: dict[str, int],
                   output_index: dict[str, int] | None = None) -> tuple:
    """A formula tree as the kernel's static (op, value, args) tuples (formula_ops.py): an
    input as ("var", input index, ()), an earlier output (the checker's rule) as ("out",
    its index, ())."""
    outputs = output_index or {}
    if node.op == "var" and node.value not in input_index:
        return ("out", outputs[node.value], ())
    value = input_index[node.value] if node.op == "var" else node.value
    return (node.op, value, tuple(encode_formula(a, input_index, outputs) for a in node.args))


COMBINE = {"bounded_sum": "bounded_sum", "max": "max"}  # how an aggregation combines; else "sum"


def _formulas(out, input_index, output_index) -> tuple[Formula, ...]:
    try:
        return tuple(Formula(k, encode_formula(parse_formula(t.formula), input_index,
                                               output_index))
                     for k, t in enumerate(out.terms) if t.shape == "function")
    except KeyError as e:  # the checker refuses it; an unchecked ruleset lands here
        _fail(f"a formula of output {out.name!r} reads {e.args[0]!r}, not an input nor "
              "an output declared before it", out.span, "bad-formula")


def lower_output(o, out, ops, conclusions, input_names,
                 output_names=()) -> tuple[Output, OutputParams]:
    """Output o's static node and its numbers."""
    n_inputs = len(input_names)
    input_index = {name: k for k, name in enumerate(input_names)}
    output_index = {name: k for k, name in enumerate(output_names[:o])}
    if out.default is None:
        _fail(f"output {out.name!r} has no default", out.span, "missing-default")
    kind = output_kind(out, ops)
    aggregation = ops["sugeno_aggregation"] if kind == SUGENO else ops["aggregation"]
    fields = {"kind": kind, "defuzzifier": output_defuzzifier(out, kind, ops),
            "hold": out.default == ast.HOLD, "nan": out.default == ast.NAN,
            "resolution": int(out.grid or ops["resolution"]),
            "n_terms": len(out.terms), "conclusions": tuple(conclusions),
            "combine": COMBINE.get(aggregation, "sum"), "aggregation": aggregation}
    if kind == SUGENO:
        tables = OutputParams(coef=np.asarray([sugeno_coef(t, n_inputs) for t in out.terms]))
        fields["formulas"] = _formulas(out, input_index, output_index)
    elif kind == EXACT:
        xs, ys, yl, yr = exact_tables(out.terms)
        tables = OutputParams(xs=xs, ys=ys, yl=yl, yr=yr)
        fields["outer"] = bool(np.any(yl > 0) or np.any(yr > 0))
        if fields["combine"] == "max":
            fields["pairs"] = overlapping_pairs(xs, yl, yr, out.span, out.name)
            fields["cells"] = fast_cells(xs, ys, yl, yr, out.universe.lo, out.universe.hi)
    else:
        groups, tables = group_terms(out.terms)
        fields["groups"] = tuple(TermGroup(shape, tuple(ids)) for shape, ids in groups)
        tables = OutputParams(groups=tuple(tables))
    return Output(**fields), tables


# --- the ruleset -------------------------------------------------------------------------


def lower_activations(blocks) -> tuple[tuple[ActivationBlock, ...], np.ndarray]:
    """The blocks with a method other than general (semantics.md §4.1) and their
    thresholds (first/last: above; threshold: the value compared with; else 0)."""
    static, thresholds, first = [], [], 0
    defaults = voc.ACTIVATION_DEFAULTS
    for b in blocks:
        ids, first = tuple(range(first, first + len(b.rules))), first + len(b.rules)
        a = b.activation
        if a is None or a.method == voc.ACTIVATIONS[0]:
            continue
        count = int(a.count if a.count is not None else defaults["count"])
        comparison = a.comparison or defaults["comparison"]
        static.append(ActivationBlock(a.method, ids, count, comparison))
        if a.method == "threshold":
            thresholds.append(a.value if a.value is not None else defaults["value"])
        else:
            thresholds.append(a.above if a.above is not None else defaults["above"])
    return tuple(static), np.asarray(thresholds, dtype=np.float64)


def _scale(var):
    return [var.scale.lo, var.scale.hi] if var.scale is not None else [np.nan, np.nan]


def lower(ruleset: ast.RuleSet) -> IR:
    rs = with_formula_keys(expand(ruleset))
    ops = operators(rs)
    rules = rs.rules
    in_terms = [(v_i, t) for v_i, v in enumerate(rs.inputs) for t in v.terms]
    term_index = {(rs.inputs[v].name, t.name): i for i, (v, t) in enumerate(in_terms)}
    names = _Names(rs, term_index)
    groups, tables = group_terms([t for _, t in in_terms])
    in_groups = tuple(InputGroup(shape, tuple(ids), tuple(in_terms[i][0] for i in ids))
                      for shape, ids in groups)

    premises = tuple(lower_expr(r.premise, names) for r in rules)
    fact_rules = [[] for _ in rs.facts]
    event_rules = [[] for _ in rs.events]
    out_concl = [[] for _ in rs.outputs]
    hedged_rows = []  # rows after the rules' own, one per hedged conclusion
    out_term_ids = [{} for _ in rs.outputs]  # name -> first term with it, like list.index
    for o, out in enumerate(rs.outputs):
        for t, term in enumerate(out.terms):
            out_term_ids[o].setdefault(term.name, t)
    for r, rule in enumerate(rules):
        for c in rule.conclusions:
            if c.target in names.outputs and c.term is not None:
                terms = out_term_ids[names.outputs[c.target]]
                if c.term not in terms:
                    _fail(f"unknown term {c.target}.{c.term}", c.span, "unknown-term")
                row = r
                if c.hedges:  # a hedged conclusion reads its own row of strengths
                    row = len(rules) + len(hedged_rows)
                    hedged_rows.append(HedgedRow(r, tuple(c.hedges)))
                out_concl[names.outputs[c.target]].append((row, terms[c.term]))
            elif c.target in names.facts:
                fact_rules[names.facts[c.target]].append(r)
            elif c.target in names.events:
                event_rules[names.events[c.target]].append(r)
            else:
                _fail(f"conclusion {c.target!r} is not an output, fact or event", c.span,
                      "unknown-target")
    levels = rule_levels(premises, fact_rules, rules)
    by_level, facts_after = schedule(levels, fact_rules)
    index = rule_index(rules)
    counters = tuple(Counter(find_rule(c.rule, rules, c.span, index),
                             None if c.reset is None else lower_expr(c.reset, names))
                     for c in rs.counters)

    lowered = [lower_output(o, out, ops, out_concl[o], [v.name for v in rs.inputs],
                            [v.name for v in rs.outputs])
               for o, out in enumerate(rs.outputs)]
    outputs = [node for node, _ in lowered]
    activations, activation_thr = lower_activations(rs.blocks)
    params = Params(
        in_lo=[v.universe.lo for v in rs.inputs], in_hi=[v.universe.hi for v in rs.inputs],
        in_terms=tuple(tables),
        weights=[1.0 if r.weight is None else r.weight for r in rules],
        event_thr=[e.threshold for e in rs.events],
        counter_thr=[c.threshold for c in rs.counters],
        counter_rearm=[c.threshold if c.rearm is None else c.rearm for c in rs.counters],
        counter_gap=[c.gap or 0 for c in rs.counters],
        counter_repeat=[c.repeat or 0 for c in rs.counters],
        activation_thr=activation_thr,
        out_lo=[v.universe.lo for v in rs.outputs], out_hi=[v.universe.hi for v in rs.outputs],
        out_default=[(v.universe.lo + v.universe.hi) / 2
                     if v.default in (ast.HOLD, ast.NAN) else float(v.default)
                     for v in rs.outputs],
        outputs=tuple(op for _, op in lowered))
    params = map_params(lambda v: np.asarray(v, dtype=np.float64), params)
    static = Static(
        ops=Ops(ops["and"], ops["or"], ops["implication"], ops["aggregation"]),
        in_groups=in_groups, premises=premises,
        order=tuple(sorted(range(len(rules)), key=lambda r: (levels[r], r))),
        levels=by_level, facts_after=facts_after, fact_rules=tuple(map(tuple, fact_rules)),
        event_rules=tuple(map(tuple, event_rules)), counters=counters,
        hedged_rows=tuple(hedged_rows), activations=activations, outputs=tuple(outputs))
    ir = IR(
        name=rs.name, static=static, params=params,
        input_names=tuple(v.name for v in rs.inputs),
        output_names=tuple(v.name for v in rs.outputs),
        input_term_names=tuple(f"{rs.inputs[v].name}.{t.name}" for v, t in in_terms),
        output_term_names=tuple(tuple(t.name for t in v.terms) for v in rs.outputs),
        rule_labels=tuple(r.label for r in rules),
        fact_names=tuple(f.name for f in rs.facts),
        event_names=tuple(e.name for e in rs.events),
        counter_names=tuple(c.name for c in rs.counters),
        input_scale=np.asarray([_scale(v) for v in rs.inputs], dtype=np.float64).reshape(-1, 2),
        output_scale=np.asarray([_scale(v) for v in rs.outputs], dtype=np.float64).reshape(-1, 2),
        input_units=tuple(v.unit for v in rs.inputs),
        output_units=tuple(v.unit for v in rs.outputs),
        signature=signature_of(rs),
    )
    return ir.validate()


def refresh_structure(ir: IR, params: Params) -> Static:
    """The static structure for new numbers: only the exact max outputs' crossing pairs,
    cells and outer flag can change (they depend on which supports overlap)."""
    outputs = list(ir.static.outputs)
    for o, out in enumerate(outputs):
        if out.kind == EXACT and out.combine == "max":
            op = params.outputs[o]
            xs, ys, yl, yr = (np.asarray(t) for t in (op.xs, op.ys, op.yl, op.yr))
            lo, hi = float(params.out_lo[o]), float(params.out_hi[o])
            outputs[o] = dataclasses.replace(
                out, pairs=overlapping_pairs(xs, yl, yr), cells=fast_cells(xs, ys, yl, yr, lo, hi),
                outer=bool(np.any(yl > 0) or np.any(yr > 0)) or out.outer)
    return dataclasses.replace(ir.static, outputs=tuple(outputs))
