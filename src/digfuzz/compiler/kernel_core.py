"""The kernel's core: one tick of a lowered ruleset over a batch, in plain jax.

This file, with norms.py, membership.py, exact.py and defuzz.py, is copied verbatim into
standalone modules (module.py), so it imports only numpy and jax; the sibling imports
below are marked `# core-import` and dropped when the files are concatenated.

`static` is the ruleset's structure, a frozen static.Static (static.py, also a core file);
`params` holds every number, a params.Params pytree of arrays (params.py, also a core
file). `make_step(static)` returns `step(params, state, x) -> (State, outputs, Trace)`
(the typed pytrees of contract/kernel_state.py, also a core file); jitting it with params
as an argument means new numbers never retrace.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .defuzz import grid_defuzzify, midpoint_grid, sugeno  # core-import
from .exact import (ExactSpec, cell_defuzzify, cell_intervals, defuzzify,  # core-import
                    intervals, sampled_set)  # core-import
from ..contract.kernel_state import State, Trace  # core-import
from .formula_ops import eval_formula  # core-import
from .membership import (INVERSE_FUNCTIONS, SHAPE_FUNCTIONS, apply_hedges,  # core-import
                         to_local)  # core-import
from .norms import IMPLICATIONS, S_NORMS, T_NORMS, fold, fold_axis  # core-import
from .static import (EXACT, GRID, SUGENO, And, CounterCmp, FactIs, Is, IsAny,  # core-import
                     Not, transform)  # core-import

from .status import CLAMPED, NO_RULE_FIRED, SENSOR_FAULT  # core-import

RESET_THRESHOLD = 0.5  # vocabulary.RESET_THRESHOLD: a core file imports no dsl (a test keeps them equal)
# state "since": ticks since a counter last counted, saturating here; it also means "no
# gap running" (at the start and after a reset), since every allowed gap is far below it.
SINCE_NONE = int(np.iinfo(np.int32).max)


def initial_state(static, batch, params, dtype):
    n_c, n_o = len(static.counters), len(static.outputs)
    mid = (params.out_lo + params.out_hi) / 2
    return State(counts=jnp.zeros((batch, n_c), jnp.int32), prev=jnp.zeros((batch, n_c), dtype),
                 since=jnp.full((batch, n_c), SINCE_NONE, jnp.int32),
                 hold=jnp.broadcast_to(jnp.asarray(mid, dtype), (batch, n_o)))


# --- inputs (internally the batch is the last axis: rows of a table are contiguous) -------


def check_inputs(x, lo, hi):
    """(clamped x, faulted rows, clamped rows): faults are rows with a non-finite input."""
    finite = jnp.isfinite(x)
    faulted = ~jnp.all(finite, axis=1)
    safe = jnp.where(finite, x, lo)
    clamped = jnp.any(finite & ((x < lo) | (x > hi)), axis=1) & ~faulted
    return jnp.clip(safe, lo, hi), faulted, clamped


def fuzzify(static, params, xt):
    """Every input term's degree from xt (n_inputs, N): (n_input_terms, N), IR term order."""
    rows, order = [], []
    for g, group in enumerate(static.in_groups):
        xs = xt[np.asarray(group.inputs, dtype=np.int32)]
        rows.append(SHAPE_FUNCTIONS[group.shape](xs, params.in_terms[g][:, None, :]))
        order.extend(group.terms)
    if not rows:
        return jnp.zeros((0, xt.shape[1]), xt.dtype)
    mu = jnp.concatenate(rows, axis=0)
    if order == list(range(len(order))):
        return mu
    return mu[np.argsort(np.asarray(order, dtype=np.int64))]


# --- premises: expressions with the same structure are evaluated together ------------------


def _shape_of(node, parts):
    """A premise node's structure without its indices (static.transform's visit)."""
    if isinstance(node, (Is, IsAny)):
        return (type(node), node.hedges)
    if isinstance(node, CounterCmp):
        return (CounterCmp, node.op)
    return (type(node), parts)


