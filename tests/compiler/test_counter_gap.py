"""Counter refractory gap (semantics.md §6): an edge less than N ticks after the last count
is consumed uncounted; a reset ends the gap; gap 0 (or 1, 2) is no gap. Reference and kernel
alike, each checked against sequences worked out by hand."""

from __future__ import annotations

import functools
import importlib.util

import numpy as np
import pytest

from digfuzz.compiler import compile_ruleset, kernel_core, lower
from digfuzz.compiler import reference as ref
from digfuzz.compiler.export import write_export
from digfuzz.runtime.kernels import load_export
from digfuzz.compiler.module import write_module
from digfuzz.dsl import parse_checked
from digfuzz.errors import CompileError
from tests.compiler.test_export import artifact_without

# rule 1's strength is μ_L(x) = x on [0, 1] (a right shoulder), so x is the counted strength;
# z >= 0.5 resets the counter.
TEXT = """ruleset r
input x in [0, 1] { L = right_shoulder(0, 1) }
input z in [0, 1] { H = right_shoulder(0, 1) }
output y in [0, 1] default 0 { up = right_shoulder(0, 1) }
counter n counts rule 1 above 0.5{clauses} reset when z is H
block b {
  rule 1: if x is L then y is up
  rule 2: if n >= 2 then y is up
}
"""
NONE = kernel_core.SINCE_NONE


@functools.lru_cache(maxsize=None)
def ruleset(clauses: str = ""):
    return parse_checked(TEXT.replace("{clauses}", clauses))


@functools.lru_cache(maxsize=None)
def kernel(clauses: str = ""):
    """Every variant here lowers to the same structure, so one compiled step serves them
    all: the others swap in their own lowered numbers (with_params never retraces then)."""
    if not clauses:
        return compile_ruleset(ruleset(""), "float64")
    base, ir = kernel(""), lower(ruleset(clauses))
    assert ir.static == base.static
    return base.with_params(ir.params)


def reference_run(clauses, xs, zs=None):
    """(counts per tick, since per tick) of the reference; NaN in xs faults that tick."""
    state, counts, since = None, [], []
    for k, x in enumerate(xs):
        row = {"x": x, "z": 0.0 if zs is None else zs[k]}
        state, _, trace = ref.evaluate(ruleset(clauses), row, state)
        counts.append(trace["counters"][0])
        since.append(state["since"][0])
    return counts, since


def kernel_run(clauses, xs, zs=None, k=None):
    """The same for the kernel; since is None where the kernel holds 'no gap running'."""
    k = k or kernel(clauses)
    state, counts, since = k.init_state(1), [], []
    for i, x in enumerate(xs):
        rows = np.asarray([[x, 0.0 if zs is None else zs[i]]])
        state, _, trace = k.step_traced(state, rows)
        counts.append(int(np.asarray(trace.counters)[0, 0]))
        s = int(np.asarray(state.since)[0, 0])
        since.append(None if s == NONE else s)
    return counts, since


def both(clauses, xs, zs=None):
    """Counts and since, asserted equal between reference and kernel."""
    got = reference_run(clauses, xs, zs)
    assert kernel_run(clauses, xs, zs) == got
    return got


# high at 0, 2, 4, 7, 8, 9, 11; low (re-arming) in between
XS = [0.6, 0.2, 0.7, 0.1, 0.8, 0.9, 0.0, 0.6, 0.6, 0.6, 0.0, 0.6]


def test_an_edge_inside_the_gap_is_consumed_and_one_after_it_counts():
    counts, since = both(" gap 4 ticks", XS)
    # tick 2: 2 ticks after the count, consumed; tick 4: 4 after, counted; tick 7: 3 after,
    # consumed, and the rule staying high through ticks 8-9 (beyond the gap) counts nothing,
    # because the consumed edge disarmed the counter; tick 11 (re-armed at 10) counts.
    assert counts == [1, 1, 1, 1, 2, 2, 2, 2, 2, 2, 2, 3]
    assert since == [0, 1, 2, 3, 0, 1, 2, 3, 4, 5, 6, 0]
    assert both("", XS)[0] == [1, 1, 2, 2, 3, 3, 3, 4, 4, 4, 4, 5]  # no gap: every edge


