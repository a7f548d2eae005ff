"""FLL Function terms whose formula reads outputs declared before their own output
(fuzzylite defuzzifies outputs in declaration order): imported as function terms that read
those outputs' values in this tick, exported back unchanged; reading a later output or its
own is refused at the name; FIS and FCL, which have no function terms, refuse by name."""

from __future__ import annotations

import math

import numpy as np
import pytest

from digfuzz.compiler import compile_ruleset
from digfuzz.compiler import reference as ref
from digfuzz.errors import DslError
from digfuzz.interchange import export_ruleset, import_text
from digfuzz.interchange.common import InterchangeError

ENGINE = """Engine: chain
InputVariable: u
  enabled: true
  range: 0.000 4.000
  lock-range: false
  term: low Triangle 0.000 0.000 4.000
  term: high Triangle 0.000 4.000 4.000
OutputVariable: first
  enabled: true
  range: -2.000 2.000
  lock-range: false
  aggregation: none
  defuzzifier: WeightedAverage TakagiSugeno
  default: nan
  lock-previous: true
  term: a Constant 1.500
  term: b Constant -0.500
OutputVariable: second
  enabled: true
  range: -10.000 10.000
  lock-range: false
  aggregation: none
  defuzzifier: WeightedAverage TakagiSugeno
  default: nan
  lock-previous: false
  term: g Function FORMULA
RuleBlock:
  enabled: true
  conjunction: none
  disjunction: none
  implication: none
  activation: General
  rule: if u is low then first is a
  rule: if u is high then first is b
  rule: if u is any then second is g
"""
FORMULA = "fabs(first - u) + cos(u)"


def imported(formula: str = FORMULA, engine: str = ENGINE):
    return import_text(engine.replace("FORMULA", formula), "chain.fll", "fll").ruleset


def test_a_formula_of_an_earlier_output_round_trips_through_fll():
    rs = imported()
    assert rs.outputs[1].terms[0].formula == FORMULA
    text = export_ruleset(rs, "fll")
    assert f"  term: g Function {FORMULA}" in text
    again = import_text(text, "again.fll", "fll").ruleset
    assert [v.name for v in again.outputs] == ["first", "second"]
    assert again.outputs[1].terms[0].formula == FORMULA


@pytest.mark.parametrize("u", [0.0, 0.75, 2.0, 3.5, 4.0])
def test_the_imported_formula_reads_this_ticks_value_of_the_earlier_output(u):
    rs = imported()
    kernel = compile_ruleset(rs, dtype="float64")
    _, y, _ = kernel.step_traced(kernel.init_state(1), np.asarray([[u]]))
    y = kernel.named(y)
    first = (1.5 * (1 - u / 4) - 0.5 * (u / 4)) / 1.0  # the two degrees sum to 1
    want = abs(first - u) + math.cos(u)
    assert float(np.asarray(y["first"])[0]) == pytest.approx(first, abs=1e-12)
    assert float(np.asarray(y["second"])[0]) == pytest.approx(want, abs=1e-12)
    assert ref.evaluate(rs, {"u": u})[1]["second"] == pytest.approx(want, abs=1e-12)


def test_reading_its_own_or_a_later_output_is_refused_at_the_name():
    line = ENGINE.splitlines().index("  term: g Function FORMULA") + 1
    col = len("  term: g Function ") + 1
    with pytest.raises(DslError) as e:
        imported("u + 2 * second")
    d = e.value.first
    assert "the formula of output 'second' reads 'second' itself" in d.message
    assert (d.span.line, d.span.col) == (line, col + len("u + 2 * "))


@pytest.mark.parametrize("fmt", ["fis", "fcl"])
def test_fis_and_fcl_refuse_the_function_term_by_name(fmt):
    with pytest.raises(InterchangeError) as e:
        # midpoint defaults (MATLAB's) and a rule of terms: the formula is all that is left
        plain = ENGINE.replace("lock-previous: true", "lock-previous: false").replace(
            "default: nan", "default: 0.000").replace("u is any", "u is high")
        export_ruleset(imported(engine=plain), fmt)
    assert any("'g'" in d.message and "function" in d.message for d in e.value.diagnostics), \
        [d.message for d in e.value.diagnostics]


@pytest.mark.slow
def test_fuzzylites_approximation_needs_its_rows_in_sequence():
    """takagi_sugeno/approximation matches when replayed one row per tick; as one batch its
    held outputFx at inputX = 10 (no NEAR term holds) would be the midpoint, not the
    previous row's 0.04 fuzzylite wrote."""
    from tests.interchange import conformance

    root = conformance.examples_dir()
    if root is None:
        pytest.skip("pyfuzzylite is not installed")
    example = root / "takagi_sugeno" / "approximation.fll"
    assert conformance.compare(example, root).verdict == "match"
    rs, _, rows, out, _ = conformance.evaluate(example)
    kernel = compile_ruleset(rs, dtype="float64")
    _, batch, _ = kernel.step_traced(kernel.init_state(len(rows)), rows[:, :1])
    batch = kernel.named(batch)
    last = len(rows) - 1
    assert rows[last, 0] == 10.0 and rows[last, 1] == pytest.approx(0.04)
    assert out[last, 0] == pytest.approx(0.04)
    assert float(np.asarray(batch["outputFx"])[last]) == 0.0