def signature(premise):
    """What premises evaluated together share: node types, hedges, comparisons."""
    return transform(premise, _shape_of)


_COMPARE = {
    ">=": jnp.greater_equal, ">": jnp.greater, "<=": jnp.less_equal,
    "<": jnp.less, "==": jnp.equal, "!=": jnp.not_equal,
}


def eval_premises(premises, env):
    """Degrees of same-structure premises, (len(premises), N); env has mu, facts, counts, ops."""
    first = premises[0]
    mu = env["mu"]
    if isinstance(first, Is):
        return apply_hedges(first.hedges,
                            mu[np.asarray([p.term for p in premises], dtype=np.int32)])
    if isinstance(first, IsAny):
        return apply_hedges(first.hedges, jnp.ones((len(premises), mu.shape[1]), mu.dtype))
    if isinstance(first, FactIs):
        return jnp.stack([env["facts"][p.fact] for p in premises], axis=0)
    if isinstance(first, CounterCmp):
        counts = env["counts"][np.asarray([p.counter for p in premises], dtype=np.int32)]
        value = np.asarray([p.value for p in premises], dtype=np.int32)[:, None]
        return _COMPARE[first.op](counts, value).astype(mu.dtype)
    if isinstance(first, Not):
        return 1 - eval_premises([p.operand for p in premises], env)
    norm = T_NORMS[env["ops"].conjunction] if isinstance(first, And) else \
        S_NORMS[env["ops"].disjunction]
    parts = [eval_premises([p.operands[k] for p in premises], env)
             for k in range(len(first.operands))]
    return fold(norm, parts, None)


def eval_level(items, env):
    """Degrees of the premises `items` ((id, premise) pairs), grouped by structure:
    [(ids, (len(ids), N) block)]."""
    groups: dict = {}
    for i, premise in items:
        groups.setdefault(signature(premise), []).append((i, premise))
    return [([i for i, _ in members], eval_premises([p for _, p in members], env))
            for members in groups.values()]


class Rows:
    """Rows of several (ids, block) pieces, looked up by id without slicing them all."""

    def __init__(self):
        self.where: dict = {}
        self.blocks: list = []

    def add(self, ids, block):
        for k, i in enumerate(ids):
            self.where[i] = (len(self.blocks), k)
        self.blocks.append((ids, block))

    def __getitem__(self, i):
        b, k = self.where[i]
        return self.blocks[b][1][k]

    def matrix(self, n_ids, n, dtype):
        """All rows in id order: one concatenation and one permutation."""
        if not self.blocks:
            return jnp.zeros((n_ids, n), dtype)
        order = [i for ids, _ in self.blocks for i in ids]
        full = jnp.concatenate([b for _, b in self.blocks], axis=0)
        if order == list(range(n_ids)):
            return full
        return full[np.argsort(np.asarray(order, dtype=np.int64))]


def aggregate(static, alpha_rows, rule_ids, zero):
    """S_agg of the strengths of `rule_ids` in rule order (0 when none)."""
    rows = [alpha_rows[r] for r in sorted(rule_ids)]
    return fold(S_NORMS[static.ops.aggregation], rows, zero)


def run_rules(static, params, mu, counts):
    """Firing strengths (n_rules, N) in rule order, fact degrees, counter-reset degrees."""
    n = mu.shape[1]
    zero = jnp.zeros((n,), mu.dtype)
    env = {"mu": mu, "facts": {}, "counts": counts, "ops": static.ops}
    alpha_rows = Rows()
    for f, rules in enumerate(static.fact_rules):
        if not rules:  # a fact no rule concludes has degree 0
            env["facts"][f] = zero
    weights = params.weights
    for level, fact_ids in zip(static.levels, static.facts_after):
        for ids, block in eval_level([(r, static.premises[r]) for r in level], env):
            alpha_rows.add(ids, block * weights[np.asarray(ids, dtype=np.int32)][:, None])
        for f in fact_ids:
            env["facts"][f] = aggregate(static, alpha_rows, static.fact_rules[f], zero)
    resets = Rows()  # by counter index
    for ids, block in eval_level([(c, counter.reset) for c, counter in enumerate(static.counters)
                                  if counter.reset is not None], env):
        resets.add(ids, block)
    alpha = alpha_rows.matrix(static.n_rules, n, mu.dtype)
    facts = [env["facts"][f] for f in range(len(static.fact_rules))]
    return alpha, facts, resets