def test_the_gap_is_measured_from_the_last_count_not_the_last_edge():
    xs = [0.6, 0.0, 0.6, 0.0, 0.6, 0.0, 0.6]  # an edge every other tick
    assert both(" gap 5 ticks", xs)[0] == [1, 1, 1, 1, 1, 1, 2]
    assert both(" gap 6 ticks", xs)[0] == [1, 1, 1, 1, 1, 1, 2]
    assert both(" gap 7 ticks", xs)[0] == [1, 1, 1, 1, 1, 1, 1]


def test_the_first_edge_counts_because_no_gap_runs_at_the_start():
    counts, since = both(" gap 100 ticks", [0.0, 0.0, 0.9])
    assert counts == [0, 0, 1] and since == [None, None, 0]
    state = kernel(" gap 100 ticks").init_state(3)
    assert np.asarray(state.since).tolist() == [[NONE]] * 3
    assert ref.initial_state(ruleset(" gap 100 ticks"))["since"] == [None]


def test_a_reset_zeroes_the_count_and_ends_the_gap():
    xs = [0.6, 0.0, 0.6, 0.0, 0.6]
    assert both(" gap 10 ticks", xs)[0] == [1, 1, 1, 1, 1]  # edges at 2 and 4 consumed
    counts, since = both(" gap 10 ticks", xs, zs=[0, 0.9, 0, 0, 0])
    assert counts == [1, 0, 1, 1, 1] and since == [0, None, 0, 1, 2]  # the edge at 2 counts
    # a reset in the tick of an edge: that tick's count is 0 and no gap starts
    counts, since = both(" gap 10 ticks", xs, zs=[0, 0, 0.9, 0, 0])
    assert counts == [1, 1, 0, 0, 1] and since == [0, 1, None, None, 0]


@pytest.mark.parametrize("clauses", [" gap 0 ticks", " gap 1 ticks", " gap 2 ticks"])
def test_gaps_below_three_ticks_are_no_gap_bit_for_bit(clauses):
    """Edges are at least two ticks apart, so 0, 1 and 2 never hold one back: counts, the
    armed flag ('prev') and the outputs equal those of no clause, in both implementations."""
    rng = np.random.default_rng(3)
    xs = list(rng.choice([0.0, 0.3, 0.49, 0.5, 0.51, 0.8, 1.0], size=60))
    zs = list(rng.choice([0.0, 0.0, 0.0, 0.0, 0.9], size=60))
    assert reference_run(clauses, xs, zs)[0] == reference_run("", xs, zs)[0]
    r_plain, r_gap = None, None
    for x, z in zip(xs, zs):
        r_plain = ref.evaluate(ruleset(""), {"x": x, "z": z}, r_plain)[0]
        r_gap = ref.evaluate(ruleset(clauses), {"x": x, "z": z}, r_gap)[0]
        assert (r_gap["counts"], r_gap["prev"], r_gap["hold"]) == (
            r_plain["counts"], r_plain["prev"], r_plain["hold"])
    plain, gapped = kernel(""), kernel(clauses)
    s_plain, s_gap = plain.init_state(1), gapped.init_state(1)
    for x, z in zip(xs, zs):
        s_plain, o_plain, _ = plain.step_traced(s_plain, np.asarray([[x, z]]))
        s_gap, o_gap, _ = gapped.step_traced(s_gap, np.asarray([[x, z]]))
        for key in ("counts", "prev", "hold"):
            assert np.array_equal(np.asarray(getattr(s_gap, key)),
                                  np.asarray(getattr(s_plain, key))), key
        assert np.asarray(gapped.named(o_gap)["y"]).tobytes() == \
            np.asarray(plain.named(o_plain)["y"]).tobytes()


def test_a_faulted_row_keeps_the_count_the_flag_and_the_ticks_since():
    """A faulted tick leaves the row's counter state as it was, so it does not advance the
    gap either: the edge at tick 3 is two live ticks after the count, inside a gap of 3."""
    nan = float("nan")
    assert both(" gap 3 ticks", [0.6, 0.0, 0.0, 0.6])[0] == [1, 1, 1, 2]
    counts, since = both(" gap 3 ticks", [0.6, 0.0, nan, 0.6])
    assert counts == [1, 1, 1, 1] and since == [0, 1, 1, 2]
    k = kernel(" gap 3 ticks")
    state, _, _ = k.step_traced(k.init_state(2), np.asarray([[0.6, 0.0], [0.6, 0.0]]))
    after, _, _ = k.step_traced(state, np.asarray([[nan, 0.0], [0.0, 0.0]]))
    for key in ("counts", "prev", "since"):
        assert np.asarray(getattr(after, key))[0].tolist() == \
            np.asarray(getattr(state, key))[0].tolist(), key
    assert np.asarray(after.since)[:, 0].tolist() == [0, 1]  # the live row went on


