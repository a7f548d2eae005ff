"""Numbers that parse but that no kernel could use as written (check_numbers.py): literals
that underflow, widths that overflow, terms that are 0 on their universe, float32's range.
The errors of single files are in the malformed corpus (num_*); here the warnings, the
exact boundaries and what must stay accepted."""

from __future__ import annotations

from dataclasses import replace

import pytest

from digfuzz.dsl import ast, check, parse
from digfuzz.dsl.check_numbers import (
    FLOAT32_SAFE_MAX, FLOAT32_SAFE_MIN, MAX_RESOLUTION, MIN_PEAK, literal_underflow, term_peak,
)
from digfuzz.errors import DslSyntaxError

OUT = "output y in [0, 1] default 0 { M = triangle(0, 0.5, 1) }"
RULE = "block b {\n  rule 1: if x is L then y is M\n}\n"


def ruleset(inp="input x in [0, 1] { L = triangle(0, 1, 1) }", out=OUT, extra=""):
    return parse(f"ruleset r\n{extra}{inp}\n{out}\n{RULE}", "t.fz")


def codes(rs, severity=None):
    return [d.code for d in check(rs) if severity is None or d.severity == severity]


@pytest.mark.parametrize("text, problem", [
    ("1e-400", True), ("-1E-999", True), ("0." + "0" * 314 + "1", True),
    ("1e-310", True), ("2.2250738585072014e-308", False), ("1e-307", False),
    ("0", False), ("0.0", False), ("-0", False), ("0e-999", False), ("+.0e5", False),
    ("1e400", False),  # non-finite: check_finite's, not an underflow
])
def test_literal_underflow(text, problem):
    assert (literal_underflow(text) is not None) == problem


def test_an_underflowing_weight_is_an_error_at_the_number_not_a_rule_switched_off():
    with pytest.raises(DslSyntaxError) as info:
        parse(f"ruleset r\ninput x in [0, 1] {{ L = triangle(0, 1, 1) }}\n{OUT}\n"
              "block b {\n  rule 1: if x is L then y is M with 1e-400\n}\n", "t.fz")
    d = info.value.first
    assert (d.code, d.span.line, d.span.col, d.span.end_col) == ("number-underflow", 5, 38, 44)
    assert "read as 0" in d.message


def test_written_zeros_stay_accepted():
    rs = parse(f"ruleset r\ninput x in [0, 1] {{ L = triangle(0e-999, 1, 1) }}\n{OUT}\n"
               "block b {\n  rule 1: if x is L then y is M with 0.0\n}\n", "t.fz")
    assert rs.rules[0].weight == 0 and "number-underflow" not in codes(rs)


def test_a_subnormal_in_an_ast_built_without_the_parser_is_refused_too():
    rs = ruleset()
    term = replace(rs.inputs[0].terms[0], params=(0.0, 5e-324, 1.0))
    rs = replace(rs, inputs=(replace(rs.inputs[0], terms=(term,)),))
    assert "number-underflow" in codes(rs, "error")


@pytest.mark.parametrize("value, ok", [(2, True), (MAX_RESOLUTION, True), (1, False),
                                       (MAX_RESOLUTION + 1, False), (10**17, False)])
def test_resolution_is_bounded(value, ok):
    rs = ruleset(extra=f"operators {{ resolution = {value} }}\n")
    assert ("bad-resolution" not in codes(rs)) == ok


def test_the_widest_universe_that_does_not_overflow_is_accepted():
    rs = ruleset(inp="input x in [-8e307, 8e307] { L = right_shoulder(0, 1) }")
    assert "universe-overflow" not in codes(rs)
    rs = ruleset(inp="input x in [-9e307, 9e307] { L = right_shoulder(0, 1) }")
    assert "universe-overflow" in codes(rs, "error")


