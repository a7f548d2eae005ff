"""Each format's reader: what maps, and every refusal positioned at the construct."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from digfuzz.dsl import ast, format_source, parse_checked
from digfuzz.dsl.parser import parse
from digfuzz.errors import DslError
from digfuzz.interchange import ImportOptions, export_ruleset, import_text
from digfuzz.interchange.common import InterchangeError
from tests.profile import examples

FLL = """Engine: dimmer
InputVariable: ambient
  enabled: true
  range: 0.000 1.000
  lock-range: false
  term: DARK Triangle 0.000 0.250 0.500
  term: BRIGHT Bell 0.75 0.25 2
OutputVariable: power
  enabled: true
  range: 0.000 2.000
  lock-range: false
  aggregation: Maximum
  defuzzifier: Centroid 200
  default: 1.5
  lock-previous: false
  term: LOW Gaussian 0.5 0.2
  term: HIGH Sigmoid 1.5 8
OutputVariable: gain
  enabled: true
  range: 0 10
  lock-range: false
  aggregation: none
  defuzzifier: WeightedAverage TakagiSugeno
  default: nan
  lock-previous: false
  term: k Linear 2 3
RuleBlock:
  enabled: true
  conjunction: AlgebraicProduct
  disjunction: none
  implication: Minimum
  activation: General
  rule: if ambient is very DARK then power is HIGH and gain is k with 0.5
  rule: if ambient is not BRIGHT then power is LOW
"""


def fll(text: str = FLL, **options):
    return import_text(text, "d.fll", "fll", ImportOptions(**options))


def test_fll_maps_shapes_parameters_and_operators():
    rs = fll(nan_default="midpoint").ruleset
    terms = {t.name: (t.shape, t.params) for v in rs.inputs + rs.outputs for t in v.terms}
    assert terms["BRIGHT"] == ("bell", (0.25, 2.0, 0.75))  # fuzzylite: center, width, slope
    assert terms["HIGH"] == ("sigmoid", (8.0, 1.5))  # fuzzylite: inflection, slope
    assert terms["k"] == ("linear", (3.0, 2.0))  # fuzzylite puts the constant last
    ops = {s.key: s.value for s in rs.operators}
    assert ops == {"and": "product", "implication": "min", "resolution": 200}
    gain = rs.outputs[1]
    assert gain.default == 5.0 and rs.rules[0].weight == 0.5
    assert rs.rules[0].premise.hedges == ("very",)


def test_the_imported_text_is_canonical_and_checks():
    imported = fll(nan_default="hold")
    text = imported.text
    assert "# Imported from d.fll (fuzzylite FLL)" in text
    assert format_source(text, "d.fz") == text
    assert parse(text, "d.fz") == imported.ruleset


def position(err: DslError) -> tuple[str, int, int]:
    d = err.first
    return d.code, d.span.line, d.span.col


def test_a_nan_default_imports_as_default_nan_and_exports_back():
    rs = fll().ruleset
    assert [v.default for v in rs.outputs] == [1.5, ast.NAN]
    text = export_ruleset(rs, "fll")
    assert "  default: nan\n  lock-previous: false" in text
    assert import_text(text, "back.fll", "fll").ruleset.outputs[1].default == ast.NAN
    plain = parse_checked("ruleset p\ninput x in [0, 1] { a = triangle(0, 0.5, 1) }\n"
                          "output y in [0, 1] default nan { b = triangle(0, 0.5, 1) }\n"
                          "block k { rule: if x is a then y is b }\n")
    for fmt, why in (("fcl", "default nan: FCL's DEFAULT"), ("fis", "default nan: MATLAB")):
        with pytest.raises(InterchangeError, match=why):
            export_ruleset(plain, fmt)


@pytest.mark.parametrize("old, new, code, line, col", [
    ("term: DARK Triangle 0.000 0.250 0.500", "term: DARK Function y + 1", "bad-formula", 6, 23),
    ("then power is HIGH and", "then power is any and", "unsupported-hedge", 33, 38),
    ("activation: General", "activation: Sometimes", "unsupported", 32, 15),
    ("implication: Minimum", "implication: AlgebraicSum", "unsupported-operators", 31, 16),
    ("WeightedAverage TakagiSugeno", "WeightedAverage Tsukamoto", "unsupported", 23, 16),
    ("term: DARK Triangle 0.000 0.250 0.500", "term: DARK Triangle 0 0.25 0.5 0.8",
     "unsupported-term", 6, 9),
    ("range: 0.000 2.000", "range: 0.000 nan", "non-finite", 10, 10),
    ("rule: if ambient is not BRIGHT", "rule: if ambient is not BRIGHT or", "fll-syntax", 34, 42),
    ("  enabled: true\n  range: 0.000 1.000", "  enabled: false\n  range: 0.000 1.000",
     "unsupported", 3, 12),
])
def test_fll_refusals_name_the_construct_at_its_place(old, new, code, line, col):
    assert old in FLL
    with pytest.raises(DslError) as e:
        fll(FLL.replace(old, new, 1), nan_default=0)
    assert position(e.value) == (code, line, col)


def test_checker_errors_point_into_the_source_file():
    bad = FLL.replace("term: DARK Triangle 0.000 0.250 0.500", "term: DARK Triangle 0.5 0.25 0")
    with pytest.raises(DslError) as e:
        fll(bad, nan_default=0)
    d = e.value.first
    assert (d.code, d.span.file, d.span.line) == ("degenerate-term", "d.fll", 6)


def test_a_keyword_as_a_name_is_renamed_and_said():
    text = FLL.replace("ambient", "input")
    imported = fll(text, nan_default=0)
    assert imported.ruleset.inputs[0].name == "input_"
    assert "# Renamed input to input_: 'input' is a digfuzz keyword." in imported.text


def test_the_size_limit_of_the_fz_loader_holds():
    with pytest.raises(DslError) as e:
        fll(FLL + "#" * (1 << 20), nan_default=0)
    assert e.value.first.code == "limit-size"


FIS = """[System]
Name='t'
Type='mamdani'
NumInputs=1
NumOutputs=1
NumRules=2
AndMethod='min'
OrMethod='max'
ImpMethod='prod'
AggMethod='sum'
DefuzzMethod='bisector'

