"""Kernel semantics on small hand-built rulesets (docs/semantics.md), float64 unless noted."""

from __future__ import annotations

import numpy as np
import pytest

from digfuzz.compiler import compile_ruleset
from digfuzz.dsl import ast as A
from digfuzz.errors import CompileError

U3 = A.UniformPartition(("S", "M", "L"))


def tri(name, a, b, c):
    return A.Term(name, "triangle", (float(a), float(b), float(c)))


def rule(premise, *conclusions, number=None, name=None, weight=None):
    concl = tuple(A.Conclusion(*c) if isinstance(c, tuple) else A.Conclusion(c) for c in conclusions)
    return A.Rule(premise, concl, number=number, name=name, weight=weight)


def ruleset(rules, inputs=("a", "b"), outputs=None, ops=(), **extra):
    outputs = outputs or (A.OutputVar("y", A.Range(-1, 1), default=0.0, uses=("lvl",)),)
    return A.RuleSet(
        name="t", termsets=(A.TermSet("lvl", U3, ()),),
        operators=tuple(A.OperatorSetting(k, v) for k, v in ops),
        inputs=tuple(A.InputVar(n, A.Range(0, 1), uses=("lvl",)) for n in inputs),
        outputs=outputs, blocks=(A.Block("main", tuple(rules)),), **extra)


def grid_table():
    """A 3x3 table over a, b onto y."""
    names = ("S", "M", "L")
    rules = [rule(A.And((A.Is("a", s), A.Is("b", t))), ("y", names[min(2, i + j) if i + j < 3 else 2]),
                  number=3 * i + j + 1)
             for i, s in enumerate(names) for j, t in enumerate(names)]
    return ruleset(rules)


ROWS = 16  # one batch size per kernel: every new shape is a new XLA compile


def pad(x, rows=ROWS):
    x = np.asarray(x, dtype=float)
    return np.concatenate([x, np.zeros((rows - len(x), x.shape[1]))])


@pytest.fixture(scope="module")
def table64():
    return compile_ruleset(grid_table(), dtype="float64")


def centroid_dense(strengths, terms, lo=-1.0, hi=1.0, n=200_001):
    """Centroid of max_t min(beta_t, mu_t) by dense trapezoidal integration (numpy only)."""
    y = np.linspace(lo, hi, n)
    mu = np.zeros_like(y)
    for beta, (a, b, c) in zip(strengths, terms):
        rise = (y - a) / (b - a) if b > a else np.ones_like(y)
        fall = (c - y) / (c - b) if c > b else np.ones_like(y)
        tri_mu = np.where((y < a) | (y > c), 0, np.clip(np.minimum(rise, fall), 0, 1))
        mu = np.maximum(mu, np.minimum(beta, tri_mu))
    return np.trapezoid(mu * y, y) / np.trapezoid(mu, y)


def test_table_outputs_match_dense_integration(table64):
    x = np.random.default_rng(1).random((16, 2))
    _, y, trace = table64.step_traced(table64.init_state(16), x)
    out = table64.named(y)
    terms = [(-1, -1, 0), (-1, 0, 1), (0, 1, 1)]
    for row in range(16):
        a = np.asarray(trace.rules[row])
        beta = [0.0, 0.0, 0.0]
        for r, (_, t) in zip(range(9), table64.ir.static.outputs[0].conclusions):
            beta[t] = max(beta[t], a[r])
        assert float(out["y"][row]) == pytest.approx(centroid_dense(beta, terms), abs=1e-7)


def test_firing_strengths_are_min_of_memberships(table64):
    x = pad([[0.25, 0.75]])
    _, _, trace = table64.step_traced(table64.init_state(ROWS), x)
    # a=0.25: S=0.5, M=0.5; b=0.75: M=0.5, L=0.5. Rule (S, L) is number 3 -> index 2.
    np.testing.assert_allclose(np.asarray(trace.rules[0]),
                               [0, 0.5, 0.5, 0, 0.5, 0.5, 0, 0, 0], atol=1e-12)


