"""A rule FIS cannot hold as one row, written as one row per conjunct of its disjunctive
normal form where that is exact (interchange/fis_split.py): hand rows, every refusal named
at its rule, and a property: the re-imported system's output set is the same function bit
for bit and its defuzzified values agree within rounding."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from digfuzz.compiler import reference as ref
from digfuzz.dsl import ast, check, parse_checked
from digfuzz.errors import DslError
from digfuzz.interchange import export_ruleset, import_text
from digfuzz.interchange.common import InterchangeError
from digfuzz.interchange.fis_split import MAX_ROWS_PER_RULE
from tests.profile import examples

# The closed-form centroid integrates the same set over more breakpoints (each row's clip
# points), so its sums round differently: a few float64 steps of the output's range.
ROUNDING = 1e-12


def system(rules: str, ops: str = "", out_terms: str | None = None) -> ast.RuleSet:
    out_terms = out_terms or "Z = triangle(0, 0.3, 0.6)  P = triangle(0.4, 0.7, 1)"
    return parse_checked(f"""ruleset s
operators {{ {ops} }}
input a in [0, 1] {{ L = triangle(0, 0, 0.6)  H = triangle(0.4, 1, 1) }}
input b in [0, 1] {{ L = triangle(0, 0, 0.6)  H = triangle(0.4, 1, 1) }}
input c in [0, 1] {{ M = triangle(0, 0.5, 1) }}
output y in [0, 1] default 0.5 {{ {out_terms} }}
block k {{
{rules}
}}""")


def rows(rs: ast.RuleSet) -> list[str]:
    return export_ruleset(rs, "fis").split("[Rules]\n")[1].strip().splitlines()


def test_a_nested_premise_becomes_one_row_per_conjunct():
    rs = system("rule 1: if (a is L and b is not H) or c is M then y is P with 0.5")
    assert rows(rs) == ["1 -2 0, 2 (0.5) : 1", "0 0 1, 2 (0.5) : 1"]


def test_one_input_read_twice_in_an_or_splits_and_a_repeated_atom_is_read_once():
    rs = system("rule 1: if a is L or a is H then y is Z\n"
                "rule 2: if (a is L or b is H) and a is L then y is P")
    assert rows(rs) == ["1 0 0, 1 (1) : 1", "2 0 0, 1 (1) : 1",
                        "1 0 0, 2 (1) : 1", "1 2 0, 2 (1) : 1"]


def test_is_any_drops_out_of_a_conjunct():
    rs = system("rule 1: if (a is any and a is H) or c is M then y is Z")
    assert rows(rs) == ["2 0 0, 1 (1) : 1", "0 0 1, 1 (1) : 1"]


def test_a_flat_rule_stays_one_row():
    rs = system("rule 1: if a is L or b is H then y is Z", "or = probabilistic_sum")
    assert rows(rs) == ["1 2 0, 1 (1) : 2"]


@pytest.mark.parametrize("ops, out_terms, needle", [
    ("and = product", None, "exact only with and = min (here product)"),
    ("aggregation = unbounded_sum", None, "exact only with aggregation = max"),
    ("", "Z = constant(0.2)  P = constant(0.8)", "MATLAB adds a Sugeno system's rows"),
])
def test_inexact_splits_are_refused_at_the_rule(ops, out_terms, needle):
    rs = system("rule 1: if a is L then y is Z\nrule 2: if (a is L or b is H) and c is M "
                "then y is P", ops, out_terms)
    with pytest.raises(InterchangeError) as e:
        export_ruleset(rs, "fis")
    (d,) = e.value.diagnostics
    assert d.message.startswith("rule 2 nests 'and' and 'or'") and needle in d.message
    assert d.span.line == 9


def test_a_conjunct_whose_min_of_one_input_is_no_trapezoid_is_refused_naming_both_terms():
    rs = system("rule 1: if a is L and (a is H or b is H) then y is Z")
    with pytest.raises(InterchangeError) as e:
        export_ruleset(rs, "fis")
    (d,) = e.value.diagnostics
    assert "'a is L and a is H'" in d.message and "reads 'a' twice" in d.message
    assert "their degree turns at 0.166667 (x = 0.5), not at 0 or 1" in d.message
    assert d.span.line == 8


def test_a_conjunct_whose_min_is_one_of_the_terms_reads_that_term():
    # min(L, 1 - H) is L itself: L is below 1 - H all over [0, 1]
    rs = system("rule 1: if a is L and (a is not H or b is H) then y is Z")
    assert rows(rs) == ["1 0 0, 1 (1) : 1", "1 2 0, 1 (1) : 1"]


def uniform5(rules: str, extra: str = "") -> ast.RuleSet:
    return parse_checked(f"""ruleset u
