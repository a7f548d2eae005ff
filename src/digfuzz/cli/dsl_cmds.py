"""`digfuzz check [--machine NAME] FILE...` and `digfuzz fmt FILE [--check | --write]`."""

from __future__ import annotations

import argparse
import difflib
import os
import sys
import tempfile
from pathlib import Path

from ..errors import DslError


def render(diagnostic, sources: dict[str, str]) -> str:
    return diagnostic.render(sources.get(diagnostic.span.file))


def check_file(path: str, machine: str | None = None) -> tuple[int, int, list[str]]:
    """(errors, warnings, every diagnostic rendered) of one file; `machine`: check the
    contract with that machine (else with the file's own machine line, if any)."""
    from ..dsl import check
    from ..dsl.loader import load_unchecked

    try:
        ruleset, sources = load_unchecked(path)
    except DslError as err:
        return len(err.diagnostics), 0, [err.render()]
    diagnostics = check(ruleset, machine=machine)
    errors = sum(d.severity == "error" for d in diagnostics)
    return errors, len(diagnostics) - errors, [render(d, sources) for d in diagnostics]


def run_check(args) -> int:
    """Diagnostics on stderr, one summary line per file on stdout; -q: no output at all."""
    failed = False
    for path in args.files:
        errors, warnings, texts = check_file(path, args.machine)
        failed |= errors > 0
        if args.quiet:
            continue
        for text in texts:
            print(text, file=sys.stderr)
        status = "ok" if not errors else f"{errors} error(s)"
        print(f"{path}: {status}, {warnings} warning(s)")
    return 1 if failed else 0


def write_atomically(path: Path, text: str) -> None:
    """Write beside the file, then rename over it: a crash leaves the old or the new file."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as out:
            out.write(text)
            out.flush()
            os.fsync(out.fileno())
        os.chmod(tmp, path.stat().st_mode & 0o7777)  # mkstemp makes 0600; keep the file's mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def short_diff(text: str, canonical: str, name: str, limit: int = 40) -> str:
    lines = list(difflib.unified_diff(text.splitlines(keepends=True),
                                      canonical.splitlines(keepends=True),
                                      f"{name}", f"{name} (canonical)", n=1))
    shown = "".join(line if line.endswith("\n") else line + "\n" for line in lines[:limit])
    more = len(lines) - limit
    return shown + (f"... {more} more diff line(s)\n" if more > 0 else "")


def run_fmt(args) -> int:
    from ..dsl.format import format_source, lost_in_formatting
    from ..dsl.loader import read_text

    path = Path(args.file)
    text = read_text(path)
    canonical = format_source(text, str(path))
    if args.check:
        if text != canonical:
            sys.stdout.write(short_diff(text, canonical, str(path)))
            print(f"{path}: not in canonical form (run 'digfuzz fmt --write {path}')",
                  file=sys.stderr)
            return 1
        return 0
    if args.write:
        if text == canonical:
            return 0
        lost = lost_in_formatting(text, canonical, str(path))
        if lost:  # a formatter bug: never let it cost the file anything
            print(f"{path}: not rewritten: {lost} after formatting", file=sys.stderr)
            return 1
        write_atomically(path, canonical)
        return 0
    sys.stdout.write(canonical)
    return 0


def machine_name(text: str) -> str:
    """`--machine`: a shipped machine profile's name (else a usage error listing them)."""
    from ..contract import profile_names

    if text not in profile_names():
        raise argparse.ArgumentTypeError(f"unknown machine {text!r}; known machines: "
                                         f"{', '.join(profile_names())}")
    return text


def register(subparsers) -> None:
    p = subparsers.add_parser("check", help="parse and check rule files, print every diagnostic")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("--machine", type=machine_name, metavar="NAME",
                   help="check what the files bind against this machine's profile (lab, 20t); "
                        "by default against the machine each file names, if any")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="print nothing, not even errors: the exit code alone says it "
                        "(0 ok, 1 an error in some file)")
    p.set_defaults(func=run_check)

    p = subparsers.add_parser("fmt", help="print a rule file in canonical form")
    p.add_argument("file", metavar="FILE")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="exit 1 if the file is not canonical")
    mode.add_argument("--write", action="store_true", help="rewrite the file in place (atomically)")
    p.set_defaults(func=run_fmt)