def test_dict_and_matrix_inputs_agree(table64):
    x = np.random.default_rng(2).random((ROWS, 2))
    by_matrix = table64(x)
    by_dict = table64({"a": x[:, 0], "b": x[:, 1]})
    np.testing.assert_array_equal(by_matrix["y"], by_dict["y"])
    with pytest.raises(CompileError):
        table64({"a": x[:, 0]})
    assert table64({"a": 0.5, "b": x[:, 1]})["y"].shape == (ROWS,)  # scalars broadcast


def test_fault_rows_take_the_default_and_keep_state(table64):
    # The healthy row's value (0.345...) is not the default 0, so taking it is visible.
    x = pad([[0.3, np.nan], [np.inf, 0.2], [0.1, 0.9]])
    state, y, trace = table64.step_traced(table64.init_state(ROWS), x)
    out = table64.named(y)
    assert np.all(np.isfinite(np.asarray(out["y"])))
    assert out["y"][0] == 0.0 and out["y"][1] == 0.0
    assert float(out["y"][2]) == pytest.approx(0.3450980392156864, abs=1e-12)
    np.testing.assert_array_equal(np.asarray(trace.status)[:3, 0], [3, 3, 0])
    assert float(np.abs(np.asarray(trace.rules[:2])).sum()) == 0.0
    start = table64.init_state(ROWS)
    np.testing.assert_array_equal(np.asarray(state.hold[:2]), np.asarray(start.hold[:2]))
    assert float(state.hold[2, 0]) == float(out["y"][2])


def test_clamping_sets_the_status_bit(table64):
    _, y, trace = table64.step_traced(table64.init_state(ROWS), pad([[1.5, 0.5], [1.0, 0.5]]))
    out = table64.named(y)
    np.testing.assert_array_equal(np.asarray(trace.status)[:2, 0], [4, 0])
    assert float(out["y"][0]) == pytest.approx(float(out["y"][1]), abs=1e-12)


def test_weight_scales_the_firing_strength():
    rs = ruleset([rule(A.Is("a", "M"), ("y", "L"), weight=0.5),
                  rule(A.Is("a", "S"), ("y", "S"))])
    k = compile_ruleset(rs, dtype="float64")
    _, _, trace = k.step_traced(k.init_state(1), np.asarray([[0.5, 0.0]]))
    np.testing.assert_allclose(np.asarray(trace.rules[0]), [0.5, 0.0], atol=1e-12)


def test_no_rule_fired_default_and_hold():
    outs = (A.OutputVar("y", A.Range(-1, 1), default=0.25, uses=("lvl",)),
            A.OutputVar("z", A.Range(0, 2), default=A.HOLD, uses=("lvl",)))
    rs = ruleset([rule(A.Is("a", "L"), ("y", "L"), ("z", "L"))], outputs=outs)
    k = compile_ruleset(rs, dtype="float64")
    state = k.init_state(1)
    state, y, trace = k.step_traced(state, np.asarray([[0.0, 0.0]]))  # nothing fires
    out = k.named(y)
    assert float(out["y"][0]) == 0.25 and float(out["z"][0]) == 1.0  # midpoint to start
    np.testing.assert_array_equal(np.asarray(trace.status[0]), [1, 1])
    state, y, _ = k.step_traced(state, np.asarray([[1.0, 0.0]]))
    out = k.named(y)
    fired = float(out["z"][0])
    assert fired > 1.0
    state, y, _ = k.step_traced(state, np.asarray([[0.0, 0.0]]))
    out = k.named(y)
    assert float(out["z"][0]) == pytest.approx(fired) and float(out["y"][0]) == 0.25


def test_facts_chain_in_topological_order():
    # Rule 1 uses the fact that rule 2 (later in source order) concludes.
    rs = ruleset([rule(A.FactRef("f"), ("y", "L"), number=1),
                  rule(A.Is("a", "L"), "f", number=2)],
                 facts=(A.FactDecl("f"),))
    k = compile_ruleset(rs, dtype="float64")
    assert k.ir.static.order == (1, 0)
    _, _, trace = k.step_traced(k.init_state(1), np.asarray([[0.75, 0.0]]))
    np.testing.assert_allclose(np.asarray(trace.rules[0]), [0.5, 0.5])
    np.testing.assert_allclose(np.asarray(trace.facts[0]), [0.5])