# --- activation methods (§4.1): which rules of a block are triggered, per row ---------------


def _rank(d, before):
    """Per rule (B, N), how many rules of the block come before it: before(d_j, d_i) or a
    tie with an earlier rule j."""
    i = np.arange(d.shape[0])
    earlier = jnp.asarray(i[None, :] < i[:, None])[:, :, None]  # [i, j]: j before i
    dj, di = d[None, :, :], d[:, None, :]
    return jnp.sum(before(dj, di) | ((dj == di) & earlier), axis=1)


def triggered_in_block(method, d, count, thr, compare):
    """(strengths, triggered) of one block's rules d (B, N) under its method."""
    live = d > 0
    if method == "proportional":
        total = jnp.sum(jnp.where(live, d, 0), axis=0)
        return jnp.where(live, d / jnp.where(total > 0, total, 1), 0), live
    if method == "threshold":
        on = _COMPARE[compare](d, thr)
    elif method in ("first", "last"):
        on = live & (d >= thr)
        c = on.astype(jnp.int32)
        seen = jnp.cumsum(c, axis=0) if method == "first" else jnp.cumsum(c[::-1], axis=0)[::-1]
        on = on & (seen - c < count)
    elif method == "highest":
        on = live & (_rank(d, lambda dj, di: dj > di) < count)
    else:  # lowest: among the rules with a positive strength
        on = live & (_rank(d, lambda dj, di: (dj < di) & (dj > 0)) < count)
    return jnp.where(on, d, 0), on


def activate(static, params, alpha, live):
    """(strengths, triggered) of every rule, (R, N) each: a general block triggers every
    rule of a live row; the others by their method."""
    triggered = jnp.broadcast_to(live[None, :], alpha.shape)
    for k, block in enumerate(static.activations):
        idx = np.asarray(block.rules, dtype=np.int32)
        if not len(idx):
            continue
        a, on = triggered_in_block(block.method, alpha[idx], block.count,
                                   params.activation_thr[k], block.comparison)
        on = on & live[None, :]
        alpha = alpha.at[idx].set(jnp.where(on, a, 0))
        triggered = triggered.at[idx].set(on)
    return alpha, triggered


# --- outputs -------------------------------------------------------------------------------


def conclusion_strengths(static, alpha, triggered):
    """The rows output conclusions read: the rules' strengths (R, N), then one row per
    hedged conclusion, its hedges applied to its rule's strength where the rule triggered."""
    rows = static.hedged_rows
    if not rows:
        return alpha
    rule = np.asarray([row.rule for row in rows], dtype=np.int32)
    hedged = [apply_hedges(row.hedges, alpha[row.rule]) for row in rows]
    return jnp.concatenate([alpha, jnp.where(triggered[rule], jnp.stack(hedged), 0)], axis=0)



def term_strengths(out, alpha, aggregation):
    """Per output term, the aggregation of its conclusions' strengths: alpha (R, N) -> (T, N)."""
    n_terms = out.n_terms
    table = [[r for r, t in out.conclusions if t == k] for k in range(n_terms)]
    width = max([len(row) for row in table] + [1])
    pad = alpha.shape[0]  # index of an all-zero row
    idx = np.asarray([row + [pad] * (width - len(row)) for row in table], dtype=np.int32)
    padded = jnp.concatenate([alpha, jnp.zeros_like(alpha[:1])], axis=0)
    return fold_axis(aggregation, S_NORMS, padded[idx], axis=1)


