"""The reference interpreter against hand-computed values (docs/semantics.md)."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st

from digfuzz.compiler import reference as ref
from digfuzz.compiler import reference_defuzz as rd
from digfuzz.compiler import reference_math as rm
from digfuzz.dsl import ast, vocabulary
from tests.profile import examples
from tests.strategies import rulesets

# --- building small rulesets by hand ----------------------------------------------------------


def T(name, shape, *params):
    return ast.Term(name, shape, tuple(float(p) for p in params))


def inp(name, lo, hi, *terms):
    return ast.InputVar(name, ast.Range(float(lo), float(hi)), terms=terms)


def out(name, lo, hi, *terms, default=0.0, defuzzifier=None):
    return ast.OutputVar(name, ast.Range(float(lo), float(hi)), default=default,
                         defuzzifier=defuzzifier, terms=terms)


def rule(premise, *conclusions, weight=None, number=None, name=None):
    concl = tuple(ast.Conclusion(*c) if isinstance(c, tuple) else ast.Conclusion(c) for c in conclusions)
    return ast.Rule(premise, concl, number=number, name=name, weight=weight)


def IS(var, term, *hedges):
    return ast.Is(var, term, tuple(hedges))


def ruleset(inputs, outputs, rules, *, ops=None, facts=(), events=(), counters=()):
    return ast.RuleSet(
        "t", operators=tuple(ast.OperatorSetting(k, v) for k, v in (ops or {}).items()),
        inputs=tuple(inputs), outputs=tuple(outputs), facts=tuple(ast.FactDecl(f) for f in facts),
        events=tuple(events), counters=tuple(counters), blocks=(ast.Block("main", tuple(rules)),),
    )


# An input whose degree for term "a" is the input value itself (right shoulder over [0, 1]).
X = inp("x", 0, 1, T("a", "right_shoulder", 0, 1), T("na", "left_shoulder", 0, 1))
Z = inp("z", 0, 1, T("a", "right_shoulder", 0, 1))
RAMP_UP = T("up", "right_shoulder", 0, 10)
RAMP_DOWN = T("down", "left_shoulder", 0, 10)


def one_output(defuzz, implication="min", alpha=0.5, terms=(RAMP_UP,)):
    rs = ruleset([X], [out("y", 0, 10, *terms, defuzzifier=defuzz)],
                 [rule(IS("x", "a"), ("y", terms[0].name))], ops={"implication": implication})
    return ref.evaluate(rs, {"x": alpha})


# --- shapes, hedges, norms ------------------------------------------------------------------------


@pytest.mark.parametrize("shape,params,x,expected", [
    ("triangle", (0, 2, 4), 1, 0.5), ("triangle", (0, 2, 4), 2, 1.0), ("triangle", (0, 2, 4), 3.5, 0.25),
    ("triangle", (0, 2, 4), -1, 0.0), ("triangle", (0, 2, 4), 4, 0.0),
    ("triangle", (0, 0, 4), 0, 1.0), ("triangle", (0, 0, 4), 1, 0.75), ("triangle", (0, 4, 4), 4, 1.0),
    ("trapezoid", (0, 1, 3, 4), 0.5, 0.5), ("trapezoid", (0, 1, 3, 4), 2, 1.0),
    ("trapezoid", (0, 1, 3, 4), 3.75, 0.25), ("trapezoid", (0, 1, 3, 4), 5, 0.0),
    ("left_shoulder", (1, 3), 0, 1.0), ("left_shoulder", (1, 3), 2.5, 0.25), ("left_shoulder", (1, 3), 3, 0.0),
    ("right_shoulder", (1, 3), 0, 0.0), ("right_shoulder", (1, 3), 2.5, 0.75), ("right_shoulder", (1, 3), 9, 1.0),
    ("points", (0, 0.2, 1, 1, 3, 0), -5, 0.2), ("points", (0, 0.2, 1, 1, 3, 0), 0.5, 0.6),
    ("points", (0, 0.2, 1, 1, 3, 0), 2.5, 0.25), ("points", (0, 0.2, 1, 1, 3, 0), 7, 0.0),
    ("singleton", (2,), 2, 1.0), ("singleton", (2,), 2.0000001, 0.0),
    ("gaussian", (1, 2), 1, 1.0), ("gaussian", (1, 2), 3, math.exp(-0.5)),
    ("bell", (2, 1, 5), 5, 1.0), ("bell", (2, 1, 5), 7, 0.5), ("bell", (2, 2, 5), 9, 1 / 17),
    ("sigmoid", (2, 1), 1, 0.5), ("sigmoid", (2, 1), 2, 1 / (1 + math.exp(-2))), ("sigmoid", (-1e9, 0), 5, 0.0),
    ("s_shape", (0, 4), 0, 0.0), ("s_shape", (0, 4), 1, 0.125), ("s_shape", (0, 4), 2, 0.5),
    ("s_shape", (0, 4), 3, 0.875), ("s_shape", (0, 4), 4, 1.0),
    ("z_shape", (0, 4), 1, 0.875), ("z_shape", (0, 4), 3, 0.125),
    ("pi_shape", (0, 4, 6, 10), 1, 0.125), ("pi_shape", (0, 4, 6, 10), 5, 1.0), ("pi_shape", (0, 4, 6, 10), 9, 0.125),
])
def test_membership(shape, params, x, expected):
    assert rm.membership(shape, params, x) == pytest.approx(expected, abs=1e-15)


def test_every_vocabulary_name_has_an_implementation():
    shapes = set(rm.MEMBERSHIP) | set(rm.SUGENO_SHAPES)
    assert shapes == set(vocabulary.SHAPES)
    assert set(rm.HEDGES) == set(vocabulary.HEDGES)
    assert set(rm.T_NORMS) == set(vocabulary.T_NORMS)
    assert set(rm.S_NORMS) == set(vocabulary.S_NORMS)
    assert set(rm.IMPLICATIONS) == set(vocabulary.IMPLICATIONS)


@pytest.mark.parametrize("hedge,m,expected", [
    ("not", 0.3, 0.7), ("very", 0.5, 0.25), ("somewhat", 0.25, 0.5),
    ("extremely", 0.25, 0.125), ("extremely", 0.75, 0.875), ("extremely", 0.5, 0.5),
    ("seldom", 0.32, 0.4), ("seldom", 0.68, 0.6), ("seldom", 0.5, 0.5),
])
def test_hedges(hedge, m, expected):
    assert rm.HEDGES[hedge](m) == pytest.approx(expected, abs=1e-15)


def test_hedges_apply_right_to_left():
    assert rm.apply_hedges(("not", "very"), 0.5) == 0.75  # not(very(.5))
    assert rm.apply_hedges(("very", "not"), 0.5) == 0.25  # very(not(.5))


A, B = 0.4, 0.8


@pytest.mark.parametrize("name,expected", [
    ("min", 0.4), ("product", 0.32), ("bounded_difference", 0.2), ("drastic", 0.0),
    ("einstein", 0.32 / (2 - (1.2 - 0.32))), ("hamacher", 0.32 / (1.2 - 0.32)), ("nilpotent_min", 0.4),
])
def test_t_norms(name, expected):
    assert rm.T_NORMS[name](A, B) == pytest.approx(expected, abs=1e-15)


@pytest.mark.parametrize("name,expected", [
    ("max", 0.8), ("probabilistic_sum", 0.88), ("bounded_sum", 1.0), ("drastic", 1.0),
    ("einstein_sum", 1.2 / 1.32), ("hamacher_sum", (1.2 - 0.64) / 0.68), ("nilpotent_max", 1.0),
    ("normalized_sum", 1.0), ("unbounded_sum", 1.2),
])
def test_s_norms(name, expected):
    assert rm.S_NORMS[name](A, B) == pytest.approx(expected, abs=1e-15)


def test_hamacher_sum_stays_in_the_unit_interval_near_one():
    # (1 or .3) or 0 or 1: the textbook quotient gave 2.0 here (found by the differential test).
    s = rm.S_NORMS["hamacher_sum"]
    assert rm.fold(s, [s(1.0, 0.3), 0.0, 1.0], 0.0) == 1.0
    for x, y in [(1.0, 1.0), (0.9999999999999999, 1.0), (0.9999999999999999, 0.9999999999999999)]:
        assert 0.0 <= s(x, y) <= 1.0


def test_norm_special_cases():
    assert rm.T_NORMS["drastic"](1.0, 0.3) == 0.3 and rm.T_NORMS["drastic"](0.3, 1.0) == 0.3
    assert rm.T_NORMS["hamacher"](0.0, 0.0) == 0.0
    assert rm.T_NORMS["nilpotent_min"](0.3, 0.5) == 0.0
    assert rm.S_NORMS["drastic"](0.0, 0.3) == 0.3 and rm.S_NORMS["drastic"](0.2, 0.3) == 1.0
    assert rm.S_NORMS["hamacher_sum"](1.0, 1.0) == 1.0
    assert rm.S_NORMS["nilpotent_max"](0.3, 0.5) == 0.5
    assert rm.S_NORMS["normalized_sum"](0.3, 0.5) == 0.8


# --- Mamdani defuzzification, by hand ---------------------------------------------------------------
# right_shoulder(0, 10) clipped at 0.5: μ = y/10 on [0, 5], 0.5 on [5, 10].
# area 15/4, moment 275/12 -> centroid 55/9; half area 15/8 reached at y = 6.25.


@pytest.mark.parametrize("defuzz,expected", [
    ("centroid", 55 / 9), ("bisector", 6.25), ("mean_of_maximum", 7.5),
    ("smallest_of_maximum", 5.0), ("largest_of_maximum", 10.0),
])
def test_min_implication_clipped_ramp(defuzz, expected):
    _, outputs, trace = one_output(defuzz)
    assert outputs["y"] == pytest.approx(expected, abs=1e-12)
    assert trace["rules"] == [0.5] and trace["status"] == [0]


@pytest.mark.parametrize("defuzz,expected", [
    ("centroid", 20 / 3), ("bisector", 10 / math.sqrt(2)), ("mean_of_maximum", 10.0),
    ("smallest_of_maximum", 10.0), ("largest_of_maximum", 10.0),
])
def test_product_implication_scaled_ramp(defuzz, expected):
    _, outputs, _ = one_output(defuzz, implication="product", alpha=0.3)
    assert outputs["y"] == pytest.approx(expected, abs=1e-12)


def test_max_aggregation_of_opposite_ramps_is_flat():
    rs = ruleset([X], [out("y", 0, 10, RAMP_UP, RAMP_DOWN, defuzzifier="centroid")],
                 [rule(IS("x", "a"), ("y", "up")), rule(IS("x", "na"), ("y", "down"))])
    _, outputs, trace = ref.evaluate(rs, {"x": 0.5})
    assert outputs["y"] == pytest.approx(5.0, abs=1e-12)
    # Two plateaus at 0.5 meet in the middle: X* is the whole universe.
    rs2 = ruleset([X], [out("y", 0, 10, RAMP_UP, RAMP_DOWN, defuzzifier="mean_of_maximum")],
                  rs.blocks[0].rules)
    assert ref.evaluate(rs2, {"x": 0.5})[1]["y"] == pytest.approx(5.0, abs=1e-12)


def test_max_aggregation_crossing_is_found():
    # up at 0.8, down at 0.2 (x = 0.8): μ = max(min(.8, y/10), min(.2, 1 - y/10)):
    # 0.2 on [0, 2], y/10 on [2, 8], 0.8 on [8, 10].
    rs = ruleset([X], [out("y", 0, 10, RAMP_UP, RAMP_DOWN, defuzzifier="centroid")],
                 [rule(IS("x", "a"), ("y", "up")), rule(IS("x", "na"), ("y", "down"))])
    area = 0.4 + (0.2 + 0.8) / 2 * 6 + 1.6
    moment = 0.2 * 2 + (8**3 - 2**3) / 30 + 0.8 * (100 - 64) / 2
    assert ref.evaluate(rs, {"x": 0.8})[1]["y"] == pytest.approx(moment / area, abs=1e-12)


def test_bounded_sum_aggregation():
    # Two rules on the same triangle at full strength: min(1, 2·tri), area 7.5, symmetric.
    tri = T("mid", "triangle", 0, 5, 10)
    rs = ruleset([X], [out("y", 0, 10, tri)],
                 [rule(IS("x", "a"), ("y", "mid")), rule(IS("x", "a"), ("y", "mid"))],
                 ops={"aggregation": "bounded_sum"})
    plan = ref.prepare(rs)
    assert plan.outputs[0].exact
    segs = rd.exact_segments([(1.0, "triangle", tri.params)] * 2, 0.0, 10.0, "min", "bounded_sum")
    assert rd.segments_area(segs) == pytest.approx(7.5, abs=1e-12)
    assert ref.evaluate(rs, {"x": 1.0})[1]["y"] == pytest.approx(5.0, abs=1e-12)


def test_normalized_and_unbounded_sum_keep_the_centroid_of_the_sum():
    tri, up = T("mid", "triangle", 0, 5, 10), RAMP_UP
    rules = [rule(IS("x", "a"), ("y", "mid")), rule(IS("x", "a"), ("y", "up"))]
    values = []
    for agg in ("normalized_sum", "unbounded_sum"):
        rs = ruleset([X], [out("y", 0, 10, tri, up)], rules, ops={"aggregation": agg})
        values.append(ref.evaluate(rs, {"x": 1.0})[1]["y"])
    # ∫ y (tri + y/10) / ∫ (tri + y/10) = (5·5 + 1000/30) / (5 + 5)
    assert values[0] == pytest.approx((25 + 100 / 3) / 10, abs=1e-12)
    assert values[1] == pytest.approx(values[0], abs=1e-12)


# A strength far below the term's slope times one ulp: the clip point rounds onto the knot
# (50 + 1e-200 * 43.75 == 50), yet μ = min(1e-200, term) is 1e-200 all over (50, 100].
STEEP_RAMP = T("up", "points", 50, 0, 93.75, 1)


@pytest.mark.parametrize("aggregation", ["max", "bounded_sum", "normalized_sum"])
@pytest.mark.parametrize("defuzz,expected", [("centroid", 75.0), ("bisector", 75.0)])
def test_a_tiny_alpha_clips_a_steep_term_flat(aggregation, defuzz, expected):
    rs = ruleset([X], [out("y", 0, 100, STEEP_RAMP, defuzzifier=defuzz)],
                 [rule(IS("x", "a"), ("y", "up"))], ops={"aggregation": aggregation})
    _, outputs, trace = ref.evaluate(rs, {"x": 1e-200})
    assert trace["rules"] == [1e-200] and trace["status"] == [0]
    assert outputs["y"] == pytest.approx(expected, abs=1e-9)


def test_non_linear_output_uses_the_midpoint_grid():
    g = T("g", "gaussian", 3.0, 1.5)
    rs = ruleset([X], [out("y", 0, 10, g)], [rule(IS("x", "a"), ("y", "g"))], ops={"resolution": 11})
    assert not ref.prepare(rs).outputs[0].exact
    ys = [(k + 0.5) * 10 / 11 for k in range(11)]
    mus = [min(0.7, math.exp(-((y - 3.0) ** 2) / 4.5)) for y in ys]
    expected = sum(y * m for y, m in zip(ys, mus)) / sum(mus)
    assert ref.evaluate(rs, {"x": 0.7})[1]["y"] == pytest.approx(expected, abs=1e-12)


def test_grid_maxima_and_bisector():
    ys = [0.5, 1.5, 2.5, 3.5]
    mus = [0.2, 1.0, 1.0, 0.2]
    assert rd.defuzz_grid(ys, mus, 0.0, 4.0, "mean_of_maximum") == 2.0
    assert rd.defuzz_grid(ys, mus, 0.0, 4.0, "smallest_of_maximum") == 1.5
    assert rd.defuzz_grid(ys, mus, 0.0, 4.0, "largest_of_maximum") == 2.5
    assert rd.defuzz_grid(ys, mus, 0.0, 4.0, "bisector") == pytest.approx(2.0, abs=1e-15)
    assert rd.defuzz_grid(ys, [0.0] * 4, 0.0, 4.0, "centroid") is None


def test_probabilistic_sum_aggregation_is_not_exact():
    rs = ruleset([X], [out("y", 0, 10, RAMP_UP)], [rule(IS("x", "a"), ("y", "up"))],
                 ops={"aggregation": "probabilistic_sum"})
    assert not ref.prepare(rs).outputs[0].exact


# --- Sugeno -----------------------------------------------------------------------------------------


def sugeno_ruleset(defuzz, *terms):
    return ruleset(
        [X, Z], [out("y", 0, 10, *terms, defuzzifier=defuzz)],
        [rule(IS("x", "na"), ("y", terms[0].name)), rule(IS("x", "a"), ("y", terms[1].name))])


def test_sugeno_weighted_average_and_sum():
    lo, hi = T("lo", "constant", 2), T("hi", "singleton", 8)
    assert ref.evaluate(sugeno_ruleset("weighted_average", lo, hi), {"x": 0.75, "z": 0})[1]["y"] == \
        pytest.approx(0.25 * 2 + 0.75 * 8, abs=1e-12)
    assert ref.evaluate(sugeno_ruleset("weighted_sum", lo, hi), {"x": 0.75, "z": 0})[1]["y"] == \
        pytest.approx(6.5, abs=1e-12)
    both = T("big", "constant", 9)
    # weighted_sum is clamped to the universe: 1·9 + ... only one rule fires fully at x = 1.
    rs = ruleset([X, Z], [out("y", 0, 10, both, T("b2", "constant", 9), defuzzifier="weighted_sum")],
                 [rule(IS("x", "a"), ("y", "big")), rule(IS("x", "a"), ("y", "b2"))])
    assert ref.evaluate(rs, {"x": 1.0, "z": 0})[1]["y"] == 10.0


def test_sugeno_linear_term_reads_clamped_inputs():
    lin = T("lin", "linear", 1, 2, 4)  # 1 + 2x + 4z
    rs = sugeno_ruleset(None, T("c", "constant", 0), lin)
    _, outputs, trace = ref.evaluate(rs, {"x": 1.0, "z": 3.0})  # z clamps to 1
    assert outputs["y"] == pytest.approx(1 + 2 + 4, abs=1e-12)
    assert trace["status"] == [ref.CLAMPED]


# --- weights, defaults, faults ------------------------------------------------------------------------


def test_weight_scales_the_firing_strength_before_implication():
    rs = ruleset([X], [out("y", 0, 10, RAMP_UP)], [rule(IS("x", "a"), ("y", "up"), weight=0.5)])
    _, outputs, trace = ref.evaluate(rs, {"x": 1.0})
    assert trace["rules"] == [0.5]
    assert outputs["y"] == pytest.approx(55 / 9, abs=1e-12)  # the same as α = 0.5 unweighted


def test_no_rule_fired_takes_the_default():
    rs = ruleset([X], [out("y", 0, 10, RAMP_UP, default=3.0)], [rule(IS("x", "a"), ("y", "up"))])
    _, outputs, trace = ref.evaluate(rs, {"x": 0.0})
    assert outputs["y"] == 3.0 and trace["status"] == [ref.NO_RULE_FIRED]


def test_hold_keeps_the_previous_value_and_starts_mid_universe():
    rs = ruleset([X], [out("y", 0, 10, RAMP_UP, default=ast.HOLD)], [rule(IS("x", "a"), ("y", "up"))])
    state, outputs, _ = ref.evaluate(rs, {"x": 0.0})
    assert outputs["y"] == 5.0
    state, outputs, _ = ref.evaluate(rs, {"x": 0.5}, state)
    assert outputs["y"] == pytest.approx(55 / 9, abs=1e-12)
    state, outputs, trace = ref.evaluate(rs, {"x": 0.0}, state)
    assert outputs["y"] == pytest.approx(55 / 9, abs=1e-12) and trace["status"] == [ref.NO_RULE_FIRED]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_fault_rows(bad):
    c = ast.CounterDecl("n", 1, 0.5)
    rs = ruleset([X, Z], [out("y", 0, 10, RAMP_UP, default=ast.HOLD)],
                 [rule(IS("x", "a"), ("y", "up"), "f", number=1)], facts=["f"], counters=[c])
    state, _, _ = ref.evaluate(rs, {"x": 0.9, "z": 0})
    state2, outputs, trace = ref.evaluate(rs, {"x": 1.0, "z": bad}, state)
    assert state2 == state  # untouched
    assert outputs["y"] == state["hold"][0]
    assert trace["status"] == [ref.NO_RULE_FIRED | ref.SENSOR_FAULT]
    assert trace["rules"] == [0.0] and trace["facts"] == [0.0]


def test_clamping_sets_the_status_bit_and_uses_the_edge():
    rs = ruleset([X], [out("y", 0, 10, RAMP_UP)], [rule(IS("x", "a"), ("y", "up"))])
    _, o1, t1 = ref.evaluate(rs, {"x": 7.0})
    _, o2, t2 = ref.evaluate(rs, {"x": 1.0})
    assert o1 == o2 and t1["status"] == [ref.CLAMPED] and t2["status"] == [0]


def test_any_and_hedged_any():
    rs = ruleset([X], [out("y", 0, 10, RAMP_UP)],
                 [rule(IS("x", None, "very"), ("y", "up")), rule(IS("x", None, "not"), ("y", "up"))])
    assert ref.evaluate(rs, {"x": 0.2})[2]["rules"] == [1.0, 0.0]


def test_connectives_fold_left():
    prem = ast.And((IS("x", "a"), IS("z", "a"), ast.Not(IS("x", "a"))))
    rs = ruleset([X, Z], [out("y", 0, 10, RAMP_UP)], [rule(prem, ("y", "up")),
                 rule(ast.Or((IS("x", "a"), IS("z", "a"))), ("y", "up"))],
                 ops={"and": "product", "or": "probabilistic_sum"})
    alphas = ref.evaluate(rs, {"x": 0.5, "z": 0.4})[2]["rules"]
    assert alphas == pytest.approx([0.5 * 0.4 * 0.5, 0.5 + 0.4 - 0.2], abs=1e-15)


# --- facts, events, counters ------------------------------------------------------------------------


def test_facts_chain_in_topological_order():
    # The rule reading g comes first in the source; g needs f; f needs the input.
    rules = [rule(ast.FactRef("g"), ("y", "up")),
             rule(ast.And((ast.FactRef("f"), IS("z", "a"))), "g"),
             rule(IS("x", "a"), "f"), rule(IS("x", "na"), "f")]
    rs = ruleset([X, Z], [out("y", 0, 10, RAMP_UP)], rules, facts=["f", "g"])
    assert ref.prepare(rs).order == (2, 3, 1, 0)
    _, _, trace = ref.evaluate(rs, {"x": 0.3, "z": 0.6})
    assert trace["facts"] == pytest.approx([0.7, 0.6])  # f = max(.3, .7); g = min(f, .6)
    assert trace["rules"] == pytest.approx([0.6, 0.6, 0.3, 0.7])


def test_events_use_their_threshold():
    ev = [ast.EventDecl("hi", 0.6), ast.EventDecl("lo", 0.5)]
    rs = ruleset([X], [out("y", 0, 10, RAMP_UP)],
                 [rule(IS("x", "a"), ("y", "up"), "hi", "lo")], events=ev)
    assert ref.evaluate(rs, {"x": 0.5})[2]["events"] == [False, True]
    assert ref.evaluate(rs, {"x": 0.6})[2]["events"] == [True, True]


def counter_ruleset(reset=None, threshold=0.5, ref_by=1):
    c = ast.CounterDecl("n", ref_by, threshold, reset)
    rules = [rule(IS("x", "a"), ("y", "up"), number=1, name="dig"),
             rule(ast.CounterCmp("n", ">=", 2), ("y", "up"), number=2)]
    return ruleset([X, Z], [out("y", 0, 10, RAMP_UP)], rules, counters=[c])


def run_ticks(rs, rows):
    state, traces = None, []
    for row in rows:
        state, _, trace = ref.evaluate(rs, row, state)
        traces.append(trace)
    return state, traces


@pytest.mark.parametrize("ref_by", [1, "dig"])
def test_counter_counts_rising_edges_and_is_read_next_tick(ref_by):
    xs = [0.0, 0.6, 0.7, 0.2, 0.5, 0.4, 0.9]
    state, traces = run_ticks(counter_ruleset(ref_by=ref_by), [{"x": v, "z": 0} for v in xs])
    assert [t["counters"] for t in traces] == [[0], [1], [1], [1], [2], [2], [3]]
    # `n >= 2` reads the count as of the previous tick: true from the tick after the 2nd edge.
    assert [t["rules"][1] for t in traces] == [0, 0, 0, 0, 0, 1, 1]
    assert state["prev"] == [0.9] and state["counts"] == [3]


def test_counter_reset_wins_over_an_edge():
    rs = counter_ruleset(reset=IS("z", "a"))
    rows = [{"x": 0.6, "z": 0}, {"x": 0.0, "z": 0}, {"x": 0.8, "z": 0.5}, {"x": 0.0, "z": 0.49},
            {"x": 0.7, "z": 0}]
    _, traces = run_ticks(rs, rows)
    assert [t["counters"][0] for t in traces] == [1, 1, 0, 0, 1]


def test_evaluate_batch_matches_rows():
    rs = counter_ruleset()
    rows = [{"x": 0.1 * k, "z": 0.0} for k in range(8)]
    states, outputs, trace = ref.evaluate_batch(rs, rows)
    for k, row in enumerate(rows):
        s, o, t = ref.evaluate(rs, row)
        assert states[k] == s and outputs["y"][k] == o["y"] and trace["rules"][k] == t["rules"]


# --- properties over generated rulesets ---------------------------------------------------------------


# Each example costs a 10^5-cell Python integral: few examples, and no long shrinking.
@settings(max_examples=examples(12), deadline=None, suppress_health_check=[HealthCheck.too_slow],
          phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.target])
@given(st.data())
def test_exact_centroid_matches_a_dense_integral(data):
    """The closed-form centroid against a brute-force 10^5-cell integral from samples of μ
    (bisected where μ jumps, so jumps and ramps to tiny strengths are held to it too)."""
    rs = data.draw(rulesets(mamdani_only=True, piecewise_linear_only=True, stateful=False,
                            max_outputs=1, max_inputs=2,
                            operators={"defuzzifier": ["centroid"], "implication": ["min", "product"],
                                       "aggregation": ["max", "bounded_sum", "normalized_sum"]}))
    plan = ref.prepare(rs)
    var = plan.outputs[0].var
    assume(var.defuzzifier in (None, "centroid"))
    row = {v.name: data.draw(st.floats(v.universe.lo, v.universe.hi)) for v in rs.inputs}
    _, outputs, trace = ref.evaluate(rs, row)
    assume(not trace["status"][0] & ref.NO_RULE_FIRED)
    mu = ref.output_membership(rs, row, var.name)  # NSUM's scale does not move the centroid
    dense = rd.dense_centroid(mu, var.universe.lo, var.universe.hi)
    assume(math.isfinite(dense))
    width = var.universe.hi - var.universe.lo
    assert abs(outputs[var.name] - dense) <= 1e-6 * width


def _check():
    try:
        from digfuzz.dsl import check
    except ImportError:
        return None
    return check


@pytest.mark.skipif(_check() is None, reason="digfuzz.dsl.check not available yet")
@settings(max_examples=examples(200), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(rulesets())
def test_generated_rulesets_check_clean(rs):
    errors = [d for d in _check()(rs) if getattr(d, "severity", "error") == "error"]
    assert errors == []
