"""The public API of digfuzz.dsl: lazy lark, parse/parse_checked/load, spans."""

from __future__ import annotations

import subprocess
import sys

import pytest

import digfuzz
from digfuzz.dsl import ast, expand, parse, parse_checked
from digfuzz.errors import SemanticError
from digfuzz.rulesets import path as shipped

TEXT = """ruleset r "demo"
terms lv = uniform S M L
input x "in" in [0, 1] from [0, 10] "N m" uses lv
output y in [-1, 1] default hold defuzzifier bisector uses lv
fact f
counter tries counts rule dig_out above 0.25 reset when not f
block b {
  rule 1 dig_out: if x is not very L then f
  rule 2: if f and tries < 2 then y is M with 0.5
  rule 3: if x is any or not f then y is S
}
"""


def test_importing_the_package_does_not_load_lark():
    code = "import sys, digfuzz, digfuzz.dsl; assert 'lark' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_parse_builds_the_ast():
    r = parse(TEXT, "demo.fz")
    assert r.inputs[0] == ast.InputVar("x", ast.Range(0.0, 1.0), "in", ast.Range(0.0, 10.0),
                                       "N m", ("lv",))
    assert r.outputs[0].default == ast.HOLD and r.outputs[0].defuzzifier == "bisector"
    assert r.counters[0] == ast.CounterDecl("tries", "dig_out", 0.25, ast.Not(ast.FactRef("f")))
    rule1, rule2, rule3 = r.rules
    assert rule1.premise == ast.Is("x", "L", ("not", "very"))
    assert rule2.premise == ast.And((ast.FactRef("f"), ast.CounterCmp("tries", "<", 2)))
    assert rule2.weight == 0.5 and rule1.name == "dig_out"
    assert rule3.premise == ast.Or((ast.Is("x", None), ast.Not(ast.FactRef("f"))))


def test_spans_are_one_based_and_cover_the_node():
    r = parse(TEXT, "demo.fz")
    span = r.rules[1].premise.operands[1].span
    assert (span.file, span.line, span.col, span.end_line, span.end_col) == ("demo.fz", 9, 20, 9, 29)
    assert r.blocks[0].span.line == 7 and r.blocks[0].span.end_line == 11


def test_parse_checked_and_top_level_parse():
    assert digfuzz.parse(TEXT, "demo.fz") == parse(TEXT)
    with pytest.raises(SemanticError):
        parse_checked(TEXT.replace("is M", "is MM"))


def test_load_of_the_shipped_ruleset_and_expand():
    r = digfuzz.load(shipped("arm_digging"))
    flat = expand(r)
    assert [t.name for t in flat.inputs[0].terms] == ["ST", "SR", "S", "M", "L", "LR", "LT"]
    assert flat.outputs[1].terms[4].params == pytest.approx((0.0, 1 / 3, 2 / 3))