def exact_pieces(out, alpha, aggregation, implication):
    """(piece term indices, strengths (N, P)): one piece per term unless min-implication
    sums; alpha is (R, N)."""
    if aggregation == "max" or implication == "product":
        agg = "max" if aggregation == "max" else "unbounded_sum"
        return np.arange(out.n_terms, dtype=np.int32), term_strengths(out, alpha, agg).T
    terms = np.asarray([t for _, t in out.conclusions], dtype=np.int32)
    rules = np.asarray([r for r, _ in out.conclusions], dtype=np.int32)
    return terms, alpha[rules].T


def grid_set(out, o, params, alpha, ops, grid, origin):
    """The aggregated set on the grid: (N, G); alpha (R, N); grid and the terms' positions
    relative to `origin`."""
    mu_t = jnp.zeros((out.n_terms, grid.shape[0]), grid.dtype)
    for g, group in enumerate(out.groups):
        table = to_local(group.shape, params.outputs[o].groups[g], origin)
        vals = SHAPE_FUNCTIONS[group.shape](grid[None, :], table[:, None, :])
        mu_t = mu_t.at[np.asarray(group.terms, dtype=np.int32)].set(vals)
    imp, agg = IMPLICATIONS[ops.implication], ops.aggregation
    if agg == "max":
        beta = term_strengths(out, alpha, "max").T
        return jnp.max(imp(beta[:, :, None], mu_t[None]), axis=1)
    concl = [imp(alpha[r][:, None], mu_t[t][None]) for r, t in sorted(out.conclusions)]
    if not concl:
        return jnp.zeros((alpha.shape[1], grid.shape[0]), grid.dtype)
    if agg in ("normalized_sum", "unbounded_sum", "bounded_sum"):
        total = sum(concl[1:], concl[0])
        if agg == "bounded_sum":
            return jnp.minimum(1, total)
        if agg == "normalized_sum":
            return total / jnp.maximum(1, jnp.max(total, axis=-1, keepdims=True))
        return total
    return fold(S_NORMS[agg], concl, None)


def tsukamoto(out, o, params, alpha, origin):
    """(value, fires) of a Tsukamoto output (§5.4): sum_r a_r z_r / sum_r a_r over the rules
    that fire, z_r the concluded term's inverse at a_r, in coordinates relative to `origin`."""
    where = {t: (g, row) for g, group in enumerate(out.groups) for row, t in enumerate(group.terms)}
    num = den = jnp.zeros(alpha.shape[1:], alpha.dtype)
    for r, t in sorted(out.conclusions):
        g, row = where[t]
        shape = out.groups[g].shape
        p = to_local(shape, params.outputs[o].groups[g][row], origin)
        a = alpha[r]
        live = a > 0
        z = INVERSE_FUNCTIONS[shape](jnp.where(live, a, 1), p)
        num = num + jnp.where(live, a * z, 0)
        den = den + jnp.where(live, a, 0)
    fires = den > 0
    return origin + num / jnp.where(fires, den, 1), fires


def local_terms(params, o, origin):
    """Output o's piecewise-linear term tables (xs, ys, yl, yr) with xs relative to origin."""
    op = params.outputs[o]
    return op.xs - origin, op.ys, op.yl, op.yr


def to_universe(value, lo, hi):
    """A defuzzified value in local coordinates back on [lo, hi] (§5.3)."""
    return jnp.clip(lo + value, lo, hi)


