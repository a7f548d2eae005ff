"""Activation methods through FLL (`activation:` of a RuleBlock, each fuzzylite method and its
parameters), and their refusal by name in FCL and FIS."""

from __future__ import annotations

import pytest

from digfuzz.dsl import ast, parse_checked
from digfuzz.errors import DslError
from digfuzz.interchange import export_ruleset, import_text

FLL = """Engine: a
InputVariable: x
  enabled: true
  range: 0 1
  lock-range: true
  term: lo Triangle 0 0 1
  term: hi Triangle 0 1 1
OutputVariable: s
  enabled: true
  range: 0 10
  lock-range: false
  aggregation: none
  defuzzifier: WeightedAverage TakagiSugeno
  default: nan
  lock-previous: false
  term: a Constant 2
  term: b Constant 8
RuleBlock: k
  enabled: true
  conjunction: Minimum
  disjunction: Maximum
  implication: Minimum
  activation: ACTIVATION
  rule: if x is lo then s is a
  rule: if x is hi then s is b
"""


A = ast.Activation


@pytest.mark.parametrize("line, want, written", [
    ("General", None, "General"),
    ("First 2 0.25", A("first", count=2, above=0.25), "First 2 0.25"),
    ("Last", A("last"), "Last 1 0"),  # fuzzylite reads First and Last with both or none
    ("Highest 3", A("highest", count=3), "Highest 3"),
    ("Lowest 1", A("lowest", count=1), "Lowest 1"),
    ("Proportional", A("proportional"), "Proportional"),
    ("Threshold >= 0.4", A("threshold", comparison=">=", value=0.4), "Threshold >= 0.4"),
    ("Threshold != 0", A("threshold", comparison="!=", value=0.0), "Threshold != 0"),
    ("Threshold", A("threshold"), "Threshold > 0"),
])
def test_fll_maps_every_method_and_writes_it_back(line, want, written):
    imported = import_text(FLL.replace("ACTIVATION", line), "a.fll", "fll")
    assert imported.ruleset.blocks[0].activation == want
    text = export_ruleset(imported.ruleset, "fll")
    assert f"  activation: {written}\n" in text
    assert import_text(text, "b.fll", "fll").ruleset.rules == imported.ruleset.rules


@pytest.mark.parametrize("line, code", [
    ("Sometimes", "unsupported"), ("Highest 1 2", "fll-syntax"), ("Threshold ~ 1", "fll-syntax"),
    ("Proportional 1", "fll-syntax"), ("First x 0.5", "bad-number"),
])
def test_fll_refuses_a_bad_activation_at_its_line(line, code):
    with pytest.raises(DslError) as err:
        import_text(FLL.replace("ACTIVATION", line), "a.fll", "fll")
    d = err.value.diagnostics[0]
    assert d.code == code and d.span.line == 23


def test_the_checker_refuses_what_fll_says_badly_at_the_fll_line():
    with pytest.raises(DslError) as err:
        import_text(FLL.replace("ACTIVATION", "Highest 0"), "a.fll", "fll")
    d = err.value.diagnostics[0]
    assert d.code == "bad-activation" and d.span.line == 23


RULESET = """ruleset r
input x in [0, 1] { lo = triangle(0, 0, 1) }
output y in [0, 1] default 0 { a = triangle(0, 0, 1) }
block k activation highest 2 {
  rule: if x is lo then y is a
}
"""


@pytest.mark.parametrize("fmt", ["fcl", "fis"])
def test_fcl_and_fis_refuse_an_activation_method_by_name(fmt):
    with pytest.raises(DslError) as err:
        export_ruleset(parse_checked(RULESET), fmt)
    d = err.value.diagnostics[0]
    assert "activation highest" in d.message and d.span.line == 4
