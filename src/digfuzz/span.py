"""Source positions: every AST node and every diagnostic carries a Span."""

from __future__ import annotations

from dataclasses import dataclass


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
        """The source line of the span's start with a caret run under the span."""
        lines = source.splitlines()
        if not 1 <= self.line <= len(lines):
            return ""
        text = lines[self.line - 1].expandtabs(1)
        width = self.end_col - self.col if self.end_line == self.line else len(text) - self.col + 1
        caret = " " * (self.col - 1) + "^" * max(1, width)
        return f"    {text}\n    {caret}"


NO_SPAN = Span("<built>", 0, 0, 0, 0)
