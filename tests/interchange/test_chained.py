"""fuzzylite's chained engines through FLL: an output's term read in a premise comes in as a
fact that every rule concluding that term also concludes; where fuzzylite's rule order would
give another degree, the read is refused at its place."""

from __future__ import annotations

import numpy as np
import pytest

from digfuzz.compiler import reference as ref
from digfuzz.errors import DslError
from digfuzz.interchange import import_text

HEAD = """Engine: chain
InputVariable: x
  enabled: true
  range: 0 1
  lock-range: true
  term: lo Triangle 0 0 1
  term: hi Triangle 0 1 1
  term: Power_is_LOW Triangle 0 0.5 1
OutputVariable: Power
  enabled: true
  range: 0 1
  lock-range: true
  aggregation: Maximum
  defuzzifier: Centroid 1000
  default: nan
  lock-previous: false
  term: LOW Triangle 0 0 0.5
  term: HIGH Triangle 0.5 1 1
OutputVariable: Inverse
  enabled: true
  range: 0 1
  lock-range: true
  aggregation: Maximum
  defuzzifier: Centroid 1000
  default: nan
  lock-previous: false
  term: LOW Triangle 0 0 0.5
  term: HIGH Triangle 0.5 1 1
RuleBlock: k
  enabled: true
  conjunction: Minimum
  disjunction: Maximum
  implication: Minimum
  activation: General
"""
RULES = """  rule: if x is lo then Power is LOW with 0.5
  rule: if x is Power_is_LOW then Power is LOW
  rule: if x is hi then Power is HIGH
  rule: if Power is LOW then Inverse is HIGH
  rule: if Power is not HIGH then Inverse is LOW
"""


def chained(rules: str = RULES):
    return import_text(HEAD + rules, "chain.fll", "fll")


def test_a_read_output_term_is_a_fact_of_its_concluding_rules():
    imported = chained()
    rs = imported.ruleset
    # the input term already holds the plain name: the fact takes the next free one
    assert [f.name for f in rs.facts] == ["Power_is_LOW_2", "Power_is_HIGH"]
    first = rs.rules[0].conclusions
    assert [(c.target, c.term) for c in first] == [("Power", "LOW"), ("Power_is_LOW_2", None)]
    assert "if not Power_is_HIGH then Inverse is LOW" in imported.text
    assert [d.code for d in imported.warnings].count("import-chained") == 2


@pytest.mark.parametrize("x", [0.0, 0.2, 0.5, 0.8, 1.0])
def test_the_fact_has_fuzzylites_degree(x):
    rs = chained().ruleset
    _, _, trace = ref.evaluate(rs, {"x": x})
    lo, hi, mid = 1 - x, x, 1 - abs(2 * x - 1)
    # fuzzylite: Maximum over the activated LOW terms so far (weight included)
    assert trace["facts"] == pytest.approx([max(0.5 * lo, mid), hi])


def test_fuzzylite_gives_the_same_outputs():
    fl = pytest.importorskip("fuzzylite")
    from digfuzz.compiler import compile_ruleset

    text = HEAD + RULES
    engine = fl.FllImporter().from_string(text)
    xs = np.linspace(0, 1, 41)
    engine.input_variables[0].value = xs
    engine.process()
    want = np.stack([np.asarray(v.value) for v in engine.output_variables], axis=1)
    y = compile_ruleset(import_text(text, "c.fll", "fll").ruleset, dtype="float64")(xs[:, None])
    got = np.stack([np.asarray(y["Power"]), np.asarray(y["Inverse"])], axis=1)
    assert np.array_equal(np.isnan(got), np.isnan(want))
    assert np.nanmax(np.abs(got - want)) <= 1e-6  # the same 1000-midpoint grid both sides


@pytest.mark.parametrize("rules, line, what", [
    # read before a rule that concludes it: fuzzylite's degree depends on the order
    ("  rule: if Power is LOW then Inverse is HIGH\n  rule: if x is lo then Power is LOW\n",
     36, "read before"),
    # a rule reading what it concludes
    ("  rule: if x is lo or Power is LOW then Power is LOW\n", 35, "read before"),
    ("  rule: if x is lo then Power is LOW\n  rule: if Power is very LOW then Inverse is HIGH\n",
     36, "hedge"),
    ("  rule: if x is lo then Power is very LOW\n  rule: if Power is LOW then Inverse is HIGH\n",
     35, "hedged conclusion"),
    ("  rule: if x is lo then Power is LOW\n  rule: if Power is any then Inverse is HIGH\n",
     36, "chained"),
])
def test_order_dependent_reads_are_refused_at_their_place(rules, line, what):
    with pytest.raises(DslError) as err:
        chained(rules)
    d = err.value.diagnostics[0]
    assert d.code == "unsupported" and d.span.line == line and what in d.hint


def test_a_sugeno_output_read_without_a_common_aggregation_is_refused():
    text = HEAD.replace("""  lock-range: true
  aggregation: Maximum
  defuzzifier: Centroid 1000
  default: nan
  lock-previous: false
  term: LOW Triangle 0 0 0.5
  term: HIGH Triangle 0.5 1 1
OutputVariable: Inverse""", """  lock-range: false
  aggregation: none
  defuzzifier: WeightedAverage TakagiSugeno
  default: nan
  lock-previous: false
  term: LOW Constant 0.2
  term: HIGH Constant 0.8
OutputVariable: Inverse""")
    with pytest.raises(DslError) as err:
        import_text(text + "  rule: if x is lo then Power is LOW\n"
                    "  rule: if Power is LOW then Inverse is HIGH\n", "s.fll", "fll")
    assert "Sugeno" in err.value.diagnostics[0].hint


def test_a_read_term_concluded_under_an_activation_method_is_refused_by_name():
    with pytest.raises(DslError) as err:
        import_text(HEAD.replace("activation: General", "activation: Highest 2") + RULES,
                    "h.fll", "fll")
    d = err.value.diagnostics[0]
    assert d.span.line == 35 and "activation method" in d.hint
