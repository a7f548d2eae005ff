"""The sparse fast path (compiler/sparse) against the dense kernel and the reference.

Eligible rulesets are drawn here (uniform and trapezoid partitions, complete and partial
tables, two conclusions on one cell, min and product); float64 must agree with both within
1e-9 of the output's width (docs/semantics.md), float32 with the reference within the §5.3
bound 16 eps w / min(1, alpha) + one float32 step of the value.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import jax
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import digfuzz
from digfuzz.compiler import compile_ruleset, lower, sparse
from digfuzz.compiler import reference as ref
from digfuzz.dsl import ast as A
from tests.profile import examples


def _bench_kernel():
    """benchmarks/bench_kernel.py, where dig9 is defined once (not a package)."""
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_kernel.py"
    spec = importlib.util.spec_from_file_location("bench_kernel_for_tests", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


dig9_ruleset = _bench_kernel().dig9_ruleset

EPS32 = 2.0**-23
TOL64 = 1e-9  # of the output's width (docs/semantics.md)
FIRING_FLOOR32 = 1e-6  # below it, whether a float32 output fires at all is a tie (§5.3)


def run(rs, x, dtype="float64"):
    p = sparse.plan(lower(rs))
    assert isinstance(p, sparse.SparsePlan), p
    return np.asarray(jax.jit(sparse.make_fn(p))(p.arrays(dtype), np.asarray(x, dtype)))


def dense(rs, x):
    k = compile_ruleset(rs, dtype="float64", use_sparse=False)
    return np.asarray(k.step(k.init_state(len(x)), np.asarray(x, np.float64))[1])


def reference(rs, x):
    """(outputs (N, n_out), strongest rule concluding each output (N, n_out))."""
    names = [v.name for v in rs.inputs]
    outs, alphas = [], []
    plan = ref.prepare(rs)
    concluding = {o.name: [r for r, rule in enumerate(plan.ruleset.rules)
                           if any(c.target == o.name for c in rule.conclusions)]
                  for o in rs.outputs}
    for row in x:
        _, y, trace = ref.evaluate(plan, dict(zip(names, map(float, row))))
        outs.append([y[o.name] for o in rs.outputs])
        alphas.append([max([trace["rules"][r] for r in concluding[o.name]], default=0.0)
                       for o in rs.outputs])
    return np.asarray(outs, dtype=np.float64), np.asarray(alphas)


def widths(rs):
    return np.asarray([o.universe.hi - o.universe.lo for o in rs.outputs])


def assert_close(got, want, width, tol):
    both_nan = np.isnan(got) & np.isnan(want)
    err = np.where(both_nan, 0, np.abs(got - want))
    assert not np.any(np.isnan(err)), (got, want)
    assert np.all(err <= tol * width), float(np.max(err / width))


# --- drawn eligible rulesets ----------------------------------------------------------------


GRID = 64  # breakpoints on multiples of 1/64: exact in float32, so both dtypes see one set


@st.composite
def universes(draw):
    lo = draw(st.integers(-4 * GRID, 4 * GRID)) / GRID
    return lo, lo + draw(st.sampled_from([1, 2, 4, 8])) * draw(st.sampled_from([0.5, 1, 2]))


@st.composite
def trapezoid_partition(draw, lo, hi):
    """Ordered left shoulder, trapezoids, right shoulder on breakpoints z (2k - 2 of them),
    each slope shared by two neighbours: ramp and plateau cells on an output, the general
    (not peaks-only) fuzzification on an input."""
    k = draw(st.integers(2, 4))
    ticks = sorted(draw(st.sets(st.integers(1, int((hi - lo) * GRID) - 1),
                                min_size=2 * k - 2, max_size=2 * k - 2)))
    z = [lo + t / GRID for t in ticks]
    terms = [A.Term("t0", "left_shoulder", (z[0], z[1]))]
    for i in range(1, k - 1):
        terms.append(A.Term(f"t{i}", "trapezoid", (z[2 * i - 2], z[2 * i - 1], z[2 * i],
                                                    z[2 * i + 1])))
    terms.append(A.Term(f"t{k - 1}", "right_shoulder", (z[2 * k - 4], z[2 * k - 3])))
    return tuple(terms)


@st.composite
def variable_terms(draw, lo, hi):
    if draw(st.booleans()):
        n = draw(st.sampled_from([2, 3, 5]))  # steps of (hi - lo) / 2^j: exact in float32
        labels = tuple(f"u{i}" for i in range(n))
        return (A.UniformPartition(labels),), labels
    terms = draw(trapezoid_partition(lo, hi))
    return terms, tuple(t.name for t in terms)


@st.composite
def eligible_rulesets(draw):
    termsets, inputs, in_labels = [], [], []
    for i in range(draw(st.integers(1, 3))):
        lo, hi = draw(universes())
        made, labels = draw(variable_terms(lo, hi))
        name = f"x{i}"
        if isinstance(made[0], A.UniformPartition):
            termsets.append(A.TermSet(f"s{name}", made[0], ()))
            inputs.append(A.InputVar(name, A.Range(lo, hi), uses=(f"s{name}",)))
        else:
            inputs.append(A.InputVar(name, A.Range(lo, hi), terms=made))
        in_labels.append(labels)
    outputs, rules = [], []
    for k in range(draw(st.integers(1, 2))):
        lo, hi = draw(universes())
        made, labels = draw(variable_terms(lo, hi))
        name = f"y{k}"
        default = draw(st.sampled_from([lo, (lo + hi) / 2, A.NAN]))
        if isinstance(made[0], A.UniformPartition):
            termsets.append(A.TermSet(f"s{name}", made[0], ()))
            outputs.append(A.OutputVar(name, A.Range(lo, hi), default=default, uses=(f"s{name}",)))
        else:
            outputs.append(A.OutputVar(name, A.Range(lo, hi), default=default, terms=made))
        reads = draw(st.lists(st.integers(0, len(inputs) - 1), min_size=1, max_size=2,
                              unique=True))
        cells = [()]
        for v in reads:
            cells = [c + (t,) for c in cells for t in in_labels[v]]
        chosen = draw(st.lists(st.sampled_from(cells), min_size=1, max_size=len(cells) + 2))
        for cell in chosen:  # a repeated cell: a second rule there (maybe another term)
            parts = tuple(A.Is(f"x{v}", t) for v, t in zip(reads, cell))
            premise = parts[0] if len(parts) == 1 else A.And(parts)
            rules.append(A.Rule(premise, (A.Conclusion(name, draw(st.sampled_from(labels))),),
                                number=len(rules) + 1))
    conj = draw(st.sampled_from(["min", "product"]))
    return A.RuleSet(name="drawn", termsets=tuple(termsets), inputs=tuple(inputs),
                     outputs=tuple(outputs), blocks=(A.Block("b", tuple(rules)),),
                     operators=(A.OperatorSetting("and", conj),))


def rows_for(rs, n):
    """n rows inside and a little outside each universe, on a float32-exact grid."""
    cols = []
    for v in rs.inputs:
        lo, hi = v.universe.lo, v.universe.hi
        span = hi - lo
        cols.append(st.integers(-8, int(span * GRID) + 8).map(lambda t, lo=lo: lo + t / GRID))
    return st.lists(st.tuples(*cols), min_size=n, max_size=n).map(
        lambda r: np.asarray(r, dtype=np.float64).reshape(n, len(rs.inputs)))


drawn = eligible_rulesets().flatmap(lambda rs: st.tuples(st.just(rs), rows_for(rs, 24)))


def float32_ok(got32, want, alpha, w):
    """The §5.3 bound, with the ties it accepts (NaN defaults agree as NaN)."""
    bound = 16 * EPS32 * w / np.minimum(1, np.maximum(alpha, FIRING_FLOOR32)) + \
        np.spacing(np.abs(np.nan_to_num(want)).astype(np.float32)).astype(np.float64)
    both_nan = np.isnan(got32) & np.isnan(want)
    tie = (alpha > 0) & (alpha < FIRING_FLOOR32)  # whether it fires at all is a tie
    return both_nan | tie | (np.abs(got32 - want) <= bound)


def check_against_reference(case):
    rs, x = case
    want, alpha = reference(rs, x)
    assert_close(run(rs, x), want, widths(rs), TOL64)
    got32 = run(rs, x, "float32").astype(np.float64)
    ok = float32_ok(got32, want, alpha, widths(rs))
    assert np.all(ok), np.abs(got32 - want)[~ok]


@settings(max_examples=examples(4))
@given(drawn)
def test_drawn_rulesets_match_the_reference(case):
    check_against_reference(case)


@pytest.mark.slow
@settings(max_examples=examples(60))
@given(drawn)
def test_drawn_rulesets_match_the_reference_long(case):
    check_against_reference(case)


def check_against_dense(case):
    rs, x = case
    assert_close(run(rs, x), dense(rs, x), widths(rs), TOL64)


@settings(max_examples=examples(1))  # dig9 and the partial table meet the dense kernel too
@given(drawn)
def test_drawn_rulesets_match_the_dense_kernel(case):
    check_against_dense(case)


@pytest.mark.slow
@settings(max_examples=examples(20))
@given(drawn)
def test_drawn_rulesets_match_the_dense_kernel_long(case):
    check_against_dense(case)


@settings(max_examples=examples(20))
@given(eligible_rulesets())
def test_drawn_rulesets_are_eligible(rs):
    assert isinstance(sparse.plan(lower(rs)), sparse.SparsePlan)


# --- dig9, a partial table, faults, batches -------------------------------------------------


@pytest.fixture(scope="module")
def dig9():
    rs = dig9_ruleset()
    p = sparse.plan(lower(rs))
    return rs, p, jax.jit(sparse.make_fn(p))


def dig9_rows(n, seed=0):
    x = np.random.default_rng(seed).random((n, 9))
    x[:8] = x[:8] * 1.6 - 0.3  # some rows clamped
    x[8, 3], x[9, 0], x[10, 8] = np.nan, np.inf, -np.inf  # faulted rows (x8 is read by no rule)
    x[11] = [0, 1 / 6, 1 / 3, 0.5, 2 / 3, 5 / 6, 1, 1, 0]  # on the peaks
    return x


def test_dig9_is_one_table_per_output(dig9):
    _, p, _ = dig9
    assert [o.table.inputs for o in p.outputs] == [(0, 1), (2, 3), (4, 5), (6, 7)]
    assert all(part.peaks is not None for part in p.partitions)
    assert "49 rules as a table over x0 x x1 (36 pair cells, 4 corners" in p.describe()


def test_dig9_matches_the_dense_kernel_and_the_reference(dig9):
    rs, p, fn = dig9
    x = dig9_rows(300)
    got = np.asarray(fn(p.arrays("float64"), x))
    assert_close(got, dense(rs, x), widths(rs), TOL64)
    assert_close(got[:40], reference(rs, x[:40])[0], widths(rs), TOL64)
    assert np.all(got[8:11] == 0)  # faulted: the default


def test_a_partial_table_with_mixed_shapes():
    rs = digfuzz.parse("""ruleset partial
