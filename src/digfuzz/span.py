"""Source positions: every AST node and every diagnostic carries a Span.

Positions count in the *normalised* text (`normalise`): a leading byte-order mark is
dropped, CRLF is read as LF (so are more CRs before an LF) and the code (everything but
comments and string literals, which stay as written) is put in Unicode NFC. Lines end at
LF only (the front end refuses every other line-break character), columns count code
points from 1. The lexer, `position` and `Span.excerpt` all count in that text, so they
always agree.
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass
from functools import lru_cache

EXCERPT_WIDTH = 160  # characters of a long source line shown around the culprit

# What the lexer reads as a comment or a string (an unclosed one: to the end of the line).
_VERBATIM = re.compile(r'#[^\n]*|"(?:[^"\\\n]|\\.)*"?')
_CRLF = re.compile(r"\r+\n")


@lru_cache(maxsize=8)
def normalise(text: str) -> str:
    """The text every position counts in: no leading BOM, LF line ends, the code in NFC
    (a name typed with combining marks is the name typed precomposed); comments and
    strings as written (a comment is kept verbatim, an include path names the file it
    names). Idempotent, so an excerpt may normalise a text that is normalised already."""
    if text.startswith("\ufeff"):
        text = text.lstrip("\ufeff")
    if "\r" in text:
        text = _CRLF.sub("\n", text)
    if unicodedata.is_normalized("NFC", text):
        return text
    parts, last = [], 0
    for found in _VERBATIM.finditer(text):
        parts += [unicodedata.normalize("NFC", text[last : found.start()]), found.group()]
        last = found.end()
    parts.append(unicodedata.normalize("NFC", text[last:]))
    return "".join(parts)


def position(text: str, offset: int) -> tuple[int, int]:
    """1-based line and column of a character offset of normalised text."""
    line = text.count("\n", 0, offset) + 1
    return line, offset - (text.rfind("\n", 0, offset) + 1) + 1


@lru_cache(maxsize=8)
def _line_starts(text: str) -> tuple[int, ...]:
    return (0, *(found.end() for found in re.finditer("\n", text)))


def source_line(text: str, line: int) -> str | None:
    """Line `line` (1-based) of normalised text, without its LF; None past the end. Line
    offsets are kept for the last few texts: many diagnostics on one file cost one scan."""
    starts = _line_starts(text)
    if not 1 <= line <= len(starts):
        return None
    start = starts[line - 1]
    end = starts[line] - 1 if line < len(starts) else len(text)
    return text[start:end]


def _shown(ch: str) -> tuple[str, int]:
    """How a character is printed in an excerpt, and its width in terminal cells. Control
    and format characters (a CR, an ESC, a bidi control...) are shown as a visible sign, so
    that printing an excerpt never moves the cursor or reorders the line."""
    if ch == "\t":
        return " ", 1
    code = ord(ch)
    if code < 0x20:
        return chr(0x2400 + code), 1  # ␀ ... ␟ (control pictures)
    if code == 0x7F:
        return "\u2421", 1  # ␡
    if code < 0x7F:
        return ch, 1
    category = unicodedata.category(ch)
    if category in ("Cc", "Cf", "Cs", "Zl", "Zp"):
        return "\ufffd", 1
    if category in ("Mn", "Me"):
        return ch, 0
    return ch, 2 if unicodedata.east_asian_width(ch) in ("W", "F") else 1


@dataclass(frozen=True)
class Span:
    """A region of one source file; lines and columns are 1-based, end is exclusive."""

    file: str
    line: int
    col: int
    end_line: int
    end_col: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"

    def excerpt(self, source: str) -> str:
        """The source line of the span's start with a caret run under the span. A line
        longer than EXCERPT_WIDTH is cut to a window around the span, with '…' where cut."""
        text = source_line(normalise(source), self.line)
        if text is None:
            return ""
        start = min(max(self.col - 1, 0), len(text))
        end = self.end_col - 1 if self.end_line == self.line else len(text)
        end = min(max(end, start + 1), len(text))
        lo, hi = 0, len(text)
        if len(text) > EXCERPT_WIDTH:
            lo = max(0, min(start - EXCERPT_WIDTH // 4, len(text) - EXCERPT_WIDTH))
            hi = lo + EXCERPT_WIDTH
        shown = [_shown(ch) for ch in text[lo:hi]]
        line = "".join(s for s, _ in shown)
        line = ("…" if lo else "") + line + ("…" if hi < len(text) else "")
        pad = (1 if lo else 0) + sum(w for _, w in shown[: start - lo])
        width = sum(w for _, w in shown[start - lo : min(end, hi) - lo])
        return f"    {line}\n    {' ' * pad}{'^' * max(1, width)}"


NO_SPAN = Span("<built>", 0, 0, 0, 0)