def eval_output(out, o, params, alpha, xc, ops, trace_sets, earlier=()):
    """(value, fires, traced set or None) of output o; alpha (R, N), xc (N, n_inputs),
    earlier the final values of outputs 0..o-1 in this tick (what its formulas may read).
    Mamdani sets are built and defuzzified in the output's local coordinates y - lo, so
    float32 rounding is relative to the universe's width wherever it lies (§5.3)."""
    lo, hi = params.out_lo[o], params.out_hi[o]
    width = hi - lo
    zero = jnp.zeros_like(lo)
    method = out.defuzzifier
    if out.kind == SUGENO:
        w = term_strengths(out, alpha, out.aggregation).T
        z = {f.term: eval_formula(f.tree, xc, earlier) for f in out.formulas}
        value, fires = sugeno(w, params.outputs[o].coef, xc, method, lo, hi, z)
        return value, fires, None
    if method == "tsukamoto":
        value, fires = tsukamoto(out, o, params, alpha, lo)
        return jnp.where(fires, value, (lo + hi) / 2), fires, None
    dtype = alpha.dtype
    grid = midpoint_grid(zero, width, out.resolution, dtype) if (
        trace_sets or out.kind == GRID) else None
    if out.kind == GRID:
        mu = grid_set(out, o, params, alpha, ops, grid, lo)
        value, fires = grid_defuzzify(mu, grid, method, zero, width)
        return to_universe(value, lo, hi), fires, (mu, lo + grid) if trace_sets else None
    terms = local_terms(params, o, lo)
    piece_term, strength = exact_pieces(out, alpha, ops.aggregation, ops.implication)
    spec = ExactSpec(ops.implication, out.combine, out.pairs, out.outer, ops.aggregation,
                     out.cells)
    if out.cells is not None:  # max aggregation: the per-cell fast path
        iv = cell_intervals(terms, strength.T, spec, zero, width)
    else:
        iv = intervals(terms, piece_term, strength, spec, zero, width)
    value, fires = defuzzify(iv, method, zero, width)
    traced = None
    if trace_sets:
        rows = jnp.broadcast_to(grid, (alpha.shape[1], grid.shape[0]))
        traced = (sampled_set(rows, terms, piece_term, strength, spec, iv), lo + grid)
    return to_universe(value, lo, hi), fires, traced


def eval_cell_groups(static, params, alpha):
    """Outputs on the max-aggregation fast path that share a cell layout and defuzzifier,
    evaluated together (vmapped over outputs): {output: (value, fires)}."""
    groups: dict = {}
    for o, out in enumerate(static.outputs):
        if out.kind == EXACT and out.cells is not None:
            key = (out.cells, out.defuzzifier, params.outputs[o].xs.shape)
            groups.setdefault(key, []).append(o)
    implication = static.ops.implication
    result = {}
    for members in groups.values():
        out0 = static.outputs[members[0]]
        spec = ExactSpec(implication, cells=out0.cells)
        method = out0.defuzzifier
        lo = params.out_lo[np.asarray(members, dtype=np.int32)]
        hi = params.out_hi[np.asarray(members, dtype=np.int32)]
        terms = tuple(jnp.stack(parts) for parts in zip(*(
            local_terms(params, o, lo[k]) for k, o in enumerate(members))))
        beta = jnp.stack([term_strengths(static.outputs[o], alpha, "max") for o in members])

        def one(terms, beta, width, spec=spec, method=method):  # local coordinates (§5.3)
            return cell_defuzzify(terms, beta, spec, jnp.zeros_like(width), width, method)

        values, fires = jax.vmap(one)(terms, beta, hi - lo)
        for k, o in enumerate(members):
            result[o] = (to_universe(values[k], lo[k], hi[k]), fires[k])
    return result


# --- one tick ----------------------------------------------------------------------------