def test_fact_cycle_is_a_compile_error():
    rs = ruleset([rule(A.FactRef("f"), "g"), rule(A.FactRef("g"), "f")],
                 facts=(A.FactDecl("f"), A.FactDecl("g")))
    with pytest.raises(CompileError) as err:
        compile_ruleset(rs)
    assert err.value.first.code == "fact-cycle"


def test_counter_counts_rising_edges_and_resets():
    rs = ruleset(
        [rule(A.Is("a", "L"), ("y", "L"), number=1),
         rule(A.And((A.CounterCmp("tries", ">=", 2), A.Is("b", None))),
              "give_up", number=2)],
        events=(A.EventDecl("give_up"),),
        counters=(A.CounterDecl("tries", 1, 0.5, A.Is("b", "L")),))
    k = compile_ruleset(rs, dtype="float64")
    state = k.init_state(1)
    seq = [(1, 0), (0, 0), (1, 0), (1, 0), (0, 0), (0, 1), (1, 0)]
    counts, events = [], []
    for a, b in seq:
        state, _, trace = k.step_traced(state, np.asarray([[a, b]], dtype=float))
        counts.append(int(trace.counters[0, 0]))
        events.append(bool(trace.events[0, 0]))
    assert counts == [1, 1, 2, 2, 2, 0, 1]
    # The comparison reads the count of the previous tick.
    assert events == [False, False, False, True, True, True, False]


def test_sugeno_weighted_average_and_sum():
    terms = (A.Term("lo", "constant", (-0.5,)), A.Term("hi", "linear", (0.0, 1.0, 0.0)))
    outs = (A.OutputVar("y", A.Range(-1, 1), default=0.0, terms=terms),
            A.OutputVar("s", A.Range(-1, 1), default=0.0, terms=terms,
                        defuzzifier="weighted_sum"))
    rs = ruleset([rule(A.Is("a", "S"), ("y", "lo"), ("s", "lo")),
                  rule(A.Is("a", "M"), ("y", "hi"), ("s", "hi"))], outputs=outs)
    k = compile_ruleset(rs, dtype="float64")
    out = k(np.asarray([[0.25, 0.0]]))
    w_lo, w_hi, z_hi = 0.5, 0.5, 0.25
    assert float(out["y"][0]) == pytest.approx((w_lo * -0.5 + w_hi * z_hi) / (w_lo + w_hi))
    assert float(out["s"][0]) == pytest.approx(w_lo * -0.5 + w_hi * z_hi)


def test_mixed_output_is_a_compile_error():
    terms = (A.Term("c", "constant", (0.1,)), tri("t", -1, 0, 1))
    outs = (A.OutputVar("y", A.Range(-1, 1), default=0.0, terms=terms),)
    with pytest.raises(CompileError):
        compile_ruleset(ruleset([rule(A.Is("a", "S"), ("y", "c"))], outputs=outs))


def test_smooth_output_uses_the_grid():
    terms = (A.Term("n", "gaussian", (-0.5, 0.2)), A.Term("p", "gaussian", (0.5, 0.2)))
    outs = (A.OutputVar("y", A.Range(-1, 1), default=0.0, terms=terms),)
    rs = ruleset([rule(A.Is("a", "S"), ("y", "n")), rule(A.Is("a", "L"), ("y", "p"))],
                 outputs=outs, ops=(("resolution", 401),))
    k = compile_ruleset(rs, dtype="float64", trace_sets=True)
    assert k.ir.static.outputs[0].kind == "grid"
    _, y, trace = k.step_traced(k.init_state(1), np.asarray([[0.2, 0.0]]))
    out = k.named(y)
    mu, grid = np.asarray(trace.sets["y"].mu[0]), np.asarray(trace.sets["y"].grid)
    assert grid.shape == (401,) and grid[0] == pytest.approx(-1 + 1 / 401)
    assert float(out["y"][0]) == pytest.approx(float((mu * grid).sum() / mu.sum()), abs=1e-12)


