"""What a foreign file allows and digfuzz spells otherwise comes in as the same numbers, with
a warning at the source position and a line in the header comment: terms sharing a name
(fuzzylite's rules mean the last of a name, MATLAB's an index) and an empty range on an
unlocked weighted-average Sugeno output (MATLAB's juggler), which no tool clamps to."""

from __future__ import annotations

import numpy as np
import pytest

from digfuzz.compiler import compile_ruleset
from digfuzz.dsl import parse_checked
from digfuzz.errors import DslError
from digfuzz.interchange import import_text

FLL = """Engine: j
InputVariable: a
  enabled: true
  range: -4.000 4.000
  lock-range: false
  term: lo Ramp 4 -4
  term: hi Ramp -4 4
InputVariable: b
  enabled: true
  range: 0.000 2.000
  lock-range: false
  term: mid Triangle 0 1 2
OutputVariable: theta
  enabled: true
  range: 0.000 0.000
  lock-range: false
  aggregation: none
  defuzzifier: WeightedAverage TakagiSugeno
  default: nan
  lock-previous: false
  term: k Linear -0.5 1 0.25
  term: k Linear 0.5 -1 1
RuleBlock:
  enabled: true
  conjunction: AlgebraicProduct
  disjunction: none
  implication: none
  activation: General
  rule: if a is lo then theta is k
  rule: if a is hi then theta is k with 0.5
"""


def notes(imported):
    return [(d.code, d.span.line, d.span.col) for d in imported.warnings
            if d.code.startswith("import-")]


def test_fll_terms_sharing_a_name_mean_the_last_and_the_empty_range_widens():
    imp = import_text(FLL, "j.fll", "fll")
    theta = imp.ruleset.outputs[0]
    assert [(t.name, t.params) for t in theta.terms] == [
        ("k_2", (0.25, -0.5, 1.0)), ("k", (1.0, 0.5, -1.0))]
    # every value of both terms over a in [-4, 4], b in [0, 2], and the range's 0
    assert (theta.universe.lo, theta.universe.hi) == (-3.0, 4.25)
    assert notes(imp) == [("import-duplicate-term", 21, 9), ("import-widened-range", 15, 10)]
    assert "renamed to 'k_2'" in imp.text and "comes in as [-3, 4.25]" in imp.text
    assert all(len(line) <= 96 for line in imp.text.splitlines() if line.startswith("#"))
    assert parse_checked(imp.text).outputs[0].universe.lo == -3.0


def test_the_widened_output_computes_the_last_terms_weighted_average():
    rs = import_text(FLL, "j.fll", "fll").ruleset
    x = np.array([[-4.0, 0.5], [0.0, 1.0], [2.0, 2.0], [4.0, 0.0]])
    kernel = compile_ruleset(rs, dtype="float64")
    _, y, _ = kernel.step_traced(kernel.init_state(len(x)), x)
    y = kernel.named(y)
    lo, hi = (4 - x[:, 0]) / 8, (x[:, 0] + 4) / 8 * 0.5
    z = 1.0 + 0.5 * x[:, 0] - x[:, 1]  # the last k, fuzzylite's
    np.testing.assert_allclose(np.asarray(y["theta"]), (lo * z + hi * z) / (lo + hi), rtol=1e-12)


@pytest.mark.parametrize("old, new", [
    ("  lock-range: false\n  aggregation: none\n  defuzzifier: WeightedAverage TakagiSugeno",
     "  lock-range: true\n  aggregation: none\n  defuzzifier: WeightedSum TakagiSugeno"),
    ("  term: k Linear -0.5 1 0.25\n  term: k Linear 0.5 -1 1",
     "  term: k Linear -0.5 1 0.25\n  term: k Linear 0.5 -1 1\n  term: f Function a + b"),
])
def test_an_empty_range_that_clamps_or_holds_a_formula_stays_an_error(old, new):
    assert old in FLL
    with pytest.raises(DslError) as err:
        import_text(FLL.replace(old, new), "j.fll", "fll")
    assert err.value.first.code == "empty-universe" and err.value.first.span.line == 15


FIS = """[System]
Name='j'
Type='sugeno'
NumInputs=1
NumOutputs=1
NumRules=2
AndMethod='prod'
OrMethod='max'
ImpMethod='prod'
AggMethod='sum'
DefuzzMethod='wtaver'

[Input1]
Name='a'
Range=[0 1]
NumMFs=2
MF1='m':'trimf',[-1 0 1]
MF2='m':'trimf',[0 1 2]

[Output1]
Name='y'
Range=[0.5 0.5]
NumMFs=2
MF1='c':'constant',[2]
MF2='d':'linear',[-1 0]

[Rules]
1, 1 (1) : 1
2, 2 (1) : 1
"""


def test_fis_renames_the_later_term_its_index_still_means_and_widens_the_range():
    imp = import_text(FIS, "j.fis", "fis")
    rs = imp.ruleset
    assert [t.name for t in rs.inputs[0].terms] == ["m", "m_2"]
    assert [r.premise.term for r in rs.rules] == ["m", "m_2"]
    y = rs.outputs[0]
    assert (y.universe.lo, y.universe.hi, y.default) == (-1.0, 2.0, 0.5)  # MATLAB's midpoint
    assert notes(imp) == [("import-duplicate-term", 18, 5), ("import-widened-range", 22, 7)]