def counters_update(static, params, state, alpha, resets, live):
    """(counts, prev, since) after this tick (§6); rows not live keep all three."""
    if not static.counters:
        return state.counts, state.prev, state.since
    rule = np.asarray([c.rule for c in static.counters], dtype=np.int32)
    strength = alpha[rule].T
    thr = params.counter_thr
    rearm = params.counter_rearm
    # §6: the armed flag is stored as prev < T; an edge disarms until the rule is below R
    armed = state.prev < thr
    rising = armed & (thr <= strength)
    below = strength < rearm
    armed = jnp.where(rising, below, armed | below)
    stored = jnp.where(armed, strength, jnp.maximum(strength, thr))
    # an edge inside the gap is consumed (disarmed above) but not counted
    since = jnp.minimum(state.since, SINCE_NONE - 1) + 1
    # a rule held on (not re-armed since its last count) counts again every `repeat` ticks
    repeat = params.counter_repeat.astype(jnp.int32)  # whole numbers (IR.validate)
    held = ~(state.prev < thr) & (thr <= strength) & (state.since < SINCE_NONE)
    again = held & (repeat > 0) & (since >= repeat)
    counted = (rising & (since >= params.counter_gap.astype(jnp.int32))) | again
    since = jnp.where(counted, 0, since)
    reset_cols = [resets[c] >= RESET_THRESHOLD if counter.reset is not None
                  else jnp.zeros_like(live) for c, counter in enumerate(static.counters)]
    reset = jnp.stack(reset_cols, axis=1)
    counts = jnp.where(reset, 0, state.counts + counted.astype(jnp.int32))
    since = jnp.where(reset, SINCE_NONE, since)  # a reset ends the gap
    keep = ~live[:, None]
    return (jnp.where(keep, state.counts, counts), jnp.where(keep, state.prev, stored),
            jnp.where(keep, state.since, since))


def events_raised(static, params, alpha_cols, zero):
    cols = [aggregate(static, alpha_cols, rules, zero) for rules in static.event_rules]
    if not cols:
        return jnp.zeros((zero.shape[0], 0), bool)
    return jnp.stack(cols, axis=1) >= params.event_thr


def make_step(static, trace_sets=False):
    """step(params, state, x) -> (State, outputs (N, n_outputs), Trace) for x (N, n_inputs);
    Trace.sets, with trace_sets, maps output index -> (mu, grid)."""

    def step(params, state, x):
        dtype = params.in_lo.dtype
        x = jnp.asarray(x, dtype)
        xc, faulted, clamped = check_inputs(x, params.in_lo, params.in_hi)
        live = ~faulted
        mu = fuzzify(static, params, xc.T)
        alpha, facts, resets = run_rules(static, params, mu, state.counts.T)
        alpha = jnp.where(live[None, :], alpha, 0)  # (n_rules, N), batch last
        alpha, triggered = activate(static, params, alpha, live)
        alpha_cols = {r: alpha[r] for rules in static.event_rules for r in rules}
        zero = jnp.zeros((x.shape[0],), dtype)
        facts = [jnp.where(live, f, 0) for f in facts]
        events = events_raised(static, params, alpha_cols, zero)
        counts, prev, since = counters_update(static, params, state, alpha, resets, live)
        strengths = conclusion_strengths(static, alpha, triggered)
        values, statuses, sets = [], [], {}
        batched = {} if trace_sets else eval_cell_groups(static, params, strengths)
        for o, out in enumerate(static.outputs):
            if o in batched:
                value, fires = batched[o]
                traced = None
            else:
                value, fires, traced = eval_output(out, o, params, strengths, xc,
                                                   static.ops, trace_sets, tuple(values))
            fallback = state.hold[:, o] if out.hold else \
                jnp.asarray(jnp.nan, dtype) if out.nan else params.out_default[o]
            ok = fires & live
            values.append(jnp.where(ok, value, fallback))
            statuses.append(jnp.where(ok, 0, NO_RULE_FIRED) + jnp.where(faulted, SENSOR_FAULT, 0)
                            + jnp.where(clamped, CLAMPED, 0))
            if traced is not None:
                sets[o] = traced
        outputs = jnp.stack(values, axis=1) if values else jnp.zeros((x.shape[0], 0), dtype)
        hold = jnp.where(live[:, None], outputs, state.hold)
        trace = Trace(
            rules=alpha.T,
            facts=jnp.stack(facts, axis=1) if facts else jnp.zeros((x.shape[0], 0), dtype),
            events=events,
            counters=counts,
            status=(jnp.stack(statuses, axis=1) if statuses else
                    jnp.zeros((x.shape[0], 0), jnp.int32)).astype(jnp.int32),
            sets=sets if trace_sets else None)
        return State(counts, prev, since, hold), outputs, trace

    return step