@pytest.mark.parametrize("shape, params, zero", [
    ("triangle", (1, 2, 3), True), ("triangle", (0.99, 2, 3), False),
    ("triangle", (-1, -0.5, 0), True), ("triangle", (-1, -0.5, 0.01), False),
    ("trapezoid", (1, 2, 3, 4), True), ("trapezoid", (-3, -2, -1, 0.5), False),
    ("left_shoulder", (-2, 0), True), ("left_shoulder", (-2, 0.1), False),
    ("right_shoulder", (1, 2), True), ("right_shoulder", (0.9, 2), False),
    ("points", (0, 0, 1, 0), True), ("points", (0, 0, 0.5, 1e-140, 1, 0), True),
    ("points", (0, 0, 0.5, 1e-120, 1, 0), False),
    ("sigmoid", (1000, 5), True), ("sigmoid", (-1000, 5), False), ("sigmoid", (10, 5), False),
    ("s_shape", (1, 2), True), ("z_shape", (-2, 0), True), ("pi_shape", (1, 2, 3, 4), True),
    ("pi_shape", (-2, -1, 0.5, 2), False),
    ("gaussian", (0.5, 1e-200), True), ("gaussian", (0.5, 1e-100), False),
    ("gaussian", (1, 1e300), False), ("bell", (1e-300, 1e300, 0.5), False),
])
def test_a_term_that_is_0_everywhere_on_its_universe(shape, params, zero):
    term = ast.Term("T", shape, tuple(float(v) for v in params))
    peak = term_peak(term, 0.0, 1.0)
    assert (peak < MIN_PEAK) == zero
    rs = ruleset(inp=f"input x in [0, 1] {{ L = triangle(0, 1, 1)  T = {shape}"
                     f"{tuple(params)} }}")
    found = codes(rs)
    assert ("zero-term" in found or "tiny-term" in found) == zero
    assert "term-outside-universe" not in found
    if zero:  # exactly 0 (or 0/0 at one point) is an error, tiny but not 0 a warning
        assert ("zero-term" in codes(rs, "error")) == (peak == 0)


def test_a_term_below_1e_130_everywhere_is_a_warning_it_can_still_fire():
    rs = ruleset(inp="input x in [0, 1] { L = triangle(0, 1, 1)  faint = points(0, 1e-200, 1, "
                     "1e-200) }")
    (d,) = [d for d in check(rs) if d.code == "tiny-term"]
    assert d.severity == "warning" and "at most 1e-200" in d.message
    assert (d.span.line, d.span.col) == (2, 44)


def test_a_shared_term_is_zero_on_one_universe_only():
    rs = parse(f"ruleset r\nterms e {{ up = right_shoulder(1, 2) }}\n"
               "input x in [0, 1] uses e { L = triangle(0, 1, 1) }\ninput z in [0, 3] uses e\n"
               f"{OUT}\nblock b {{\n  rule 1: if x is L and z is up then y is M\n}}\n", "t.fz")
    (d,) = [d for d in check(rs) if d.code == "zero-term"]
    assert "'x'" in d.message and d.span.line == 2


# --- float32 ---------------------------------------------------------------------------------


def float32(rs):
    return [d for d in check(rs) if d.code == "float32-range"]


def test_numbers_inside_float32s_range_draw_no_warning():
    assert float32(ruleset()) == []
    rs = ruleset(inp="input x in [-1e29, 1e29] from [1e-29, 2e-29] { L = triangle(0, 1e29, 1e29) }")
    assert float32(rs) == []


@pytest.mark.parametrize("inp", [
    f"input x in [0, {FLOAT32_SAFE_MAX!r}] {{ L = right_shoulder(0, 1) }}",
    f"input x in [{-FLOAT32_SAFE_MIN!r}, 1] {{ L = right_shoulder(0, 1) }}",
    "input x in [0, 1] from [0, 1e-31] { L = right_shoulder(0, 1) }",
    "input x in [0, 1] { L = triangle(0, 1e-31, 1) }",
    "input x in [1000, 1000.01] { L = right_shoulder(1000, 1000.01) }",  # too narrow there
])
def test_numbers_float32_cannot_carry_warn_and_say_float64_is_exact(inp):
    (d,) = float32(ruleset(inp=inp))
    assert d.severity == "warning" and "float64" in d.hint


def test_a_mamdani_output_too_wide_for_float32_warns_and_beyond_float64_is_an_error():
    out = "output y in [0, 1e20] default 0 { M = triangle(0, 5e19, 1e20) }"
    (d,) = [d for d in check(ruleset(out=out)) if d.code == "float32-range"]
    assert "defuzzification" in d.message
    out = "output y in [0, 1e160] default 0 { M = triangle(0, 5e159, 1e160) }"
    found = check(ruleset(out=out))
    assert "output-range" in [d.code for d in found if d.severity == "error"]
    assert not [d for d in found if d.code == "float32-range"]  # the error says it all
    sugeno = "output y in [0, 1e20] default 0 { k = constant(5e19) }"
    assert not [d for d in check(ruleset(out=sugeno)) if "defuzzification" in d.message]