[Input1]
Name='x'
Range=[0 1]
NumMFs=2
MF1='lo':'gaussmf',[0.2 0]
MF2='hi':'gbellmf',[0.3 2 1]

[Output1]
Name='y'
Range=[-1 1]
NumMFs=2
MF1='neg':'trimf',[-1 -0.5 0]
MF2='pos':'trapmf',[0 0.5 1 1]

[Rules]
1, 1 (1) : 1
-2, 2 (0.5) : 1
"""


def test_fis_maps_matlab_parameter_orders_and_the_midpoint_default():
    rs = import_text(FIS, "t.fis", "fis").ruleset
    lo, hi = rs.inputs[0].terms
    assert (lo.shape, lo.params) == ("gaussian", (0.0, 0.2))  # MATLAB: [sigma c]
    assert (hi.shape, hi.params) == ("bell", (0.3, 2.0, 1.0))  # gbellmf [a b c]
    y = rs.outputs[0]
    ops = {s.key: s.value for s in rs.operators}
    assert y.default == 0.0 and ops["defuzzifier"] == "bisector"
    assert ops["aggregation"] == "unbounded_sum" and ops["implication"] == "product"
    assert rs.rules[1].premise.hedges == ("not",) and rs.rules[1].weight == 0.5
    assert export_ruleset(rs, "fis").split("[Rules]")[1] == FIS.split("[Rules]")[1]


@pytest.mark.parametrize("old, new, code, line", [
    ("'gaussmf',[0.2 0]", "'dsigmf',[5 0 5 1]", "unsupported-term", 17),
    ("-2, 2 (0.5) : 1", "-2, -2 (0.5) : 1", "unsupported", 29),
    ("-2, 2 (0.5) : 1", "-2 1, 2 (0.5) : 1", "fis-syntax", 29),
    ("AndMethod='min'", "AndMethod='custom'", "unsupported-operators", 7),
    ("DefuzzMethod='bisector'", "DefuzzMethod='wtsum'", "unsupported", 11),
])
def test_fis_refusals_are_positioned(old, new, code, line):
    with pytest.raises(DslError) as e:
        import_text(FIS.replace(old, new), "t.fis", "fis")
    assert (e.value.first.code, e.value.first.span.line) == (code, line)


FCL = """FUNCTION_BLOCK plant
VAR_INPUT
  x : REAL;
END_VAR
VAR_OUTPUT
  y : REAL;
  z : REAL;
END_VAR
FUZZIFY x
  TERM lo := (0, 1) (0.5, 0);
  TERM hi := trian 0.25 1 1;
END_FUZZIFY
DEFUZZIFY y
  RANGE := (0 .. 10);
  TERM a := 2;
  TERM b := 8;
  METHOD : COGS;
  DEFAULT := NC;
