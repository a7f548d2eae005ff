"""`digfuzz import FILE [-o OUT.fz] [--from fll|fis|fcl] [--nan-default V]` and
`digfuzz export FILE.fz --to fll|fis|fcl [-o OUT] [--strip-runtime]` (docs/interchange.md)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

FORMATS = ("fll", "fis", "fcl")  # digfuzz.interchange.FORMATS; kept here so --help needs no import


def nan_default(text: str) -> float | str:
    if text in ("hold", "midpoint"):
        return text
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, 'hold' or 'midpoint', not "
                                         f"'{text}'") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, not '{text}'")
    return value


def emit(text: str, output: str | None) -> None:
    if output is None:
        sys.stdout.write(text)
        return
    from .dsl_cmds import write_atomically

    path = Path(output)
    if path.exists():
        write_atomically(path, text)
    else:
        path.write_text(text, encoding="utf-8", newline="\n")
    print(f"wrote {path}", file=sys.stderr)


def run_import(args) -> int:
    from ..interchange import ImportOptions, import_file

    imported = import_file(args.file, args.source_format, ImportOptions(args.nan_default))
    sources = {args.file: Path(args.file).read_text(encoding="utf-8", errors="replace")}
    for w in imported.warnings:
        print(w.render(sources.get(w.span.file)), file=sys.stderr)
    emit(imported.text, args.output)
    return 0


def run_export(args) -> int:
    from .. import load
    from ..interchange import export_ruleset

    ruleset = load(args.file)
    notes: list = []
    text = export_ruleset(ruleset, args.to, strip_runtime=args.strip_runtime, notes=notes)
    if notes:  # the excerpts come from the file as it is on disk
        source = Path(args.file).read_text(encoding="utf-8", errors="replace")
        for note in notes:
            print(note.render(source), file=sys.stderr)
    emit(text, args.output)
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("import", help="read a fuzzylite .fll, MATLAB .fis or FCL file as "
                                             "digfuzz text")
    p.add_argument("file", help="the file to read")
    p.add_argument("-o", "--output", help="the .fz file to write (default: stdout)")
    p.add_argument("--from", dest="source_format", choices=FORMATS,
                   help="the file's format (default: from its extension)")
    p.add_argument("--nan-default", type=nan_default, default=None, metavar="NUMBER|hold|midpoint",
                   help="what an output with 'default: nan' takes when no rule fires "
                        "(default: nan, digfuzz's 'default nan')")
    p.set_defaults(func=run_import)
    e = subparsers.add_parser("export", help="write a ruleset as fuzzylite FLL, MATLAB FIS or FCL")
    e.add_argument("file", help="the .fz ruleset")
    e.add_argument("--to", required=True, choices=FORMATS, help="the format to write")
    e.add_argument("-o", "--output", help="where to write (default: stdout)")
    e.add_argument("--strip-runtime", action="store_true",
                   help="leave out what only the machine side uses (bindings, scales, roles, "
                        "events, properties), writing facts into the premises that read them; "
                        "the outputs stay the same")
    e.set_defaults(func=run_export)
