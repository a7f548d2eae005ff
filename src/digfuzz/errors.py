"""The one error family of the API: DslError and its subclasses.

A DslError holds one or more Diagnostics; str(error) renders each as
``file:line:col: severity: message`` followed by the source line and a caret. Its
source is the text of the one file the diagnostics are in, or a mapping file name ->
text (the loader's, for a file and its includes): each diagnostic then shows its own
file's line.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from .span import NO_SPAN, Span


@dataclass(frozen=True)
class Diagnostic:
    severity: str  # "error" | "warning"
    message: str
    span: Span = NO_SPAN
    hint: str | None = None  # e.g. "did you mean 'LR'?"
    code: str = ""  # stable short id, e.g. "unknown-term"; tests and docs key on it

    def render(self, source: str | None = None) -> str:
        # A diagnostic about no place in a file (e.g. a missing kernel input) has no position.
        where = f"{self.span}: " if self.span.line > 0 else ""
        head = f"{where}{self.severity}: {self.message}"
        if self.hint:
            head += f" ({self.hint})"
        if source is not None and self.span.line > 0:
            excerpt = self.span.excerpt(source)
            if excerpt:
                head += "\n" + excerpt
        return head

    def as_json(self) -> dict:
        """The diagnostic as JSON values: where it is (1-based line and column, the end
        exclusive), what it says and its stable code."""
        s = self.span
        return {"severity": self.severity, "code": self.code, "message": self.message,
                "hint": self.hint, "file": s.file, "line": s.line, "column": s.col,
                "end_line": s.end_line, "end_column": s.end_col}


class DslError(Exception):
    """Base of every error the front end, the compiler or a loader raises for bad input."""

    def __init__(self, diagnostics: list[Diagnostic] | Diagnostic,
                 source: str | Mapping[str, str] | None = None):
        if isinstance(diagnostics, Diagnostic):
            diagnostics = [diagnostics]
        self.diagnostics: list[Diagnostic] = list(diagnostics)
        self.source = source
        super().__init__(self.render())

    def source_of(self, diagnostic: Diagnostic) -> str | None:
        if isinstance(self.source, Mapping):
            return self.source.get(diagnostic.span.file)
        return self.source

    def render(self) -> str:
        return "\n".join(d.render(self.source_of(d)) for d in self.diagnostics)

    @property
    def first(self) -> Diagnostic:
        return self.diagnostics[0]


class DslSyntaxError(DslError):
    """The text does not follow the grammar (or breaks a size/depth limit)."""


class SemanticError(DslError):
    """The text parses but means something invalid (unknown name, cycle, bad number...)."""


class CompileError(DslError):
    """The ruleset is valid but cannot be lowered or compiled (or an artifact mismatches)."""


class KernelInputError(CompileError):
    """A compiled kernel was called with inputs or state it cannot take: a wrong shape, a
    missing or unknown input name, a state made for another batch size. The message names
    the expected shape and the kernel's input names. A CompileError subclass, so code that
    caught the earlier missing-input CompileError still does."""


@dataclass
class DiagnosticSink:
    """Collects diagnostics during a pass so that one pass reports every problem."""

    items: list[Diagnostic] = field(default_factory=list)

    def error(self, code: str, message: str, span: Span = NO_SPAN, hint: str | None = None) -> None:
        self.items.append(Diagnostic("error", message, span, hint, code))

    def warning(self, code: str, message: str, span: Span = NO_SPAN, hint: str | None = None) -> None:
        self.items.append(Diagnostic("warning", message, span, hint, code))

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.items if d.severity == "error"]

    @property
    def warnings(self) -> list[Diagnostic]:
        return [d for d in self.items if d.severity == "warning"]