def test_rows_of_a_batch_equal_single_row_runs_bit_for_bit():
    k = kernel(" rearm below 0.2 gap 3 ticks")
    rng = np.random.default_rng(8)
    n, ticks = 19, 14
    x = rng.choice([0.0, 0.1, 0.3, 0.5, 0.6, 0.9, np.nan], size=(ticks, n, 1))
    z = rng.choice([0.0, 0.0, 0.0, 0.0, 0.0, 0.9], size=(ticks, n, 1))
    steps = np.concatenate([x, z], axis=2)
    batch = k.init_state(n)
    singles = [k.init_state(1) for _ in range(n)]
    for t in range(ticks):
        batch, _, _ = k.step_traced(batch, steps[t])
        singles = [k.step_traced(s, steps[t, j:j + 1])[0] for j, s in enumerate(singles)]
        for key in batch._fields:
            row_bits = [np.asarray(getattr(s, key))[0].tobytes() for s in singles]
            assert [np.asarray(getattr(batch, key))[j].tobytes() for j in range(n)] == row_bits, \
                (t, key)
    assert np.asarray(batch.counts).max() >= 2  # the sequences count, not only consume


def test_with_params_changes_the_gap_without_retracing():
    plain = kernel("")
    gapped = plain.with_params(plain.ir.params._replace(counter_gap=np.asarray([4.0])))
    assert gapped._step is plain._step
    assert kernel_run("", XS, k=gapped) == kernel_run(" gap 4 ticks", XS)
    assert kernel_run("", XS, k=plain) == kernel_run("", XS)
    with pytest.raises(CompileError, match="counter_gap"):
        plain.with_params(plain.ir.params._replace(counter_gap=np.asarray([-2.0])))


def test_float32_kernels_compare_gaps_exactly():
    k32 = compile_ruleset(ruleset(" gap 4 ticks"), "float32")
    assert kernel_run("", XS, k=k32) == reference_run(" gap 4 ticks", XS)
    at_limit = k32.with_params(k32.ir.params._replace(counter_gap=np.asarray([1e7])))
    assert float(at_limit.params.counter_gap[0]) == 1e7  # exact in float32
    assert kernel_run("", XS, k=at_limit)[0] == [1] * len(XS)


def test_lowering_stores_the_gap_as_a_parameter():
    assert lower(ruleset(" gap 25 ticks")).params.counter_gap.tolist() == [25.0]
    assert lower(ruleset()).params.counter_gap.tolist() == [0.0]


def test_a_standalone_module_keeps_the_gap(tmp_path):
    path = write_module(lower(ruleset(" gap 4 ticks")), tmp_path / "gap_mod.py", "float64")
    spec = importlib.util.spec_from_file_location("gap_mod", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    state, counts = mod.init_state(1), []
    for x in XS:
        state, _, trace = mod.step_traced(state, np.asarray([[x, 0.0]]))
        counts.append(int(np.asarray(trace.counters)[0, 0]))
    assert counts == reference_run(" gap 4 ticks", XS)[0]


def test_an_exported_step_keeps_the_gap_and_its_state(tmp_path):
    k = kernel(" gap 4 ticks")
    path = write_export(k, tmp_path / "gap.dfx", "src")
    loaded = load_export(path, source="src")
    assert loaded.header["state"] == ["counts", "prev", "since", "hold"]
    state = loaded.init_state(1)
    assert type(state) is type(k.init_state(1)) and state._fields == k.init_state(1)._fields
    counts = []
    for x in XS:
        state, _, trace = loaded.step_traced(state, np.asarray([[x, 0.0]]))
        counts.append(int(np.asarray(trace.counters)[0, 0]))
    assert counts == reference_run(" gap 4 ticks", XS)[0]
    # an artifact from before the gap state ("since") is refused, not called and crashed
    with pytest.raises(CompileError, match="recompile"):
        load_export(artifact_without(path, "state", tmp_path / "old.dfx"))
