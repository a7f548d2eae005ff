"""Text -> AST: the lazily built LALR parser, the pre-parse checks, the transformer call.

Before lexing, the text is normalised (`span.normalise`: no leading BOM, CRLF read as LF,
the code outside comments and strings in NFC), and every position, error source and
excerpt counts in that text. LF is then the only line break: any other character that
an editor may show as one (a lone CR, VT, FF, NEL, U+2028, U+2029) is refused wherever it
is, comments and strings included, since the parser would not see the line break the
reader sees.

The Lark object is built once, on first use, so `import digfuzz.dsl` never loads lark.
"""

from __future__ import annotations

import re
from contextvars import ContextVar
from functools import lru_cache

from ..errors import Diagnostic, DslSyntaxError
from ..span import Span, normalise, position
from . import limits

# Trojan Source (CVE-2021-42574): text that displays differently from how it parses.
BIDI_CONTROLS = re.compile("[\u202a-\u202e\u2066-\u2069\u200e\u200f\u061c]")

# Line breaks other than LF (after CRLF -> LF): shown as one by some editor, not by the lexer.
LINE_BREAKS = {
    "\r": "a carriage return (U+000D) not followed by a line feed",
    "\v": "a vertical tab (U+000B)",
    "\f": "a form feed (U+000C)",
    "\x85": "a next-line character (U+0085)",
    "\u2028": "a line separator (U+2028)",
    "\u2029": "a paragraph separator (U+2029)",
}
_LINE_BREAK = re.compile("[" + "".join(LINE_BREAKS) + "]")


# Where the lexer reports COMMENT tokens while `parse_with_comments` runs; None otherwise.
_comment_sink: ContextVar[list | None] = ContextVar("comment_sink", default=None)


def _on_comment(tok):
    sink = _comment_sink.get()
    if sink is not None:
        sink.append(tok)
    return tok


@lru_cache(maxsize=1)
def lark_parser():
    from lark import Lark

    return Lark.open(
        "grammar.lark", rel_to=__file__, parser="lalr", strict=True,
        propagate_positions=True, start=["start", "library"], cache=False,
        lexer_callbacks={"COMMENT": _on_comment},
    )


def check_line_breaks(text: str, filename: str) -> None:
    found = _LINE_BREAK.search(text)
    if found:
        line, col = position(text, found.start())
        raise DslSyntaxError(Diagnostic(
            "error", f"{LINE_BREAKS[found.group()]}: only LF or CRLF ends a line",
            Span(filename, line, col, line, col + 1),
            "save the file with LF or CRLF line ends" if found.group() == "\r" else
            "an editor may show a line break here that the parser does not see; remove it, "
            f"or in a string write it as \\u{ord(found.group()):04x}", "bad-line-break",
        ), text)


def check_bidi(text: str, filename: str) -> None:
    found = BIDI_CONTROLS.search(text)
    if found:
        line, col = position(text, found.start())
        raise DslSyntaxError(Diagnostic(
            "error", f"bidirectional control character U+{ord(found.group()):04X} in the file",
            Span(filename, line, col, line, col + 1),
            "such characters make text display differently from how it parses; remove it",
            "bidi-control",
        ), text)


def parse_tree(text: str, filename: str = "<string>", start: str = "start"):
    """The lark tree of `text` (normalised: see the module's doc), after the size, line
    break, bidi and depth checks."""
    from lark.exceptions import UnexpectedInput

    from .syntax_errors import syntax_error

    limits.check_size(text, filename)
    text = normalise(text)
    check_line_breaks(text, filename)
    check_bidi(text, filename)
    try:
        tree = lark_parser().parse(text, start=start)
    except UnexpectedInput as exc:
        raise syntax_error(exc, text, filename, start) from None
    try:
        limits.check_depth(tree, filename)
    except DslSyntaxError as err:
        raise DslSyntaxError(err.diagnostics, text) from None
    return tree


def parse(text: str, filename: str = "<string>", start: str = "start"):
    """Syntax only: text -> RuleSet (names are not resolved; see check.py)."""
    tree = parse_tree(text, filename, start)
    return tree_to_ruleset(tree, normalise(text), filename)


def parse_with_comments(text: str, filename: str = "<string>", start: str = "start"):
    """(lark tree, RuleSet, COMMENT tokens in source order), from one parse."""
    sink: list = []
    reset = _comment_sink.set(sink)
    try:
        tree = parse_tree(text, filename, start)
    finally:
        _comment_sink.reset(reset)
    return tree, tree_to_ruleset(tree, normalise(text), filename), sink


def tree_to_ruleset(tree, text: str, filename: str):
    """The transformer over a tree of `parse_tree`, with its errors made positioned."""
    from lark.exceptions import VisitError

    from .transform import ToAst

    try:
        ruleset = ToAst(filename).transform(tree)
    except VisitError as exc:  # an error raised inside a transformer method
        err = exc.orig_exc
        if isinstance(err, DslSyntaxError) and err.source is None:
            err = DslSyntaxError(err.diagnostics, text)
        raise err from None
    try:
        limits.check_rule_count(ruleset)
    except DslSyntaxError as err:
        raise DslSyntaxError(err.diagnostics, text) from None
    return ruleset