@pytest.mark.parametrize("method", ["bisector", "mean_of_maximum", "smallest_of_maximum",
                                    "largest_of_maximum"])
def test_maxima_and_bisector_on_a_plateau(method):
    # Only L fires, at 0.5: the set rises on [0, 0.5], is flat 0.5 on [0.5, 1].
    outs = (A.OutputVar("y", A.Range(-1, 1), default=0.0, uses=("lvl",), defuzzifier=method),)
    k = compile_ruleset(ruleset([rule(A.Is("a", "L"), ("y", "L"))], outputs=outs),
                        dtype="float64")
    got = float(k(np.asarray([[0.75, 0.0]]))["y"][0])
    # Area 0.375; half 0.1875 = 0.125 (the ramp) + 0.5 * t on the plateau -> t = 0.125.
    want = {"bisector": 0.625, "mean_of_maximum": 0.75, "smallest_of_maximum": 0.5,
            "largest_of_maximum": 1.0}[method]
    assert got == pytest.approx(want, abs=1e-12)


def test_float32_is_the_default_and_close_to_float64(table64):
    k32 = compile_ruleset(grid_table())
    x = np.random.default_rng(3).random((ROWS, 2))
    out32 = np.asarray(k32(x)["y"])
    assert out32.dtype == np.float32
    np.testing.assert_allclose(out32, np.asarray(table64(x)["y"]), atol=1e-5)


def test_large_batches_run_in_chunks_with_the_same_results():
    from digfuzz.compiler import kernel as kernel_mod

    base = compile_ruleset(grid_table(), dtype="float64")
    small = jax_jit_chunked(kernel_mod, base, chunk=4)
    x = np.random.default_rng(5).random((10, 2))
    x[3, 0] = np.nan
    want = base.step_traced(base.init_state(10), x)
    got = small(base.params, base.init_state(10), x)
    np.testing.assert_array_equal(np.asarray(got[1][:, 0]), np.asarray(base.named(want[1])["y"]))
    np.testing.assert_array_equal(np.asarray(got[2].status), np.asarray(want[2].status))
    np.testing.assert_array_equal(np.asarray(got[0].hold), np.asarray(want[0].hold))


def jax_jit_chunked(kernel_mod, kernel, chunk):
    import jax

    from digfuzz.compiler import kernel_core

    return jax.jit(kernel_mod.chunked(kernel_core.make_step(kernel.static), chunk))


def test_rows_of_a_chunked_batch_equal_single_calls_bit_for_bit():
    """Padding to whole tiles and fixed-order sums: a row's bits do not depend on its batch,
    also above the chunk size (lax.map over slices) and in float32."""
    from digfuzz.compiler import kernel as kernel_mod

    k = compile_ruleset(grid_table())
    n = 2 * kernel_mod.CHUNK + 5
    x = np.random.default_rng(11).random((n, 2)).astype(np.float32)
    _, y, trace = k.step_traced(k.init_state(n), x)
    outs = k.named(y)
    for j in (0, 1, 15, 16, kernel_mod.CHUNK - 1, kernel_mod.CHUNK, n - 1):
        _, y1, t1 = k.step_traced(k.init_state(1), x[j:j + 1])
        o1 = k.named(y1)
        assert np.asarray(outs["y"])[j] == np.asarray(o1["y"])[0], j
        assert np.array_equal(np.asarray(trace.rules)[j], np.asarray(t1.rules)[0]), j


def _step_traced_and_step(kernel):
    x = np.random.default_rng(12).random((37, 2))
    x[5, 1] = np.nan
    state = kernel.init_state(37)
    want_state, want, _ = kernel.step_traced(state, x)
    return (want_state, kernel.named(want)), kernel.step(state, x)