operators { and = product }
input a in [0, 1] { lo = left_shoulder(0.1, 0.4) mid = trapezoid(0.1, 0.4, 0.5, 0.8) hi = right_shoulder(0.6, 0.9) }
input b in [0, 2] { lo = triangle(0, 0, 1) mid = triangle(0, 1, 2) hi = triangle(1, 2, 2) }
output y in [-1, 1] default nan { n = left_shoulder(-0.8, -0.2) z = trapezoid(-0.8, -0.2, 0.2, 0.8) p = right_shoulder(0.2, 0.8) }
block m {
  rule 1: if a is lo and b is hi then y is n
  rule 2: if a is hi and b is lo then y is p
  rule 3: if b is mid and a is mid then y is z
  rule 4: if a is mid and b is mid then y is p
}
""")
    p = sparse.plan(lower(rs))
    assert isinstance(p, sparse.SparsePlan), p
    assert p.outputs[0].table.slots == 2 and p.partitions[0].peaks is None
    kinds = {c.kind for c in p.outputs[0].cells}
    assert kinds == {"ramps", "plateau"}
    x = np.stack(np.meshgrid(np.linspace(-0.1, 1.1, 25), np.linspace(-0.1, 2.1, 23)), -1).reshape(-1, 2)
    got = run(rs, x)
    assert_close(got, dense(rs, x), widths(rs), TOL64)
    assert_close(got[::7], reference(rs, x[::7])[0], widths(rs), TOL64)
    assert np.isnan(got).any() and not np.isnan(got).all()  # rows where no rule fires: nan


@pytest.mark.parametrize("dtype", ["float32", pytest.param("float64", marks=pytest.mark.slow)])
def test_a_row_gives_the_same_bits_in_any_batch(dig9, dtype):
    _, p, fn = dig9
    params = p.arrays(dtype)
    x = dig9_rows(300).astype(dtype)  # the batch other tests compile for
    whole = np.asarray(fn(params, x))
    part = np.asarray(fn(params, x[-17:]))  # not a whole tile: padded
    np.testing.assert_array_equal(part, whole[-17:])
    for i in (0, 8, 11, 299):
        np.testing.assert_array_equal(np.asarray(fn(params, x[i:i + 1]))[0], whole[i])


def test_vmap_and_empty_batches(dig9):
    """vmap is another program (XLA may contract other operations), so the same numbers
    within float32 rounding, not the same bits."""
    _, p, fn = dig9
    params = p.arrays("float32")
    x = dig9_rows(300).astype(np.float32)
    mapped = np.asarray(jax.vmap(lambda b: sparse.make_fn(p)(params, b))(x[:288].reshape(18, 16, 9)))
    np.testing.assert_allclose(mapped.reshape(288, 4), np.asarray(fn(params, x))[:288],
                               rtol=0, atol=16 * EPS32 * 2)
    assert np.asarray(fn(params, np.zeros((0, 9), np.float32))).shape == (0, 4)


# --- what stays dense, and why --------------------------------------------------------------


BASE = """ruleset t
{ops}
input a in [0, 1] {a_terms}
input b in [0, 1] {{ lo = triangle(0, 0, 1) hi = triangle(0, 1, 1) }}
output y in [0, 1] {y_opts} {y_terms}
{decls}
block m {{
  {rules}
}}
"""
DEFAULTS = {"ops": "", "a_terms": "{ lo = triangle(0, 0, 1) hi = triangle(0, 1, 1) }",
            "y_opts": "default 0", "y_terms": "{ n = triangle(0, 0, 1) p = triangle(0, 1, 1) }",
            "decls": "", "rules": "rule 1: if a is lo and b is hi then y is n"}


def not_sparse(**changes):
    rs = digfuzz.parse(BASE.format(**{**DEFAULTS, **changes}))
    found = sparse.plan(lower(rs))
    assert isinstance(found, sparse.NotSparse), found
    return found.reason


@pytest.mark.parametrize("changes, reason", [
    ({"rules": "rule 1: if a is very lo then y is n"}, "rule 1 has a hedge (very)"),
    ({"rules": "rule 1: if a is lo or b is hi then y is n"}, "rule 1 has `or` in its premise"),
    ({"rules": "rule 1: if not a is lo then y is n"}, "rule 1 has `not` in its premise"),
    ({"rules": "rule 1: if a is any then y is n"}, "rule 1 has `is any` in its premise"),
    ({"rules": "rule 1: if a is lo and a is hi then y is n"}, "rule 1 reads input 'a' twice"),
    ({"rules": "rule 1: if a is lo then y is n with 0.5"}, "a rule has a weight other than 1"),
    ({"rules": "rule 1: if a is lo then f\n  rule 2: if f then y is n", "decls": "fact f"},
     "the ruleset has facts (f)"),
    ({"rules": "rule 1: if a is lo then y is n\n  rule 2: if a is hi then e",
      "decls": "event e"}, "the ruleset has events (e)"),
    ({"rules": "rule 1: if a is lo then y is n\n  rule 2: if a is lo and b is hi then y is p"},
     "the rules concluding output 'y' do not all read the same inputs"),
    ({"a_terms": "{ lo = triangle(0, 0, 1) mid = triangle(0, 0.5, 1) hi = triangle(0, 1, 1) }"},
     "input 'a' has overlapping terms: a.lo and a.hi are both non-zero left of 1.0"),
    ({"a_terms": "{ lo = gaussian(0, 0.3) hi = gaussian(1, 0.3) }"}, "input 'a' has a gaussian term"),
    ({"ops": "operators { and = einstein }"}, "operator and = einstein"),
    ({"ops": "operators { implication = product }"}, "implication = product"),
    ({"ops": "operators { aggregation = bounded_sum }"}, "aggregation = bounded_sum"),
    ({"y_opts": "default 0 defuzzifier bisector"}, "output 'y' uses bisector"),
    ({"y_opts": "default hold"}, "output 'y' has default hold (state)"),
    ({"y_terms": "{ n = constant(0) p = constant(1) }"}, "output 'y' is a sugeno output"),
    ({"y_terms": "{ n = gaussian(0, 0.3) p = gaussian(1, 0.3) }"}, "output 'y' is a grid output"),
    ({"y_terms": "{ n = triangle(0, 0, 0.7) p = triangle(0.3, 1, 1) }"},
     "output 'y': its terms on [0, 0.3] are not one falling and one rising"),
])
def test_what_stays_dense(changes, reason):
    assert reason in not_sparse(**changes)


def test_counters_stay_dense():
    reason = not_sparse(rules="rule 1: if a is lo then y is n",
                        decls="counter c counts rule 1")
    assert reason == "the ruleset has counters (c)"


def test_unread_inputs_may_be_anything():
    rs = digfuzz.parse(BASE.format(**{**DEFAULTS, "a_terms": "{ lo = gaussian(0, 0.3) }",
                                      "rules": "rule 1: if b is hi then y is p"}))
    assert isinstance(sparse.plan(lower(rs)), sparse.SparsePlan)
