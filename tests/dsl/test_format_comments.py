"""`format_source` and `digfuzz fmt` keep every comment, beside what it was written beside."""

from __future__ import annotations

from collections import Counter

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lark import Token

from digfuzz.cli import main
from digfuzz.dsl import format_ruleset, format_source, parse
from digfuzz.dsl.parser import parse_tree, parse_with_comments
from digfuzz.rulesets import names
from digfuzz.rulesets import path as shipped
from tests.profile import examples
from tests.strategies import rulesets

BASE = """ruleset r "demo"

input x in [0, 1] { A = triangle(0, 0.5, 1)  B = triangle(0, 1, 1) }

output y in [0, 1] default 0 { A = triangle(0, 0.5, 1) }

fact f

block b {
  rule 1: if x is A then y is A
  rule 2: if x is B then f
  rule 3: if f then y is A
}
"""


def comments_of(text: str) -> Counter:
    return Counter(str(tok).rstrip() for tok in parse_with_comments(text)[2])


def formatted(text: str) -> str:
    """format_source, with the invariants every test relies on checked on the way."""
    out = format_source(text)
    assert parse(out) == parse(text)
    assert comments_of(out) == comments_of(text)
    assert format_source(out) == out
    return out


def test_without_comments_it_is_format_ruleset():
    assert format_source(BASE) == format_ruleset(parse(BASE))
    assert format_source(BASE) == BASE


def test_comments_before_the_header_stay_first():
    out = formatted("# licence line\n# second line\n\n" + BASE)
    assert out.startswith("# licence line\n# second line\n\nruleset r")
    out = formatted("# snug\n" + BASE)
    assert out.startswith("# snug\nruleset r")


def test_a_comment_leads_the_declaration_below_it_even_when_it_moves():
    text = BASE.replace("fact f\n", "").replace("ruleset r \"demo\"\n",
                                                 "ruleset r \"demo\"\n# the fact\nfact f\n")
    out = formatted(text)
    assert "output y in [0, 1] default 0 { A = triangle(0, 0.5, 1) }\n\n# the fact\nfact f\n" in out


def test_comments_between_declarations_and_detached_paragraphs():
    text = BASE.replace("output y", "# about y\noutput y").replace(
        "fact f", "# a heading\n\nfact f")
    out = formatted(text)
    assert "\n\n# about y\noutput y" in out
    assert "\n\n# a heading\n\nfact f" in out


def test_comments_inside_operators_terms_and_blocks():
    text = BASE.replace("input x", "operators {  # opening\n  # lead and\n  and = min  # t\n"
                                   "  # last\n}\ninput x")
    text = text.replace("{ A = triangle(0, 0.5, 1)  B",
                        "{\n  # lead A\n  A = triangle(0, 0.5, 1)  # on A\n  B", 1)
    text = text.replace("  rule 2", "  # lead 2\n  rule 2").replace("  rule 3: if f then y is A\n",
                                                                   "  rule 3: if f then y is A\n"
                                                                   "  # end of block\n")
    out = formatted(text)
    assert "operators {  # opening\n  # lead and\n  and = min  # t\n  # last\n}\n" in out
    assert ("input x in [0, 1] {\n  # lead A\n  A = triangle(0, 0.5, 1)  # on A\n"
            "  B = triangle(0, 1, 1)\n}\n") in out
    assert "  # lead 2\n  rule 2:" in out and "is A\n  # end of block\n}\n" in out


def test_trailing_comments_on_rule_lines_and_closing_braces():
    text = BASE.replace("then y is A\n  rule 2", "then y is A   # first\n  rule 2").replace(
        "block b {", "block b {# opens").replace("is A\n}\n", "is A\n}  # closes\n")
    out = formatted(text)
    assert "  rule 1: if x is A then y is A  # first\n" in out
    assert "block b {  # opens\n" in out and out.endswith("}  # closes\n")


def test_a_comment_inside_a_rule_split_over_lines_goes_above_it():
    text = BASE.replace("rule 1: if x is A then", "rule 1: if x is A  # inside\n    then")
    assert "  # inside\n  rule 1: if x is A then y is A\n" in formatted(text)


def test_comments_at_the_end_of_the_file():
    out = formatted(BASE + "\n# the end\n# really\n")
    assert out.endswith("}\n\n# the end\n# really\n")
    assert formatted(BASE + "# close by\n").endswith("}\n# close by\n")


def test_unicode_comments_are_kept_verbatim():
    note = "# Δp3 斗杆挖掘 — ≥ “quoted” 🚜 #inner \"{ not code }\""
    out = formatted(BASE.replace("fact f", f"{note}\nfact f  {note} 2"))
    assert f"{note}\nfact f  {note} 2\n" in out