def test_step_on_the_dense_path_gives_the_bits_of_step_traced():
    kernel = compile_ruleset(grid_table(), dtype="float64", use_sparse=False)
    assert kernel.evaluation.startswith("dense: ")
    (want_state, want), (got_state, got) = _step_traced_and_step(kernel)
    np.testing.assert_array_equal(np.asarray(got[:, 0]), np.asarray(want["y"]))
    for key in want_state._fields:
        np.testing.assert_array_equal(np.asarray(getattr(got_state, key)),
                                      np.asarray(getattr(want_state, key)))


def test_step_on_the_sparse_path_gives_the_values_of_step_traced(table64):
    assert table64.evaluation == "sparse"  # a 3x3 table over uniform partitions
    (want_state, want), (got_state, got) = _step_traced_and_step(table64)
    bound = 1e-9 * 2.0  # float64: 1e-9 of the output's width (semantics.md §10)
    np.testing.assert_allclose(np.asarray(got[:, 0]), np.asarray(want["y"]), rtol=0, atol=bound)
    assert np.isfinite(np.asarray(got)).all()  # the NaN row took its default, as in step_traced
    for key in want_state._fields:
        np.testing.assert_allclose(np.asarray(getattr(got_state, key)),
                                   np.asarray(getattr(want_state, key)), rtol=0, atol=bound)


# --- tiny strengths: the set keeps its shape however small the strength ----------------------


def test_points_membership_is_exact_at_and_beyond_its_knots():
    from digfuzz.compiler.membership import points

    p = np.asarray([0.0, 0.0, 1.0, 0.9, 1.5, 1e-30, 1.5, 1e-30])  # padded by its last point
    x = np.asarray([-1.0, 0.0, 1.0, 1.5, 2.0])
    assert np.asarray(points(x, p)).tolist() == [0.0, 0.0, 0.9, 1e-30, 1e-30]


def tiny_strength_ruleset(aggregation, method):
    """Rule strength 1e-30 (x = 2, past the input term's last knot) onto a steep ramp, whose
    clip point rounds onto its foot (50 + 1e-30 * 43.75 == 50), and onto a term whose tail
    1e-25 stays above the strength: y = 1e-30 on (50, 100], w = 1e-30 all over."""
    def pts(name, *xy):
        return A.Term(name, "points", tuple(float(v) for v in xy))
    x = A.InputVar("x", A.Range(0, 2), terms=(pts("a", 0, 0, 1, 0.9, 1.5, 1e-30),))
    outs = tuple(A.OutputVar(name, A.Range(0, 100), default=-1.0, defuzzifier=method, terms=(t,))
                 for name, t in (("y", pts("up", 50, 0, 93.75, 1)), ("w", pts("tail", 0, 1, 50, 1e-25))))
    return A.RuleSet("tiny", operators=(A.OperatorSetting("aggregation", aggregation),),
                     inputs=(x,), outputs=outs,
                     blocks=(A.Block("main", (rule(A.Is("x", "a"), ("y", "up"), ("w", "tail")),)),))


@pytest.mark.parametrize("aggregation", ["max", "bounded_sum", "normalized_sum"])
@pytest.mark.parametrize("method", ["centroid", "bisector"])
def test_a_tiny_strength_keeps_its_whole_output_set(aggregation, method):
    from digfuzz.compiler import reference as ref

    rs = tiny_strength_ruleset(aggregation, method)
    k = compile_ruleset(rs, dtype="float64")
    _, y, trace = k.step_traced(k.init_state(1), np.asarray([[2.0]]))
    out = k.named(y)
    assert float(trace.rules[0, 0]) == 1e-30
    assert float(out["y"][0]) == pytest.approx(75.0, abs=1e-9)
    assert float(out["w"][0]) == pytest.approx(50.0, abs=1e-9)
    _, want, _ = ref.evaluate(rs, {"x": 2.0})
    assert want["y"] == pytest.approx(75.0, abs=1e-9) and want["w"] == pytest.approx(50.0, abs=1e-9)
