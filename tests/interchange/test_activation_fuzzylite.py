"""fuzzylite itself against digfuzz on engines with every activation method and hedged
conclusions (slow: fuzzylite evaluates these one row at a time)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.interchange import conformance

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(conformance.examples_dir() is None, reason="pyfuzzylite is not installed"),
]

ENGINE = """Engine: act
InputVariable: x
  enabled: true
  range: 0 1
  lock-range: true
  term: lo Triangle 0 0 0.7
  term: mid Triangle 0.1 0.5 0.9
  term: hi Triangle 0.3 1 1
InputVariable: u
  enabled: true
  range: 0 1
  lock-range: true
  term: s Ramp 1 0
  term: b Ramp 0 1
OutputVariable: s
  enabled: true
  range: 0 10
  lock-range: false
  aggregation: none
  defuzzifier: WeightedAverage TakagiSugeno
  default: nan
  lock-previous: false
  term: a Constant 2
  term: c Constant 5
  term: e Linear 4 3 1
OutputVariable: m
  enabled: true
  range: 0 1
  lock-range: true
  aggregation: Maximum
  defuzzifier: Centroid 1000
  default: nan
  lock-previous: false
  term: l Triangle 0 0 0.6
  term: r Triangle 0.4 1 1
RuleBlock: k
  enabled: true
  conjunction: Minimum
  disjunction: Maximum
  implication: Minimum
  activation: ACTIVATION
  rule: if x is lo and u is s then s is a and m is very l
  rule: if x is mid then s is c and m is r with 0.8
  rule: if x is hi or u is b then s is somewhat e
  rule: if x is lo and u is b then s is c and m is not r
  rule: if x is very hi then m is r
"""

METHODS = ["General", "First 2 0.2", "Last 2 0", "Highest 2", "Lowest 2", "Proportional",
           "Threshold >= 0.3", "Threshold < 0.5"]


@pytest.mark.parametrize("method", METHODS)
def test_fuzzylite_agrees_with_digfuzz(method):
    import fuzzylite as fl

    from digfuzz.compiler import compile_ruleset
    from digfuzz.interchange import import_text

    text = ENGINE.replace("ACTIVATION", method)
    rs = import_text(text, "act.fll", "fll").ruleset
    engine = fl.FllImporter().from_string(text)
    x = np.random.default_rng(7).random((120, 2))
    x[:8] = [[0, 0], [1, 1], [0.5, 0.5], [0.3, 0.7], [0.7, 0.3], [0.2, 1], [1, 0], [0.35, 0.5]]
    want = np.empty((len(x), 2))
    for i, row in enumerate(x):
        for var, value in zip(engine.input_variables, row):
            var.value = np.float64(value)
        engine.process()
        want[i] = [np.asarray(v.value).item() for v in engine.output_variables]
    y = compile_ruleset(rs, dtype="float64")(x)
    got = np.stack([np.asarray(y["s"]), np.asarray(y["m"])], axis=1)
    assert np.array_equal(np.isnan(got), np.isnan(want))
    ok = ~np.isnan(want)
    diff = np.abs(got - want)[ok]
    bound = np.broadcast_to([conformance.SUGENO_BOUND * 10, conformance.MAMDANI_BOUND],
                            got.shape)[ok]
    assert np.all(diff <= bound), (method, float(diff.max()))
