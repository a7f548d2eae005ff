"""Differential tests: the JAX kernel against the plain-Python reference interpreter.

Compiling a kernel costs seconds, so the rulesets come from a fixed pool, drawn once
from ``tests.strategies`` with a derandomised hypothesis run, and each kernel is
compiled once; hypothesis then draws (pool ruleset, batch of input rows) examples.
float64 must agree within 1e-9 of the output's range; float32 within the error bound of
docs/semantics.md §5.3 (`float32_bound`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from digfuzz.compiler import reference as ref
from digfuzz.dsl import ast
from digfuzz.compiler import reference_defuzz as rd
from digfuzz.compiler.kernel_core import SINCE_NONE
from tests.profile import examples
from tests.strategies import drawn, drawn_rulesets, input_rows, map_floats, rows_to_array

compiler = pytest.importorskip("digfuzz.compiler")
EXAMPLES = examples(200)
ROWS = 20

# (strategy options, how many rulesets): the pool mixes what the kernel does differently.
POOL_SPEC = [
    ({}, 2),
    ({"mamdani_only": True, "piecewise_linear_only": True, "stateful": False}, 3),
    ({"mamdani_only": True, "stateful": False}, 2),
    ({"sugeno_only": True}, 1),
    ({"min_rules": 3, "max_depth": 3}, 2),
    ({"min_counters": 2, "min_rules": 3}, 2),  # counters (and re-arm levels) over tick sequences
]


POOL = [rs for options, n in POOL_SPEC for rs in drawn_rulesets(options, n)]
STATEFUL_POOL = [k for k, rs in enumerate(POOL) if rs.counters or any(
    o.default == "hold" for o in rs.outputs)]
GAP_TICKS, GAP_ROWS = (12, 16), 4


def gap_sequences(rs):
    """Ticks for rs, each one of a palette of two or three batches, so that situations
    recur as in a contact (high, low, high...) and edges come often."""
    palette = st.lists(input_rows(rs, GAP_ROWS, allow_nonfinite=True), min_size=2, max_size=3)
    return palette.flatmap(lambda batches: st.lists(
        st.sampled_from(batches), min_size=GAP_TICKS[0], max_size=GAP_TICKS[1]))


def reference_counts(rs, ticks) -> list[list[list[int]]]:
    """Per tick, per row, the counts the reference reaches."""
    states, out = [None] * len(ticks[0]), []
    for rows in ticks:
        results = [ref.evaluate(rs, row, s) for row, s in zip(rows, states)]
        states = [r[0] for r in results]
        out.append([r[2]["counters"] for r in results])
    return out


def without_gaps(rs):
    return dataclasses.replace(rs, counters=tuple(
        dataclasses.replace(c, gap=None) for c in rs.counters))


def held_back(rs, ticks) -> bool:
    """Whether a gap held an edge back: the counts differ from those without the gaps."""
    return reference_counts(rs, ticks) != reference_counts(without_gaps(rs), ticks)


def draw_gap_pool(n: int, candidates: int = 40, tries: int = 8, hits: int = 2) -> list:
    """n rulesets whose counters (gaps of 3 to 6 ticks: shorter ones never hold an edge
    back, edges being two ticks apart at least) have gaps that matter. Drawn counters are
    often inert (a rule that cannot reach its threshold, a reset that holds every tick), so
    a candidate is kept once a gap changes the counts of `hits` of `tries` drawn sequences
    and some counter counts twice in `hits` of them (counts after a gap); the first draw, the
    strategy's minimal example, is skipped. Which candidates come out
    depends on the strategies' code (a new reserved word shifts every later draw), so there
    are enough of them that two with teeth are found whatever the shift (it stops at n)."""
    pool: list = []
    for rs in drawn_rulesets({"min_counters": 2, "min_rules": 3, "gaps": (3, 6)},
                             candidates + 1)[1:]:
        found = twice = 0
        for ticks in drawn(gap_sequences(rs), tries):
            found += held_back(rs, ticks)
            twice += any(c >= 2 for tick in reference_counts(rs, ticks) for row in tick
                         for c in row)
            if found >= hits and twice >= hits:
                pool.append(rs)
                break
        if len(pool) == n:
            break
    return pool


GAP_POOL = draw_gap_pool(2)


def rounded_to_float32(node):
    """The same AST with every float rounded to float32, as the float32 kernel stores it."""
    return map_floats(node, lambda x: float(np.float32(x)))


@functools.lru_cache(maxsize=None)
def pool32(index: int):
    return rounded_to_float32(POOL[index])


@functools.lru_cache(maxsize=None)
def kernel(index: int, dtype: str):
    return compiler.compile_ruleset(POOL[index], dtype=dtype)


def examples(indices, n_rows=ROWS, nonfinite=True):
    return st.sampled_from(indices).flatmap(
        lambda i: st.tuples(st.just(i), input_rows(POOL[i], n_rows, allow_nonfinite=nonfinite)))


def _widths(rs):
    return {v.name: v.universe.hi - v.universe.lo for v in rs.outputs}


def _close(a: float, b: float, tol: float) -> bool:
    return math.isfinite(a) and abs(a - b) <= tol


EPS32 = float(np.finfo(np.float32).eps)
# docs/semantics.md §5.3: the float32 error, in units of eps32 times the output's scale.
FLOAT32_ULPS = 16
# hedges with a square root, whose slope is unbounded at one end (seldom near 1, somewhat
# and seldom near 0): a degree's rounding d moves them by up to sqrt(d) (§5.3)
SQRT_HEDGES = frozenset({"somewhat", "seldom"})


def _hedges(expr) -> set[str]:
    """Every hedge an expression uses."""
    if isinstance(expr, ast.Is):
        return set(expr.hedges)
    inner = getattr(expr, "operands", None) or ([expr.operand] if isinstance(expr, ast.Not) else [])
    return set().union(*map(_hedges, inner)) if inner else set()


def strength_error(rs) -> float:
    """How far float32 rounding may move a rule strength (§5.3): FLOAT32_ULPS eps32, or its
    square root where a premise takes a square-root hedge."""
    used = set().union(*(_hedges(r.premise) for r in rs.rules)) if rs.rules else set()
    linear = FLOAT32_ULPS * EPS32
    return math.sqrt(linear) if used & SQRT_HEDGES else linear


def _concluding(rs, r_trace, name) -> list[float]:
    return [a for rule, a in zip(rs.rules, r_trace["rules"])
            if any(c.target == name for c in rule.conclusions)]


def _sugeno_spread(rs, row, out) -> float:
    """The largest magnitude a Sugeno output's average is taken over: |c0 - lo| plus every
    |c_i x_i| of a linear term (the sums the kernel rounds)."""
    lo, spread = out.universe.lo, 0.0
    for t in out.terms:
        if t.shape == "linear":
            parts = [abs(t.params[0] - lo)] + [abs(c * row[v.name]) for c, v in
                                               zip(t.params[1:], rs.inputs)]
        else:
            parts = [abs(t.params[0] - lo)]
        spread = max(spread, math.fsum(parts))
    return spread


def float32_bound(rs, row, name, r_value, r_trace) -> float:
    """How far the float32 kernel may be from the float64 reference on the same float32
    inputs and parameters (§5.3): a strength's error (strength_error) of the output's scale (its width, or
    for a Sugeno output the magnitude of what it averages), divided by the strongest rule
    concluding it (a strength's rounding moves the value by about eps32 * width / alpha),
    plus one float32 step of the value itself (its representation)."""
    out = next(o for o in rs.outputs if o.name == name)
    scale = out.universe.hi - out.universe.lo
    if out.terms and all(t.shape in ("constant", "linear", "singleton") for t in out.terms):
        scale = max(scale, _sugeno_spread(rs, row, out))
    alpha = max(_concluding(rs, r_trace, name), default=1.0)
    step = float(np.spacing(np.float32(abs(r_value))))
    return strength_error(rs) * scale / min(1.0, max(alpha, FLOAT32_FIRING_FLOOR)) + step


MAXIMA = ("mean_of_maximum", "smallest_of_maximum", "largest_of_maximum")


# The kernel's maxima count degrees within 256 eps of the top as tied (exact.py _maxima),
# the reference within 1e-12: in float32 two plateaus that close are one maximum.
KERNEL_TIE32 = 256 * EPS32


def _near_tie(rs, row, name, kv, rv, r_trace) -> bool:
    """A maxima defuzzifier jumps between near-equal maxima: accept the kernel's answer when
    μ_Y there is within the kernel's tie tolerance of μ_Y at the reference's answer, or when
    the reference with that tolerance gives it (float32 cannot split the tie)."""
    op = next(o for o in ref.prepare(rs).outputs if o.var.name == name)
    if op.sugeno or op.defuzzifier not in MAXIMA or not math.isfinite(kv):
        return False
    mu = ref.output_membership(rs, row, name)
    top = mu(rv)
    if mu(kv) >= top - KERNEL_TIE32 * max(1.0, top):
        return True
    with mock.patch.object(rd, "TIE", KERNEL_TIE32):
        tied = ref.evaluate(rs, row)[1][name]
    return _close(kv, tied, float32_bound(rs, row, name, tied, r_trace))


# Below this, whether an output fires at all is decided by float32 rounding (eps ~1.2e-7,
# and t-norms of such values underflow): the no-rule-fired jump is then not a kernel error.
FLOAT32_FIRING_FLOOR = 1e-6


def _firing_undecidable(rs, r_trace, name, k_status, r_status) -> bool:
    """The kernel and reference disagree only on *whether* the output fired, and every
    rule concluding it fired with a strength float32 cannot tell from zero."""
    if (k_status & 1) == (r_status & 1):
        return False
    return max(_concluding(rs, r_trace, name), default=0.0) < FLOAT32_FIRING_FLOOR


def compare_tick(rs, k_out, k_trace, rows, ref_results, rel: float | None, full_trace: bool,
                 allow_ties: bool = False) -> list[str]:
    """Every disagreement, as a readable line (empty when they agree). Outputs agree within
    rel times their width, or (rel None: float32) within `float32_bound`.

    ``allow_ties`` (float32 only) accepts two ill-conditioned cases and nothing else: a
    maxima defuzzifier choosing between near-equal maxima, and a fire/no-fire decision on
    firing strengths below FLOAT32_FIRING_FLOOR."""
    bad = []
    widths = _widths(rs)
    for j, (row, (_, r_out, r_trace)) in enumerate(zip(rows, ref_results)):
        k_status = np.asarray(k_trace.status)[j].tolist()
        for i, (name, width) in enumerate(widths.items()):
            kv = float(np.asarray(k_out[name])[j])
            fired = not any(b & 3 for b in r_trace["status"])
            if allow_ties and fired and _near_tie(rs, row, name, kv, r_out[name], r_trace):
                continue
            if allow_ties and _firing_undecidable(rs, r_trace, name, int(k_status[i]),
                                                  int(r_trace["status"][i])):
                continue
            tol = (float32_bound(rs, row, name, r_out[name], r_trace) if rel is None
                   else rel * width)
            if not _close(kv, r_out[name], tol):
                bad.append(f"row {j} {row}: output {name} kernel {kv!r} reference {r_out[name]!r} "
                           f"(status ref {r_trace['status']})")
        if not full_trace:
            continue
        for key in ("rules", "facts"):
            kv = np.asarray(getattr(k_trace, key))[j].tolist()
            if any(not _close(float(a), b, rel) for a, b in zip(kv, r_trace[key])):
                bad.append(f"row {j} {row}: {key} kernel {kv} reference {r_trace[key]}")
        for key in ("events", "counters", "status"):
            kv = [type(b)(a) for a, b in zip(np.asarray(getattr(k_trace, key))[j].tolist(),
                                             r_trace[key])]
            if kv != list(r_trace[key]):
                bad.append(f"row {j} {row}: {key} kernel {kv} reference {r_trace[key]}")
    return bad


def _fail(index, bad):
    pytest.fail(f"pool ruleset {index} ({POOL[index].name}): {len(bad)} disagreements\n"
                + "\n".join(bad[:8]) + f"\nruleset: {POOL[index]!r}")


_SETTINGS = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))


@_SETTINGS
@given(examples(range(len(POOL))))
def test_float64_single_step_matches_reference(example):
    index, rows = example
    rs, k = POOL[index], kernel(index, "float64")
    state, y, trace = k.step_traced(k.init_state(len(rows)), rows_to_array(rs, rows))
    results = [ref.evaluate(rs, row) for row in rows]
    bad = compare_tick(rs, k.named(y), trace, rows, results, 1e-9, full_trace=True)
    if bad:
        _fail(index, bad)


@_SETTINGS
@given(examples(range(len(POOL))))
def test_float32_single_step_matches_reference(example):
    index, rows = example
    rs, k = POOL[index], kernel(index, "float32")
    x = rows_to_array(rs, rows).astype(np.float32)
    # The reference sees the same float32-rounded inputs and parameters (an input equal to
    # a breakpoint in float32 must be equal in the reference too): only the arithmetic differs.
    rs32 = pool32(index)
    rows32 = [{v.name: float(x[j, c]) for c, v in enumerate(rs.inputs)} for j in range(len(rows))]
    _, y, trace = k.step_traced(k.init_state(len(rows)), x)
    results = [ref.evaluate(rs32, row) for row in rows32]
    bad = compare_tick(rs32, k.named(y), trace, rows32, results, None, full_trace=False,
                       allow_ties=True)
    if bad:
        _fail(index, bad)


def sequence_disagreements(rs, k, ticks) -> list[str]:
    """Run both over the ticks, row by row; every disagreement in outputs, traces, counter
    state (counts, the armed flag as 'prev', ticks since the last count) and held outputs."""
    k_state = k.init_state(len(ticks[0]))
    r_states = [None] * len(ticks[0])
    for t, rows in enumerate(ticks):
        k_state, y, trace = k.step_traced(k_state, rows_to_array(rs, rows))
        results = [ref.evaluate(rs, row, s) for row, s in zip(rows, r_states)]
        r_states = [r[0] for r in results]
        bad = compare_tick(rs, k.named(y), trace, rows, results, 1e-9, full_trace=True)
        held = [o.default == "hold" for o in rs.outputs]  # only these outputs read it
        for j, s in enumerate(r_states):
            for key in ("counts", "prev", "hold"):
                kv = np.asarray(getattr(k_state, key))[j].tolist()
                pairs = [(a, b) for m, a, b in zip(held if key == "hold" else [True] * len(kv), kv,
                                                   s[key]) if m]
                if any(not _close(float(a), b, 1e-9 * max(1.0, abs(b))) for a, b in pairs):
                    bad.append(f"row {j}: state {key} kernel {kv} reference {s[key]}")
            since = [None if v == SINCE_NONE else v for v in np.asarray(k_state.since)[j].tolist()]
            if since != s["since"]:
                bad.append(f"row {j}: state since kernel {since} reference {s['since']}")
        if bad:
            return [f"tick {t}: {b}" for b in bad]
    return []


@pytest.mark.skipif(not STATEFUL_POOL, reason="no stateful ruleset in the pool")
@settings(max_examples=max(EXAMPLES // 4, 10), deadline=None, suppress_health_check=list(HealthCheck))
@given(st.sampled_from(STATEFUL_POOL or [0]).flatmap(lambda i: st.tuples(
    st.just(i), st.lists(input_rows(POOL[i], 8, allow_nonfinite=True), min_size=3, max_size=6))))
def test_float64_tick_sequences_match_reference(example):
    """Counters, previous-tick reads and hold carried over several ticks, row by row."""
    index, ticks = example
    bad = sequence_disagreements(POOL[index], kernel(index, "float64"), ticks)
    if bad:
        _fail(index, bad)


def gap_examples():
    return st.sampled_from(range(len(GAP_POOL))).flatmap(
        lambda i: st.tuples(st.just(i), gap_sequences(GAP_POOL[i])))


@functools.lru_cache(maxsize=None)
def gap_kernel(index: int):
    return compiler.compile_ruleset(GAP_POOL[index], dtype="float64")


@settings(max_examples=max(EXAMPLES // 4, 10), deadline=None, suppress_health_check=list(HealthCheck))
@given(gap_examples())
def test_float64_gap_sequences_match_reference(example):
    """Counter gaps (§6) over long sequences: edges held back inside a gap, counted after it,
    gaps ended by resets, faulted rows in between."""
    index, ticks = example
    bad = sequence_disagreements(GAP_POOL[index], gap_kernel(index), ticks)
    if bad:
        pytest.fail(f"gap pool ruleset {index}: {len(bad)} disagreements\n" + "\n".join(bad[:8])
                    + f"\nruleset: {GAP_POOL[index]!r}")


# Hypothesis seeds its draws with constants from the loaded modules, so what these draws
# hold depends on what else a run imported: enough of them that 4 of each are found anyway.
GAP_META_DRAWS = 200


def test_gap_sequences_have_edges_inside_and_after_gaps():
    """The property above is only worth something if its examples hold edges that a gap
    holds back and counts after a gap: on derandomised draws of the same strategy, the
    reference counts differently with the gaps removed, and some counter still counts
    twice within one sequence."""
    assert len(GAP_POOL) == 2
    n_held = counted_twice = 0
    for index, ticks in drawn(gap_examples(), GAP_META_DRAWS):
        n_held += held_back(GAP_POOL[index], ticks)
        counts = reference_counts(GAP_POOL[index], ticks)
        counted_twice += any(c >= 2 for tick in counts for row in tick for c in row)
    assert n_held >= 4 and counted_twice >= 4, (n_held, counted_twice)
