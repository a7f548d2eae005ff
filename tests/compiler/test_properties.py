"""Properties of the compiled kernel that hold whatever the ruleset (docs/semantics.md).

Kernels are compiled once per pool ruleset (compiling is the cost); the registry
properties (memberships, t-norms, s-norms) run on the kernel's own functions.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from digfuzz.dsl import ast, vocabulary
from tests.profile import examples
from tests.strategies import drawn_rulesets, input_rows, membership_terms, rows_to_array, universes

compiler = pytest.importorskip("digfuzz.compiler")
jnp = pytest.importorskip("jax.numpy")
from digfuzz.compiler import membership as kmembership  # noqa: E402
from digfuzz.compiler import norms as knorms  # noqa: E402

EXAMPLES = examples(100)
QUICK = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))


POOL = drawn_rulesets({}, 4, last=True)
MAX_POOL = drawn_rulesets({"operators": {"aggregation": ["max"], "or": ["max"]}, "min_rules": 3,
                           "stateful": False}, 3, last=True)


@functools.lru_cache(maxsize=None)
def compiled(rs):
    return compiler.compile_ruleset(rs, dtype="float64")


def step(rs, rows, state=None):
    """(state, outputs by name, trace) of one traced tick."""
    k = compiled(rs)
    state, y, trace = k.step_traced(k.init_state(len(rows)) if state is None else state,
                                    rows_to_array(rs, rows))
    return state, k.named(y), trace


def pool_rows(pool, n=10, nonfinite=False):
    return st.sampled_from(pool).flatmap(
        lambda rs: st.tuples(st.just(rs), input_rows(rs, n, allow_nonfinite=nonfinite)))


def as_list(a):
    return np.asarray(a).tolist()


# --- batch, range, faults ------------------------------------------------------------------------


def _batch_vs_loop(example, keys, tol=0.0):
    """Row j of a batch against the same row stepped alone: discrete keys exactly,
    continuous ones (outputs, rules, facts) within tol (relative to the output range)."""
    rs, rows = example
    _, outs, trace = step(rs, rows)
    widths = {v.name: v.universe.hi - v.universe.lo for v in rs.outputs}
    for j, row in enumerate(rows):
        _, o1, t1 = step(rs, [row])
        if "outputs" in keys:
            for name in outs:
                a, b = as_list(outs[name])[j], as_list(o1[name])[0]
                assert abs(a - b) <= tol * widths[name], (name, a, b)
        for key in keys & {"rules", "facts"}:
            assert np.allclose(as_list(getattr(trace, key))[j], as_list(getattr(t1, key))[0],
                               rtol=0, atol=tol), key
        for key in keys & {"events", "counters", "status"}:
            assert as_list(getattr(trace, key))[j] == as_list(getattr(t1, key))[0], key


@QUICK
@given(pool_rows(POOL, 6, nonfinite=True))
def test_batch_equals_a_loop_of_single_rows(example):
    """Rows never mix: discrete results exactly equal, values to rounding (1e-12)."""
    _batch_vs_loop(example, {"outputs", "rules", "facts", "events", "counters", "status"}, 1e-12)


@settings(max_examples=examples(10), deadline=None, suppress_health_check=list(HealthCheck))
@given(pool_rows(POOL, 6, nonfinite=True))
def test_batch_equals_a_loop_of_single_rows_bit_for_bit(example):
    """The kernel pads every batch to whole tiles and sums in a fixed order, so a row's
    bits never depend on the batch it is in."""
    _batch_vs_loop(example, {"outputs", "rules", "facts"}, 0.0)


@QUICK
@given(pool_rows(POOL, 12, nonfinite=True))
def test_outputs_are_finite_and_in_range_or_default(example):
    rs, rows = example
    _, outs, _ = step(rs, rows)
    for var in rs.outputs:
        for v in as_list(outs[var.name]):
            assert math.isfinite(v)
            inside = var.universe.lo - 1e-9 <= v <= var.universe.hi + 1e-9
            assert inside or v == var.default, (var.name, v)


@QUICK
@given(pool_rows(POOL, 8), st.sampled_from([math.nan, math.inf, -math.inf]), st.data())
def test_non_finite_inputs_fault_the_row(example, bad, data):
    rs, rows = example
    k = compiled(rs)
    state = k.init_state(len(rows))
    state, _, _ = k.step_traced(state, rows_to_array(rs, rows))  # some history first
    which = data.draw(st.sampled_from([v.name for v in rs.inputs]))
    faulty = [{**r, which: bad} for r in rows]
    new_state, y, trace = k.step_traced(state, rows_to_array(rs, faulty))
    outs = k.named(y)
    for key in ("counts", "prev", "since", "hold"):
        assert np.array_equal(np.asarray(getattr(new_state, key)),
                              np.asarray(getattr(state, key))), key
    assert not np.asarray(trace.rules).any() and not np.asarray(trace.events).any()
    assert (np.asarray(trace.status) & 2).all()
    for i, var in enumerate(rs.outputs):
        want = (np.asarray(state.hold)[:, i] if var.default == ast.HOLD
                else np.full(len(rows), var.default))
        assert np.array_equal(np.asarray(outs[var.name]), want)


# --- max aggregation: order, duplicates, weight 0 ---------------------------------------------------


def _with_rules(rs, rules):
    return replace(rs, blocks=(ast.Block("all", tuple(rules)),))


def _outputs_close(rs, a, b, tol=1e-9):
    for var in rs.outputs:
        width = var.universe.hi - var.universe.lo
        assert np.allclose(np.asarray(a[var.name]), np.asarray(b[var.name]), rtol=0, atol=tol * width)


ORDER_SETTINGS = settings(max_examples=examples(4), deadline=None, suppress_health_check=list(HealthCheck))


@ORDER_SETTINGS
@given(pool_rows(MAX_POOL, 12), st.randoms(use_true_random=False))
def test_rule_order_does_not_matter_under_max(example, rnd):
    rs, rows = example
    rules = list(rs.rules)
    rnd.shuffle(rules)
    shuffled = _with_rules(rs, rules)
    _, a, _ = step(rs, rows)
    _, b, _ = step(shuffled, rows)
    _outputs_close(rs, a, b)


@ORDER_SETTINGS
@given(pool_rows(MAX_POOL, 12), st.data())
def test_duplicated_rule_changes_nothing_under_max(example, data):
    rs, rows = example
    rules = list(rs.rules)
    k = data.draw(st.integers(0, len(rules) - 1))
    copy = replace(rules[k], number=None, name=None)
    _, a, _ = step(rs, rows)
    _, b, _ = step(_with_rules(rs, rules + [copy]), rows)
    _outputs_close(rs, a, b)


@ORDER_SETTINGS
@given(pool_rows(POOL + MAX_POOL, 12), st.data())
def test_weight_zero_is_the_rule_removed(example, data):
    rs, rows = example
    counted = {c.rule for c in rs.counters}
    free = [i for i, r in enumerate(rs.rules) if r.number not in counted and r.name not in counted]
    if not free or len(rs.rules) < 2:
        return
    k = data.draw(st.sampled_from(free))
    rules = list(rs.rules)
    zeroed = rules[:k] + [replace(rules[k], weight=0.0)] + rules[k + 1:]
    _, a, ta = step(_with_rules(rs, zeroed), rows)
    _, b, tb = step(_with_rules(rs, rules[:k] + rules[k + 1:]), rows)
    _outputs_close(rs, a, b)
    assert as_list(ta.status) == as_list(tb.status)


# --- the kernel's registries --------------------------------------------------------------------------

UNIT = st.sampled_from([0.0, 1.0, 0.5, 0.9999999999999999, 1e-300]) | st.floats(0.0, 1.0)
# membership("...") terms are formulas, drawn by tests/compiler/test_function_membership.py
SHAPES = [s for s, spec in vocabulary.SHAPES.items() if spec.kind != "sugeno" and s != "membership"]


@QUICK
@given(st.sampled_from(SHAPES).flatmap(lambda s: universes().flatmap(
    lambda u: st.tuples(membership_terms("t", u, s), st.lists(st.floats(u.lo - 10, u.hi + 10),
                                                              min_size=1, max_size=16)))))
def test_memberships_lie_in_the_unit_interval(example):
    term, xs = example
    fn = kmembership.SHAPE_FUNCTIONS[term.shape]
    mu = np.asarray(fn(jnp.asarray(xs, jnp.float64), jnp.asarray(term.params, jnp.float64)))
    assert mu.shape == (len(xs),)
    assert ((mu >= 0.0) & (mu <= 1.0)).all(), (term, xs, mu)


def _f(fn, a, b):
    return float(fn(jnp.float64(a), jnp.float64(b)))


@QUICK
@given(st.sampled_from(vocabulary.T_NORMS), UNIT, UNIT, UNIT)
def test_t_norm_laws(name, a, b, c):
    t = knorms.T_NORMS[name]
    assert _f(t, a, b) == pytest.approx(_f(t, b, a), abs=1e-12)
    assert _f(t, a, 1.0) == pytest.approx(a, abs=1e-12)
    assert _f(t, a, 0.0) == 0.0
    lo, hi = min(b, c), max(b, c)
    assert _f(t, a, lo) <= _f(t, a, hi) + 1e-12
    assert 0.0 <= _f(t, a, b) <= 1.0


@QUICK
@given(st.sampled_from([s for s in vocabulary.S_NORMS if s != "unbounded_sum"]), UNIT, UNIT, UNIT)
def test_s_norm_laws(name, a, b, c):
    s = knorms.S_NORMS[name]
    assert _f(s, a, b) == pytest.approx(_f(s, b, a), abs=1e-12)
    assert _f(s, a, 0.0) == pytest.approx(a, abs=1e-12)
    assert _f(s, a, 1.0) == pytest.approx(1.0, abs=1e-12)
    lo, hi = min(b, c), max(b, c)
    assert _f(s, a, lo) <= _f(s, a, hi) + 1e-12
    assert 0.0 <= _f(s, a, b) <= 1.0


def test_registries_cover_the_vocabulary():
    assert set(knorms.T_NORMS) == set(vocabulary.T_NORMS)
    assert set(knorms.S_NORMS) == set(vocabulary.S_NORMS)
    assert set(kmembership.SHAPE_FUNCTIONS) == set(vocabulary.SHAPES)
