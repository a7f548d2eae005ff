"""Files -> a checked, self-contained RuleSet: read UTF-8, resolve includes, check.

An included file is a *library*: only `terms` declarations (and includes of further
libraries). Its term sets come before the including file's; the result has no includes
left, so it can be formatted, compiled or shipped on its own.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..errors import Diagnostic, DslError, DslSyntaxError, SemanticError
from ..span import NO_SPAN, Span
from . import ast
from .check_pass import check, raise_on_errors
from .limits import MAX_FILE_BYTES
from .parser import parse


def read_text(path: Path, span: Span = NO_SPAN) -> str:
    """The file as UTF-8 text; bad bytes give an error at their line and column."""
    name = str(path)
    try:
        if path.stat().st_size > MAX_FILE_BYTES:
            raise DslSyntaxError(Diagnostic("error", f"file is over the limit of {MAX_FILE_BYTES} "
                                            "bytes", Span(name, 1, 1, 1, 2), None, "limit-size"))
        data = path.read_bytes()
    except OSError as err:
        raise DslError(Diagnostic("error", f"cannot read '{name}': {err.strerror or err}", span,
                                  None, "missing-file")) from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        col = err.start - (data.rfind(b"\n", 0, err.start) + 1) + 1  # in bytes: the text is bad
        raise DslSyntaxError(Diagnostic(
            "error", f"the file is not valid UTF-8 (byte 0x{data[err.start]:02x})",
            Span(name, line, col, line, col + 1), "save the file as UTF-8", "bad-encoding",
        )) from None


def load_library(path: Path, span: Span, stack: tuple[Path, ...],
                 sources: dict[str, str]) -> tuple[ast.TermSet, ...]:
    if path in stack:
        chain = " -> ".join(p.name for p in stack + (path,))
        raise SemanticError(Diagnostic("error", f"include cycle: {chain}", span, None,
                                       "include-cycle"), sources.get(span.file))
    text = read_text(path, span)
    sources[str(path)] = text
    lib = parse(text, str(path), start="library")
    others = lib.inputs + lib.outputs + lib.facts + lib.events + lib.counters + lib.blocks
    problems = [Diagnostic("error", "an included file may contain only 'terms' declarations",
                           d.span, "move this into the including file", "include-not-library")
                for d in others + lib.operators]
    if problems:
        raise SemanticError(problems, text)
    return merged_termsets(lib, path, stack + (path,), sources)


def merged_termsets(ruleset: ast.RuleSet, path: Path, stack, sources) -> tuple[ast.TermSet, ...]:
    found: tuple[ast.TermSet, ...] = ()
    for inc in ruleset.includes:
        found += load_library((path.parent / inc.path).resolve(), inc.span, stack, sources)
    return found + ruleset.termsets


def load_unchecked(path) -> tuple[ast.RuleSet, dict[str, str]]:
    """(ruleset with includes merged, file name -> source text), without the checker."""
    path = Path(path)
    sources: dict[str, str] = {}
    text = read_text(path)
    sources[str(path)] = text
    ruleset = parse(text, str(path))
    termsets = merged_termsets(ruleset, path.resolve(), (path.resolve(),), sources)
    return replace(ruleset, includes=(), termsets=termsets), sources


def load(path) -> ast.RuleSet:
    ruleset, sources = load_unchecked(path)
    raise_on_errors(check(ruleset), sources)
    return ruleset
