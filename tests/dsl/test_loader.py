"""load(): includes (libraries of term sets), cycles, missing files."""

from __future__ import annotations

import pytest

from digfuzz.dsl import load
from digfuzz.errors import DslError, SemanticError

MAIN = """ruleset r
include "lib/levels.fz"
input x in [0, 1] uses lv
output y in [0, 1] default 0 uses lv
block b {
  rule 1: if x is L or x is S or x is M then y is M
}
"""


def test_included_term_sets_come_first(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "levels.fz").write_text("# library\nterms lv = uniform S M L\n",
                                                encoding="utf-8")
    (tmp_path / "main.fz").write_text(MAIN.replace("uses lv\n", "uses lv, own\n", 1)
                                      + "terms own { Z = triangle(0, 0.1, 0.2) }\n", encoding="utf-8")
    ruleset = load(tmp_path / "main.fz")
    assert [ts.name for ts in ruleset.termsets] == ["lv", "own"]
    assert ruleset.includes == ()
    assert ruleset.termsets[0].span.file.endswith("levels.fz")


def test_include_cycle_is_a_positioned_error(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "levels.fz").write_text('include "again.fz"\n', encoding="utf-8")
    (tmp_path / "lib" / "again.fz").write_text('include "levels.fz"\n', encoding="utf-8")
    (tmp_path / "main.fz").write_text(MAIN, encoding="utf-8")
    with pytest.raises(SemanticError) as info:
        load(tmp_path / "main.fz")
    d = info.value.first
    assert d.code == "include-cycle" and "levels.fz -> again.fz -> levels.fz" in d.message
    assert d.span.file.endswith("again.fz") and (d.span.line, d.span.col) == (1, 9)


def test_missing_include_is_a_positioned_error(tmp_path):
    (tmp_path / "main.fz").write_text(MAIN, encoding="utf-8")
    with pytest.raises(DslError) as info:
        load(tmp_path / "main.fz")
    d = info.value.first
    assert d.code == "missing-file" and (d.span.line, d.span.col) == (2, 9)  # the string


def test_library_may_hold_only_terms(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "levels.fz").write_text("terms lv = uniform S M L\ninput z in [0, 1]\n",
                                                encoding="utf-8")
    (tmp_path / "main.fz").write_text(MAIN, encoding="utf-8")
    with pytest.raises(SemanticError) as info:
        load(tmp_path / "main.fz")
    assert info.value.first.code == "include-not-library"
    assert info.value.first.span.line == 2


def test_shipped_ruleset_loads_clean():
    from digfuzz.dsl import check
    from digfuzz.dsl.loader import load_unchecked
    from digfuzz.rulesets import path

    ruleset, _ = load_unchecked(path("arm_digging"))
    diagnostics = check(ruleset)
    assert [d for d in diagnostics if d.severity == "error"] == []
    # its pressure and angle scales are narrower than the lab rig's ranges on purpose
    # (a cylinder at relief reads LT): those warnings are all it draws
    assert {d.code for d in diagnostics} <= {"scale-coverage"}
    assert [r.number for r in ruleset.blocks[0].rules] == [1, 2, 3, 4, 5, 6]
    assert {v.name for v in ruleset.inputs} == {"p2", "p3", "p4", "θ2", "θ3", "θ4", "Δp2", "Δp3", "Δp4"}
    assert [c.rule for c in ruleset.counters] == [4]


def test_library_that_starts_like_a_ruleset_gets_a_plain_syntax_error(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "levels.fz").write_text("ruleset lib\n", encoding="utf-8")
    (tmp_path / "main.fz").write_text(MAIN, encoding="utf-8")
    with pytest.raises(DslError) as info:
        load(tmp_path / "main.fz")
    d = info.value.first
    assert d.code == "syntax" and d.message.startswith("unexpected keyword 'ruleset'; expected")
    assert d.span.file.endswith("levels.fz")
