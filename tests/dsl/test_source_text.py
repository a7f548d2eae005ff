"""Source text: line breaks, BOM, NFC, and the excerpt (the source line and its caret).

One rule: the text is normalised (a leading BOM dropped, CRLF read as LF, the code in NFC;
comments and strings as written), LF is the only line break, every other line-break
character is refused (`bad-line-break`), and the lexer, Span and the excerpt all count
lines and columns in that same text.
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from digfuzz.cli import main
from digfuzz.dsl import format_source, limits, parse, parse_checked
from digfuzz.errors import Diagnostic, DslError, DslSyntaxError
from digfuzz.span import EXCERPT_WIDTH, Span, normalise

HEAD = ("ruleset r\ninput x in [0, 1] { L = triangle(0, 1, 1) }\n"
        "output y in [0, 1] default 0 { M = triangle(0, 0.5, 1) }\n")
RULE = "block b { rule 1: if x is L then y is M }\n"


def first_error(text: str) -> DslError:
    with pytest.raises(DslError) as info:
        parse_checked(text)
    return info.value


def excerpt_lines(err: DslError) -> tuple[str, str]:
    """(the shown source line, the caret line), the four-space indent removed."""
    lines = err.render().split("\n")
    assert lines[1].startswith("    ") and lines[2].startswith("    ")
    return lines[1][4:], lines[2][4:]


def caret_at(err: DslError) -> str:
    """The shown character at the start of the caret run (all of them one cell wide)."""
    line, caret = excerpt_lines(err)
    return line[len(caret) - len(caret.lstrip(" "))]


# --- line breaks -------------------------------------------------------------------------


@pytest.mark.parametrize("char, shown", [
    ("\r", "\u240d"), ("\v", "\u240b"), ("\f", "\u240c"),
    ("\x85", "\ufffd"), ("\u2028", "\ufffd"), ("\u2029", "\ufffd"),
])
@pytest.mark.parametrize("where", ["comment", "string", "code"])
def test_every_line_break_but_lf_is_refused_where_it_is(char, shown, where):
    line = {"comment": f"# off{char}{RULE}", "string": f'fact f "a{char}b"\n{RULE}',
            "code": f"fact f{char}{RULE}"}[where]
    err = first_error(HEAD + line)
    d = err.first
    col = line.index(char) + 1
    assert (d.code, d.span.line, d.span.col) == ("bad-line-break", 4, col)
    assert f"U+{ord(char):04X}" in d.message and isinstance(err, DslSyntaxError)
    assert caret_at(err) == shown  # the culprit itself, shown as a visible sign
    assert char not in err.render()


def test_a_cr_only_file_is_refused_at_its_first_cr():
    err = first_error((HEAD + "# a comment\n" + RULE).replace("\n", "\r"))
    assert (err.first.span.line, err.first.span.col) == (1, 10)
    assert "LF or CRLF" in err.first.hint


def test_crlf_and_cr_runs_before_lf_are_line_ends():
    ruleset = parse((HEAD + "# c\r\r\n" + RULE).replace("\n", "\r\n"))
    assert [r.span.line for r in ruleset.rules] == [5]
    bad = HEAD + "block b { rule 1: if x is L then y is M $ }\n"
    err = first_error(bad.replace("\n", "\r\n"))
    assert (err.first.span.line, err.first.span.col) == (4, 41) and caret_at(err) == "$"


@pytest.mark.parametrize("char", ["\x1c", "\x1d", "\x1e", "\x00", "\x1b", "\ufeff"])
def test_what_python_or_a_terminal_might_break_on_is_no_line_break_in_a_comment(char):
    # str.splitlines() breaks at \x1c-\x1e: the excerpt once did, the lexer never did
    err = first_error(HEAD + f"# a{char}b\nblock b {{ rule 1: if x is L then y is M $ }}\n")
    assert (err.first.span.line, err.first.span.col) == (5, 41) and caret_at(err) == "$"


# --- lexer, Span and excerpt agree ---------------------------------------------------------

_SAFE = st.characters(blacklist_categories=("Cs",), blacklist_characters='\n\r\v\f\x85\u2028\u2029'
                      '\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069\u200e\u200f\u061c')


@settings(deadline=None)
@given(st.lists(st.text(_SAFE, max_size=12).map(lambda s: "# " + s), max_size=6),
       st.integers(0, 30), st.sampled_from(["", "\ufeff"]), st.booleans())
def test_the_reported_position_is_where_the_culprit_is_shown(comments, indent, bom, crlf):
    text = bom + HEAD + "".join(c + "\n" for c in comments) + " " * indent + "$\n"
    if crlf:
        text = text.replace("\n", "\r\n")
    err = first_error(text)
    d = err.first
    assert (d.span.line, d.span.col) == (4 + len(comments), indent + 1)
    assert caret_at(err) == "$" and excerpt_lines(err)[0] == " " * indent + "$"


def test_a_name_typed_with_combining_marks_is_the_precomposed_name():
    nfd, nfc = "cafe\u0301", "caf\u00e9"
    ruleset = parse(HEAD.replace("input x", f"input {nfd}").replace("if x", f"if {nfd}")
                    + RULE.replace("if x", f"if {nfd}"))
    assert ruleset.inputs[0].name == nfc and ruleset.rules[0].premise.var == nfc
    # columns count the composed text, and the excerpt shows that same text
    err = first_error(HEAD.replace("input x", f"input {nfd}")
                      + f"block b {{ rule 1: if {nfd} is L and {nfd} is Q then y is M }}\n")
    d = err.first
    assert (d.span.line, d.span.col) == (4, 36) and d.code == "unknown-term"
    line, caret = excerpt_lines(err)
    assert line[35:44] == f"{nfc} is Q" and caret == " " * 35 + "^" * 9


def test_comments_and_strings_stay_as_written():
    text = f'ruleset r "cafe\u0301"\n# cafe\u0301 \u212b\ninput x\u0301'
    assert normalise(text) == text  # only the code is put in NFC; here it has nothing to do
    assert normalise("Ω \u212b # \u212b") == "Ω \u00c5 # \u212b"
    assert parse('ruleset r "cafe\u0301"\n').description == "cafe\u0301"


def test_normalise_is_idempotent():
    for text in ["\ufeff\ufeffa\r\r\nb", "e\u0301 # e\u0301\n\"e\u0301\" e\u0301", "\r\r\r"]:
        assert normalise(normalise(text)) == normalise(text)


def test_a_byte_order_mark_leaves_columns_alone():
    err = first_error("\ufeffruleset 3r\n")
    assert (err.first.span.line, err.first.span.col) == (1, 9)
    assert excerpt_lines(err) == ("ruleset 3r", " " * 8 + "^")


# --- the excerpt ---------------------------------------------------------------------------


def test_a_megabyte_line_prints_a_bounded_excerpt_around_the_column():
    filler = " or ".join(["x is L"] * 100_000)  # one line of ~1 MB (under the size limit)
    text = HEAD + f"block b {{ rule 1: if {filler} or x is Q then y is M }}\n"
    assert len(filler) > 900_000 and len(text.encode()) <= limits.MAX_FILE_BYTES
    err = first_error(text)
    rendered = err.render()
    assert len(rendered) < 2 * EXCERPT_WIDTH + 200
    line, caret = excerpt_lines(err)
    assert line.startswith("…") and line.endswith("then y is M }")
    start = len(caret) - len(caret.lstrip(" "))
    assert line[start : start + 6] == "x is Q" and caret.strip() == "^" * 6


def test_a_long_line_cut_on_both_sides():
    span = Span("f", 1, 5001, 1, 5002)
    line, caret = Span.excerpt(span, "a" * 5000 + "$" + "b" * 5000).split("\n")
    assert line.startswith("    …") and line.endswith("…")
    assert len(line) == 4 + EXCERPT_WIDTH + 2
    assert line[len(caret) - 1] == "$" and caret.endswith("^")


def test_a_caret_past_the_end_of_the_line():
    assert Span("f", 1, 4, 1, 5).excerpt("abc\n") == "    abc\n       ^"
    assert Span("f", 3, 1, 3, 2).excerpt("abc\n") == ""


def test_wide_characters_tabs_and_controls_keep_the_caret_under_the_culprit():
    # 漢字 take two cells each; a tab shows as one space; an ESC as a sign, never raw
    err = first_error('ruleset r "漢字\tx\u0301\x1b" $\n')
    line, caret = excerpt_lines(err)
    assert line == 'ruleset r "漢字 x\u0301\u241b" $'
    assert caret == " " * (10 + 1 + 4 + 1 + 1 + 1 + 1 + 1) + "^"


def test_a_bidi_control_is_not_printed_raw_in_its_excerpt():
    err = first_error(HEAD + "# \u202e evil\n" + RULE)
    assert err.first.code == "bidi-control" and "\u202e" not in err.render()
    assert caret_at(err) == "\ufffd"


def test_an_error_carrying_sources_of_several_files_shows_each_files_line():
    a = Diagnostic("error", "m", Span("a.fz", 2, 3, 2, 4), None, "x")
    b = Diagnostic("error", "n", Span("b.fz", 1, 1, 1, 2), None, "y")
    rendered = DslError([a, b], {"a.fz": "one\ntw$o\n", "b.fz": "?\n"}).render()
    assert rendered == ("a.fz:2:3: error: m\n    tw$o\n      ^\n"
                        "b.fz:1:1: error: n\n    ?\n    ^")


# --- the formatter sees the same text -----------------------------------------------------


def test_formatting_crlf_bom_and_nfd_text_is_formatting_its_normalised_text():
    head = HEAD.replace("input x", "input cafe\u0301")
    text = (head.replace("1) }\n", "1) }  # the e\u0301 stays\n", 1) + "# rules\n"
            + RULE.replace("if x", "if cafe\u0301"))
    canonical = format_source(text)
    assert format_source("\ufeff" + text.replace("\n", "\r\n")) == canonical
    assert "input caf\u00e9 in [0, 1]" in canonical and "# the e\u0301 stays" in canonical


def test_fmt_check_says_a_crlf_file_is_not_canonical_and_write_fixes_it(tmp_path, capsys):
    f = tmp_path / "r.fz"
    canonical = format_source(HEAD + RULE)
    f.write_bytes(("\ufeff" + canonical.replace("\n", "\r\n")).encode("utf-8"))
    assert main(["fmt", "--check", str(f)]) == 1
    assert main(["fmt", "--write", str(f)]) == 0
    assert f.read_bytes() == canonical.encode("utf-8")
    assert main(["fmt", "--check", str(f)]) == 0
    capsys.readouterr()