END_DEFUZZIFY
DEFUZZIFY z
  RANGE := (0 .. 1);
  TERM c := gbell 0.2 2 0.5;
  METHOD : COA;
  DEFAULT := 0;
END_DEFUZZIFY
RULEBLOCK main
  AND : PROD;
  ACT : MIN;
  ACCU : MAX;
  RULE 1 : IF x IS lo AND NOT (x IS hi) THEN y IS a, z IS c;
  RULE 2 : IF x IS NOT lo THEN y IS b WITH 0.8;
END_RULEBLOCK
END_FUNCTION_BLOCK
"""


def test_fcl_maps_points_singletons_nc_and_accu():
    imported = import_text(FCL, "p.fcl", "fcl")
    rs = imported.ruleset
    assert rs.inputs[0].universe.lo == 0.0 and rs.inputs[0].universe.hi == 1.0  # from its terms
    assert rs.inputs[0].terms[0].shape == "points"
    y, z = rs.outputs
    assert y.default == "hold" and y.terms[0].params == (2.0,) and z.defuzzifier == "bisector"
    # ACCU MAX holds for the singleton output too: a sugeno-aggregation warning says so
    assert {s.key: s.value for s in rs.operators}["aggregation"] == "max"
    assert [w.code for w in imported.warnings if w.code == "sugeno-aggregation"]


def test_fcl_syntax_errors_are_positioned():
    with pytest.raises(DslError) as e:
        import_text(FCL.replace("TERM a := 2;", "TERM a := 2"), "p.fcl", "fcl")
    assert (e.value.first.code, e.value.first.span.line) == ("fcl-syntax", 16)
    with pytest.raises(DslError) as e:
        import_text(FCL.replace("trian 0.25 1 1", "cosine 1 0.5"), "p.fcl", "fcl")
    assert (e.value.first.code, e.value.first.span.line) == ("unsupported-term", 11)


def test_a_truncated_fcl_file_is_an_error_at_its_end():
    cut = FCL[:FCL.index("END_RULEBLOCK")]
    with pytest.raises(DslError) as e:
        import_text(cut, "p.fcl", "fcl")
    first = e.value.first
    last = cut.rstrip("\n").split("\n")
    assert (first.code, first.message) == ("fcl-syntax", "unexpected end of file")
    assert (first.span.line, first.span.col) == (len(last), len(last[-1]) + 1)


@settings(max_examples=examples(60), deadline=None)
@given(fmt=st.sampled_from(["fll", "fis", "fcl"]), data=st.data())
def test_a_damaged_file_is_a_positioned_error_never_a_crash(fmt, data):
    text = {"fll": FLL, "fis": FIS, "fcl": FCL}[fmt]
    for _ in range(data.draw(st.integers(1, 3))):
        k = data.draw(st.integers(0, len(text) - 1))
        if data.draw(st.booleans()):
            text = text[:k] + text[k + 1:]
        else:
            text = text[:k] + data.draw(st.sampled_from("()[],:;.'=-\n0x#%*")) + text[k:]
    try:
        import_text(text, f"f.{fmt}", fmt, ImportOptions(nan_default="midpoint"))
    except DslError as err:
        assert all(d.span.file == f"f.{fmt}" for d in err.diagnostics if d.span.line > 0)


def test_fll_function_terms_import_as_formulas_and_export_back():
    text = FLL.replace("  term: k Linear 2 3", "  term: k Function 2 * ambient ^ 2 + sin(ambient)")
    rs = fll(text).ruleset
    k = rs.outputs[1].terms[0]
    assert (k.shape, k.formula) == ("function", "2 * ambient ^ 2 + sin(ambient)")
    assert "  term: k Function 2 * ambient ^ 2 + sin(ambient)" in export_ruleset(rs, "fll")
    line = text.splitlines().index("  term: k Function 2 * ambient ^ 2 + sin(ambient)") + 1
    with pytest.raises(InterchangeError) as e:
        fll(text.replace("2 * ambient ^ 2", "2 * ambient ^ * 2"))
    assert position(e.value) == ("bad-formula", line, len("  term: k Function 2 * ambient ^ ") + 1)
    with pytest.raises(DslError) as e:
        fll(text.replace("sin(ambient)", "sin(gain)"))
    assert "the formula of output 'gain' reads 'gain' itself" in e.value.first.message
    assert fll(text.replace("sin(ambient)", "sin(power)")).ruleset.outputs[1].terms[0].formula \
        == "2 * ambient ^ 2 + sin(power)"  # an output declared before its own
