"""Big and repetitive inputs: check stays bounded in output, memory and work.

Timings are benchmarks/bench_check.py's business; these assert the bounds and that big
inputs work (docs/language.md §4 and §6).
"""

from __future__ import annotations

import contextlib
import io
import tracemalloc

import numpy as np
import pytest

from digfuzz.cli import main
from digfuzz.dsl import check, check_coverage, parse, parse_checked
from digfuzz.dsl.check_pass import MAX_PER_CODE, check_all, group_repeated
from digfuzz.errors import Diagnostic, SemanticError
from digfuzz.span import Span

OUT = "output y in [0, 1] default 0 { M = triangle(0, 0.5, 1) }"


def uniform(n: int) -> str:
    return "terms big = uniform " + " ".join(f"t{i}" for i in range(n))


def unused_labels(n: int) -> str:
    return "\n".join(["ruleset flood", uniform(n), "input x in [0, 1] uses big", OUT,
                      "block b {", "  rule: if x is t0 then y is M", "}"]) + "\n"


def printed(argv) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv)
    return rc, err.getvalue()


# --- floods ----------------------------------------------------------------------------------


def test_two_thousand_unused_labels_print_a_bounded_report(tmp_path):
    path = tmp_path / "flood.fz"
    path.write_text(unused_labels(2000), encoding="utf-8")
    rc, text = printed(["check", str(path)])
    assert rc == 0
    assert len(text.encode("utf-8")) < 20_000  # was 43.8 MB: every warning with its line
    assert text.count("warning: term 't") == MAX_PER_CODE
    assert "… and 1989 more 'unused-term' warnings" in text


def test_grouping_keeps_the_first_of_each_code_and_counts_the_rest():
    ruleset = parse(unused_labels(2000), "flood.fz")
    every = [d for d in check_all(ruleset) if d.code == "unused-term"]
    assert len(every) == 1999  # t0 is used
    shown = check(ruleset)
    unused = [d for d in shown if d.code == "unused-term"]
    assert unused == every[:MAX_PER_CODE]
    (summary,) = [d for d in shown if d.code == "more-diagnostics"]
    assert summary.severity == "warning" and summary.span == every[MAX_PER_CODE].span
    assert summary.message == "… and 1989 more 'unused-term' warnings"


def test_a_flood_of_errors_is_grouped_too_and_still_raises():
    rules = "".join(f"  rule {i}: if x is Q{i} then y is M\n" for i in range(1, 41))
    text = ("ruleset r\ninput x in [0, 1] { L = triangle(0, 1, 1) }\n" + OUT + "\nblock b {\n"
            + rules + "}\n")
    with pytest.raises(SemanticError) as info:
        parse_checked(text, "t.fz")
    diags = info.value.diagnostics
    assert [d.code for d in diags] == ["unknown-term"] * MAX_PER_CODE + ["more-diagnostics"]
    assert diags[-1].severity == "error" and diags[-1].message.endswith("30 more 'unknown-term' errors")
    assert diags[-1].span.line == 5 + MAX_PER_CODE  # where the first one left out is


def test_group_repeated_keeps_order_and_a_single_extra_reads_singular():
    span = Span("f.fz", 1, 1, 1, 2)
    ds = [Diagnostic("warning", f"w{i}", span, None, "a") for i in range(3)]
    ds.insert(1, Diagnostic("error", "e", span, None, "b"))
    out = group_repeated(ds, keep=1)
    assert [d.message for d in out] == ["w0", "e", "… and 2 more 'a' warnings"]
    assert group_repeated(ds[:3], keep=1)[-1].message == "… and 1 more 'a' warning"


# --- the grid analysis: bounded memory and work, and exact where it can be --------------------


def wide_or(n: int) -> str:
    premise = " or ".join(f"x is t{i}" for i in range(n))
    return "\n".join(["ruleset wide", uniform(n), "input x in [0, 1] uses big", OUT, "block b {",
                      f"  rule: if {premise} then y is M", "}"]) + "\n"