def test_trailing_whitespace_of_a_comment_is_dropped_and_crlf_is_normalised():
    text = BASE.replace("fact f", "# spaces   \t\nfact f").replace("\n", "\r\n")
    out = format_source(text)
    assert "# spaces\nfact f\n" in out and "\r" not in out


def test_comments_of_empty_term_lists_and_empty_operators_are_kept():
    text = BASE.replace("fact f", "fact f\ninput w in [0, 1] {  # none yet\n  # to do\n}\n"
                                  "operators {\n  # later\n}")
    out = formatted(text)
    assert "# none yet\n# to do\ninput w in [0, 1]\n" in out
    assert 'ruleset r "demo"\n\n# later\n\ninput x' in out


def test_several_operator_groups_merge_with_their_comments_in_order():
    text = BASE.replace("input x", "operators { and = min }  # one\n# two\noperators {\n"
                                   "  or = max\n}\ninput x")
    out = formatted(text)
    assert "operators {\n  and = min\n  # one\n  # two\n  or = max\n}\n" in out


def test_the_shipped_ruleset_keeps_its_comments_beside_their_lines():
    out = formatted(shipped("arm_digging").read_text(encoding="utf-8"))
    assert "# Joint angles; θ3" in out.split("input θ2")[0].splitlines()[-1]
    assert out.count("  # ") >= 10  # the notes on rules stay inside their blocks


# --- properties on generated rulesets -------------------------------------------------------

_COMMENT_CHARS = st.characters(
    categories=("L", "N", "P", "S", "Zs"), exclude_characters="\u2028\u2029")
comment_texts = st.text(_COMMENT_CHARS, max_size=20).map(lambda s: ("# " + s).rstrip())


@st.composite
def commented(draw):
    """A generated ruleset's canonical text with comments at random line boundaries
    (own-line, possibly after a blank line) and at the ends of random lines."""
    lines = format_ruleset(draw(rulesets())).splitlines()
    out = []
    for line in lines + [None]:
        for _ in range(draw(st.integers(0, 2))):
            out += [""] * draw(st.integers(0, 1)) + [draw(comment_texts)]
        if line is not None:
            trail = draw(st.none() | comment_texts)
            out.append(line if trail is None else f"{line}  {trail}")
    return "\n".join(out) + "\n"


@settings(max_examples=examples(40))
@given(commented())
def test_no_comment_is_lost_and_formatting_is_idempotent(text):
    out = format_source(text)
    assert comments_of(out) == comments_of(text)
    assert parse(out) == parse(text)
    assert format_source(out) == out


@st.composite
def commented_between_tokens(draw):
    """Canonical text with comments after random tokens: mid-rule, mid-declaration, after
    `{`, before `}` (a comment and its newline may stand wherever a space may)."""
    text = format_ruleset(draw(rulesets()))
    ends = sorted({t.end_pos for t in parse_tree(text).scan_values(lambda v: isinstance(v, Token))})
    picks = sorted(draw(st.lists(st.sampled_from(ends), max_size=8, unique=True)))
    pieces, last = [], 0
    for at in picks:
        gap = "\n" * draw(st.integers(1, 2))
        pieces += [text[last:at], f"  {draw(comment_texts)}{gap}"]
        last = at
    return "".join(pieces) + text[last:]


@settings(max_examples=examples(30))
@given(commented_between_tokens())
def test_comments_between_any_two_tokens_are_kept(text):
    out = format_source(text)
    assert comments_of(out) == comments_of(text)
    assert parse(out) == parse(text)
    assert format_source(out) == out


# --- the command ---------------------------------------------------------------------------


def test_fmt_check_prints_a_diff_and_write_keeps_comments(tmp_path, capsys):
    text = BASE.replace("fact f", "# why f\nfact f   # trailing").replace("  rule 1", "rule    1")
    f = tmp_path / "r.fz"
    f.write_text(text, encoding="utf-8")
    f.chmod(0o640)
    assert main(["fmt", "--check", str(f)]) == 1
    out = capsys.readouterr()
    assert "-rule    1: if x is A then y is A\n+  rule 1: if x is A then y is A\n" in out.out
    assert "not in canonical form" in out.err
    assert main(["fmt", str(f)]) == 0
    canonical = capsys.readouterr().out
    assert "# why f\nfact f  # trailing\n" in canonical
    assert main(["fmt", "--write", str(f)]) == 0
    assert f.read_text(encoding="utf-8") == canonical
    assert f.stat().st_mode & 0o777 == 0o640
    assert [p.name for p in tmp_path.iterdir()] == ["r.fz"]
    assert main(["fmt", "--check", str(f)]) == 0


@pytest.mark.parametrize("name", names())
def test_every_shipped_ruleset_is_canonical(name, capsys):
    assert main(["fmt", "--check", str(shipped(name))]) == 0, capsys.readouterr().out
