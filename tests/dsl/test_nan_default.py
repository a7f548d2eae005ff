"""`default nan` (fuzzylite's "no value"): parsed, formatted back, refused on a driven
output, and NaN exactly where no rule fired, in the kernel and the reference alike."""

from __future__ import annotations

import math

import numpy as np
import pytest

from digfuzz.compiler import compile_ruleset
from digfuzz.compiler import reference as ref
from digfuzz.dsl import ast, check, format_ruleset, parse, parse_checked

TEXT = """ruleset r
input x in [0, 1] { lo = triangle(0, 0, 0.5) }
output y in [0, 1] default nan { a = triangle(0, 0.5, 1) }
output z in [0, 1] default hold { a = triangle(0, 0.5, 1) }
block b { rule: if x is lo then y is a and z is a }
"""


def test_default_nan_parses_and_formats_back():
    rs = parse_checked(TEXT)
    assert rs.outputs[0].default == ast.NAN
    assert "default nan {" in format_ruleset(rs)
    assert parse(format_ruleset(rs)) == rs


def test_nan_stays_a_name_elsewhere():
    rs = parse(TEXT.replace("lo = ", "nan = ").replace("x is lo", "x is nan"))
    assert rs.inputs[0].terms[0].name == "nan"


def test_a_driven_output_may_not_default_to_nan():
    text = TEXT.replace("ruleset r", "ruleset r\nmachine lab").replace(
        "output y in [0, 1] default nan", "output y in [0, 1] drives tip.dz default nan")
    found = [d for d in check(parse(text)) if d.code == "nan-default-drives"]
    assert len(found) == 1 and found[0].span.line == 4


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_nan_exactly_where_no_rule_fired(dtype):
    rs = parse_checked(TEXT)
    kernel = compile_ruleset(rs, dtype=dtype)
    x = np.array([[0.1], [0.9], [float("nan")], [0.5]])
    _, y, trace = kernel.step_traced(kernel.init_state(len(x)), x)
    y = kernel.named(y)
    no_rule = (np.asarray(trace.status)[:, 0] & 1) == 1
    assert list(no_rule) == [False, True, True, True]
    np.testing.assert_array_equal(np.isnan(np.asarray(y["y"])), no_rule)
    assert not np.isnan(np.asarray(y["z"])).any()
    for row, v in enumerate(x[:, 0]):
        _, out, _ = ref.evaluate(rs, {"x": float(v)})
        assert math.isnan(out["y"]) == bool(no_rule[row])
