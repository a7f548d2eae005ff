"""Import a file of another tool as digfuzz text, export a ruleset to one."""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path

from ..dsl import ast
from ..errors import Diagnostic, SemanticError
from .common import fail
from .options import ImportOptions

FORMATS = ("fll", "fis", "fcl")
COMMENT_WIDTH = 96  # characters of a header comment line, "# " included
FORMAT_NAMES = {"fll": "fuzzylite FLL", "fis": "MATLAB FIS", "fcl": "IEC 61131-7 FCL"}


@dataclass(frozen=True)
class Imported:
    ruleset: ast.RuleSet  # checked; spans point into the source file
    text: str  # canonical .fz text with a header comment naming the source
    # the importer's notes (a renamed duplicate term, a widened empty range), then the
    # checker's warnings, at the source file's positions
    warnings: tuple[Diagnostic, ...]


def format_of(path: str | Path, given: str | None) -> str:
    if given is not None:
        return given
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix in FORMATS:
        return suffix
    raise fail("unknown-format", f"cannot tell the format of '{Path(path).name}' from its "
               "extension", hint=f"name it with --from {'|'.join(FORMATS)}")


def _read(fmt: str, text: str, filename: str, options: ImportOptions, renames: dict[str, str],
          notes: list[Diagnostic]) -> ast.RuleSet:
    """The format's reader; FLL and FIS add to `notes` what comes in under another spelling."""
    if fmt == "fll":
        from .fll import read_fll
        return read_fll(text, filename, options, renames, notes)
    if fmt == "fis":
        from .fis import read_fis
        return read_fis(text, filename, options, renames, notes)
    from .fcl import read_fcl
    return read_fcl(text, filename, options, renames)


def import_text(text: str, filename: str, fmt: str,
                options: ImportOptions | None = None) -> Imported:
    """Read `text` (a file of format `fmt`) into a checked ruleset and its .fz text; every
    problem is a DslError at the source file's line and column."""
    from ..dsl import check
    from ..dsl.format import format_ruleset

    renames: dict[str, str] = {}
    notes: list[Diagnostic] = []
    rs = _read(fmt, text, filename, options or ImportOptions(), renames, notes)
    diagnostics = check(rs)
    errors = [d for d in diagnostics if d.severity == "error"]
    if errors:
        raise SemanticError(errors, {filename: text})
    header = (f"# Imported from {Path(filename).name} ({FORMAT_NAMES[fmt]}) by digfuzz import.\n"
              "# Comments of the source file are not carried over.\n"
              + "".join(f"# Renamed {old} to {new}: '{old}' is a digfuzz keyword.\n"
                        for old, new in sorted(renames.items()))
              + "".join(_comment(f"Line {d.span.line}: {d.message}.") for d in notes) + "\n")
    body = format_ruleset(rs)
    first, _, rest = body.partition("\n")
    return Imported(rs, f"{first}\n\n{header}{rest.lstrip(chr(10))}",
                    tuple(notes) + tuple(d for d in diagnostics if d.severity == "warning"))


def _comment(text: str) -> str:
    return "".join(f"# {line}\n" for line in textwrap.wrap(text, COMMENT_WIDTH - 2))


def import_file(path: str | Path, fmt: str | None = None,
                options: ImportOptions | None = None) -> Imported:
    from ..dsl.loader import read_text

    fmt = format_of(path, fmt)
    return import_text(read_text(Path(path)), str(path), fmt, options)


def export_ruleset(rs: ast.RuleSet, fmt: str, strip_runtime: bool = False,
                   notes: list[Diagnostic] | None = None) -> str:
    """The text of a checked ruleset in `fmt`; what the format cannot hold is an
    InterchangeError naming each construct (docs/interchange.md). ``notes`` gets a warning
    for what the export writes otherwise than the ruleset does (a FIS term it adds)."""
    from .portable import prepare

    plain = prepare(rs, fmt.upper(), strip_runtime)
    if fmt == "fll":
        from .fll import write_fll
        return write_fll(plain)
    if fmt == "fis":
        from .fis import write_fis
        return write_fis(plain, notes)
    from .fcl import write_fcl
    return write_fcl(plain)