def test_one_premise_or_ing_36000_terms_checks_in_bounded_memory():
    """It was a MemoryError (5.8 GB RSS, 49 s): the grid held every operand's degrees."""
    ruleset = parse(wide_or(36_000), "wide.fz")
    tracemalloc.start()
    try:
        diags = check(ruleset)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 64 * 2**20  # measured 14 MiB (docs/language.md §4)
    assert not [d for d in diags if d.severity == "error"]


def test_ten_thousand_rules_on_twenty_thousand_labels_check_and_lower():
    from digfuzz.compiler import lower

    lines = ["ruleset labels", uniform(20_000), "input x in [0, 1] uses big", OUT, "block b {"]
    lines += [f"  rule: if x is t{i} or x is t{i + 1} then y is M" for i in range(0, 20_000, 2)]
    ruleset = parse("\n".join(lines + ["}"]) + "\n", "labels.fz")
    assert check(ruleset) == []  # every label used, every rule fires, x covered
    ir = lower(ruleset)
    assert ir.n_rules == 10_000 and len(ir.input_term_names) == 20_000


def test_never_fires_is_exact_where_the_full_grid_would_be_sampled():
    """Three inputs with many terms: their full grid (> 20 000 points) is sampled, so
    never-fires used to say nothing; the rule's own terms decide it exactly."""
    many = " ".join(f"A{i} = triangle({i / 20}, {i / 20 + 0.02}, {i / 20 + 0.04})" for i in range(20))
    text = "\n".join([
        "ruleset r", *[f"input {v} in [0, 1] {{ S = triangle(0, 0, 0.3)  L = triangle(0.6, 1, 1)  "
                       f"{many} }}" for v in "abc"],
        OUT, "block b {", "  rule 1: if a is S and b is A3 and c is A7 and a is L then y is M",
        "  rule 2: if a is S and b is A3 and c is A7 then y is M", "}"]) + "\n"
    ruleset = parse(text, "t.fz")
    axes = [len(check_coverage.axis_points(v, {t.name: t for t in v.terms}))
            for v in ruleset.inputs]
    assert np.prod(axes) > check_coverage.MAX_POINTS
    fires = [d for d in check_all(ruleset) if d.code == "never-fires"]
    assert [d.span.line for d in fires] == [7]  # rule 1 (S and L are disjoint), not rule 2


def test_the_rule_work_bound_skips_never_fires_rather_than_allocating(monkeypatch):
    monkeypatch.setattr(check_coverage, "MAX_RULE_WORK", 10)
    text = ("ruleset r\ninput x in [0, 1] { S = triangle(0, 0, 0.3)  L = triangle(0.6, 1, 1) }\n"
            + OUT + "\nblock b {\n  rule 1: if x is S and x is L then y is M\n}\n")
    assert "never-fires" not in {d.code for d in check(parse(text, "t.fz"))}
    monkeypatch.undo()
    assert "never-fires" in {d.code for d in check(parse(text, "t.fz"))}


def test_an_ast_nested_deeper_than_the_parser_allows_is_a_positioned_error():
    """The parser refuses such text; an AST built in Python gets the same limit from the
    checker instead of a RecursionError in a later, recursive walk."""
    from dataclasses import replace

    from digfuzz.dsl import ast

    rs = parse("ruleset r\ninput x in [0, 1] { L = triangle(0, 1, 1) }\n" + OUT
               + "\nblock b {\n  rule 1: if x is L then y is M\n}\n", "t.fz")
    deep = rs.rules[0].premise
    for _ in range(5000):
        deep = ast.Not(deep)
    rs = replace(rs, blocks=(replace(rs.blocks[0], rules=(replace(rs.rules[0], premise=deep),)),))
    (d,) = check(rs)
    assert (d.code, d.span.line, d.span.col) == ("limit-depth", 5, 3)
