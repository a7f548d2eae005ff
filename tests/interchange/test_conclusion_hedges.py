"""Hedges on conclusions through FLL (fuzzylite passes a conclusion's hedged degree on to
the conclusions after it), and their refusal by name in FCL and FIS."""

from __future__ import annotations

import pytest

from digfuzz.dsl import parse_checked
from digfuzz.errors import DslError
from digfuzz.interchange import export_ruleset, import_text

FLL = """Engine: h
InputVariable: x
  enabled: true
  range: 0 1
  lock-range: true
  term: lo Triangle 0 0 1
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
OutputVariable: t
  enabled: true
  range: 0 10
  lock-range: false
  aggregation: none
  defuzzifier: WeightedAverage TakagiSugeno
  default: nan
  lock-previous: false
  term: c Constant 3
RuleBlock: k
  enabled: true
  conjunction: Minimum
  disjunction: Maximum
  implication: Minimum
  activation: General
  rule: if x is lo then s is very a and t is somewhat c
  rule: if x is not lo then s is b
"""


def test_fll_hedges_carry_on_to_later_conclusions():
    rs = import_text(FLL, "h.fll", "fll").ruleset
    first = rs.rules[0].conclusions
    assert [c.hedges for c in first] == [("very",), ("somewhat", "very")]
    assert "t is somewhat very c" in import_text(FLL, "h.fll", "fll").text


def test_fll_writes_each_conclusion_its_own_hedges_and_reads_them_back():
    rs = import_text(FLL, "h.fll", "fll").ruleset
    text = export_ruleset(rs, "fll")
    assert "then s is very a and t is somewhat c" in text
    assert import_text(text, "back.fll", "fll").ruleset.rules == rs.rules


RULESET = """ruleset r
input x in [0, 1] { lo = triangle(0, 0, 1) }
output s in [0, 10] default 5 { a = constant(2)  b = constant(8) }
output t in [0, 10] default 5 { c = constant(3) }
block k {
  rule: if x is lo then s is very a and t is c
}
"""


def test_fll_refuses_a_plain_conclusion_after_a_hedged_one():
    with pytest.raises(DslError) as err:
        export_ruleset(parse_checked(RULESET), "fll")
    d = err.value.diagnostics[0]
    assert d.code == "export-unsupported" and "passes the hedges" in d.message
    assert d.span.line == 6


@pytest.mark.parametrize("fmt", ["fcl", "fis"])
def test_fcl_and_fis_refuse_a_hedged_conclusion_by_name(fmt):
    with pytest.raises(DslError) as err:
        export_ruleset(parse_checked(RULESET), fmt)
    d = err.value.diagnostics[0]
    assert "hedge on a conclusion" in d.message and d.span.line == 6


def test_fcl_refuses_not_in_a_conclusion_at_its_place():
    text = """FUNCTION_BLOCK f
VAR_INPUT x : REAL; END_VAR
VAR_OUTPUT y : REAL; END_VAR
FUZZIFY x
  RANGE := (0 .. 1);
  TERM lo := (0, 1) (1, 0);
END_FUZZIFY
DEFUZZIFY y
  RANGE := (0 .. 1);
  TERM a := (0, 1) (1, 0);
  METHOD : COG;
  DEFAULT := 0;
END_DEFUZZIFY
RULEBLOCK r
  AND : MIN;
  RULE 1 : IF x IS lo THEN y IS NOT a;
END_RULEBLOCK
END_FUNCTION_BLOCK
"""
    with pytest.raises(DslError) as err:
        import_text(text, "f.fcl", "fcl")
    d = err.value.diagnostics[0]
    assert d.code == "unsupported-hedge" and d.span.line == 16