terms five = uniform A B C D E
input x in [0, 1] uses five {extra}
input w in [0, 1] {{ M = triangle(0, 0.5, 1) }}
output y in [0, 1] default 0.5 {{ Z = triangle(0, 0.3, 0.6)  P = triangle(0.4, 0.7, 1) }}
block k {{
{rules}
}}""")


def test_not_b_and_not_d_is_a_or_c_or_e():
    # 1 - max(B, D): 1 at 0 down to 0 at B's peak, up to 1 between, down at D's peak, up
    assert rows(uniform5("rule 1: if x is not B and x is not D and w is M then y is P")) == [
        "1 1, 2 (1) : 1", "3 1, 2 (1) : 1", "5 1, 2 (1) : 1"]


def test_not_c_and_not_e_adds_a_term_for_a_to_b():
    # 1 - max(C, E): 1 on [0, 0.25], down to 0 at C's peak, D between C and E; B and C
    # would dip to 0.5 where they cross, so only terms with one between them split so
    rule = "rule 1: if x is not C and x is not E then y is Z"
    text = export_ruleset(uniform5(rule), "fis")
    assert "MF6='not_C_not_E':'trapmf',[0 0 0.25 0.5]" in text and "NumMFs=6" in text
    assert text.split("[Rules]\n")[1].split() == ["6", "0,", "1", "(1)", ":", "1",
                                                   "4", "0,", "1", "(1)", ":", "1"]
    back = import_text(text, "u.fis", "fis").ruleset
    for k in range(201):  # the added term's own formula: within a few steps of 1
        row = {"x": k / 200, "w": 0.5}
        mine = ref.output_membership(uniform5(rule), row, "y")
        theirs = ref.output_membership(back, row, "y")
        assert all(abs(mine(j / 40) - theirs(j / 40)) <= 4e-16 for j in range(41)), row


def test_a_conjunct_that_is_zero_everywhere_is_left_out():
    assert rows(uniform5("rule 1: if (x is A and x is E) or w is M then y is Z")) == [
        "0 1, 1 (1) : 1"]


@pytest.mark.parametrize("term, why", [
    ("G = gaussian(0.5, 0.1)", "'G' is a gaussian, not piecewise linear"),
    ("G = triangle(0.6, 0.6, 1)", "a term jumps at x = 0.6, inside the universe"),
])
def test_a_term_no_trapezoid_can_follow_is_refused_by_name(term, why):
    rs = uniform5("rule 1: if x is G and x is not A then y is Z", f"{{ {term} }}")
    with pytest.raises(InterchangeError) as e:
        export_ruleset(rs, "fis")
    (d,) = e.value.diagnostics
    assert "reads 'x' twice" in d.message and why in d.message


TERMS = {"a": ("L", "H"), "b": ("L", "H"), "c": ("M",)}


@st.composite
def premises(draw, depth: int = 0) -> ast.Expr:
    if depth >= 3 or draw(st.booleans()):
        var = draw(st.sampled_from(sorted(TERMS)))
        return ast.Is(var, draw(st.sampled_from(TERMS[var])),
                      draw(st.sampled_from(((), ("not",)))))
    kind = draw(st.sampled_from((ast.And, ast.Or, ast.Not)))
    if kind is ast.Not:
        return ast.Not(draw(premises(depth + 1)))
    return kind(tuple(draw(st.lists(premises(depth + 1), min_size=2, max_size=3))))


@settings(max_examples=examples(40), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(premises(), st.sampled_from(("Z", "P")),
                          st.sampled_from((None, 0.5, 0.3))), min_size=1, max_size=4),
       st.sampled_from(("min", "product")), st.sampled_from(("centroid", "bisector",
                                                             "largest_of_maximum")),
       st.lists(st.floats(0, 1), min_size=3, max_size=3))
def test_split_rows_give_the_same_output_set_and_values(rules, implication, defuzz, x):
    base = system("rule 1: if a is L then y is Z", f"implication = {implication}  "
                  f"defuzzifier = {defuzz}")
    block = ast.Block("k", tuple(ast.Rule(p, (ast.Conclusion("y", t),), weight=w)
                                 for p, t, w in rules))
    rs = ast.RuleSet("s", operators=base.operators, inputs=base.inputs, outputs=base.outputs,
                     blocks=(block,))
    assert not [d for d in check(rs) if d.severity == "error"]
    try:
        text = export_ruleset(rs, "fis")
    except InterchangeError as e:  # only what no row can say: one input twice, 'not not',
        # or more conjuncts than a rule may have rows
        too_many = f"more than {MAX_ROWS_PER_RULE} FIS rows"
        assert all("twice" in d.message or "not not" in d.message or too_many in d.message
                   for d in e.diagnostics), e.diagnostics
        event("refused")
        return
    event("exported")
    back = import_text(text, "s.fis", "fis").ruleset
    row = dict(zip("abc", x))
    mine, theirs = ref.output_membership(rs, row, "y"), ref.output_membership(back, row, "y")
    for k in range(41):
        assert mine(k / 40) == theirs(k / 40)
    assert ref.evaluate(rs, row)[1]["y"] == pytest.approx(ref.evaluate(back, row)[1]["y"],
                                                          abs=ROUNDING)


FIVE = ("A", "B", "C", "D", "E")
STEP = 4e-16  # two float64 steps of 1: an added term's own formula against the min it stands for


@settings(max_examples=examples(40), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.lists(st.tuples(st.sampled_from(FIVE), st.booleans()), min_size=1,
                         max_size=3), min_size=1, max_size=3),
       st.floats(0, 1), st.floats(0, 1))
def test_a_conjunct_reading_x_several_times_exports_as_terms_of_x_or_says_why(conjuncts, x, w):
    """Rules of `x is [not] T and ...` conjuncts on a uniform partition: exported, the
    re-imported output set is within STEP of the ruleset's everywhere; else refused as an
    input read twice whose min is no maximum of trapezoids."""
    lines = "\n".join(
        f"rule {k}: if " + " and ".join(f"x is {'not ' if neg else ''}{t}" for t, neg in c)
        + f" and w is M then y is {'Z' if k % 2 else 'P'}" for k, c in enumerate(conjuncts, 1))
    try:
        rs = uniform5(lines)
    except DslError:  # a rule that can never fire (two disjoint terms joined by 'and')
        assume(False)
    try:
        text = export_ruleset(rs, "fis")
    except InterchangeError as e:
        assert all("reads 'x' twice" in d.message and "no trapezoid reaching 1" in d.message
                   for d in e.diagnostics), e.diagnostics
        event("refused")
        return
    event("exported")
    back = import_text(text, "u.fis", "fis").ruleset
    row = {"x": x, "w": w}
    mine, theirs = ref.output_membership(rs, row, "y"), ref.output_membership(back, row, "y")
    assert all(abs(mine(k / 40) - theirs(k / 40)) <= STEP for k in range(41))
    (_, want, t_want), (_, got, t_got) = ref.evaluate(rs, row), ref.evaluate(back, row)
    # within STEP of a foot one side's degree can round to 0 and the other's not: where
    # every rule is that weak, one side takes the default (docs/interchange.md)
    if max(t_want["rules"]) > STEP and max(t_got["rules"]) > STEP:
        assert got["y"] == pytest.approx(want["y"], abs=ROUNDING)


def test_a_rule_whose_terms_for_inputs_read_twice_take_too_many_rows_is_refused():
    # six inputs each read as `not B and not D` (three humps: A, C, E) in one conjunct:
    # 3^6 rows, past the limit
    terms = "  ".join(f"x{k} is not B and x{k} is not D and" for k in range(6))
    text = "\n".join(f"input x{k} in [0, 1] uses five" for k in range(6))
    rs = parse_checked(f"""ruleset many
terms five = uniform A B C D E
{text}
output y in [0, 1] default 0.5 {{ Z = triangle(0, 0.3, 0.6) }}
block k {{
  rule 1: if {terms[:-4]} then y is Z
}}""")
    with pytest.raises(InterchangeError) as e:
        export_ruleset(rs, "fis")
    (d,) = e.value.diagnostics
    assert f"has 729 rows, more than {MAX_ROWS_PER_RULE} FIS rows" in d.message
