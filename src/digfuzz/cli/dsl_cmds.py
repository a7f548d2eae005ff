"""`digfuzz check FILE...` and `digfuzz fmt FILE [--check | --write]`."""

from __future__ import annotations

import os
import re
import sys
import tempfile
from pathlib import Path

from ..errors import DslError


def render(diagnostic, sources: dict[str, str]) -> str:
    return diagnostic.render(sources.get(diagnostic.span.file))


def check_file(path: str) -> tuple[int, int]:
    """Print every diagnostic of one file; (errors, warnings)."""
    from ..dsl import check
    from ..dsl.loader import load_unchecked

    try:
        ruleset, sources = load_unchecked(path)
    except DslError as err:
        print(err.render(), file=sys.stderr)
        return len(err.diagnostics), 0
    diagnostics = check(ruleset)
    for d in diagnostics:
        print(render(d, sources), file=sys.stderr)
    errors = sum(d.severity == "error" for d in diagnostics)
    return errors, len(diagnostics) - errors


def run_check(args) -> int:
    failed = False
    for path in args.files:
        errors, warnings = check_file(path)
        failed |= errors > 0
        if not args.quiet:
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


def count_comments(text: str) -> int:
    """Comment tokens in the text: the formatter does not keep comments."""
    return sum(1 for line in text.splitlines() if "#" in STRING.sub("", line))


STRING = re.compile(r'"(?:[^"\\\n]|\\.)*"')


def run_fmt(args) -> int:
    from ..dsl import format_ruleset, parse
    from ..dsl.loader import read_text

    path = Path(args.file)
    text = read_text(path)
    canonical = format_ruleset(parse(text, str(path)))
    if args.check:
        if text != canonical:
            print(f"{path}: not in canonical form (run 'digfuzz fmt --write {path}')",
                  file=sys.stderr)
            return 1
        return 0
    if args.write:
        comments = count_comments(text)
        if comments:
            print(f"{path}: not rewritten: the canonical form would drop its {comments} "
                  "comment line(s)", file=sys.stderr)
            return 1
        if text != canonical:
            write_atomically(path, canonical)
        return 0
    sys.stdout.write(canonical)
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("check", help="parse and check rule files, print every diagnostic")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("-q", "--quiet", action="store_true", help="print diagnostics only")
    p.set_defaults(func=run_check)

    p = subparsers.add_parser("fmt", help="print a rule file in canonical form")
    p.add_argument("file", metavar="FILE")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="exit 1 if the file is not canonical")
    mode.add_argument("--write", action="store_true", help="rewrite the file in place (atomically)")
    p.set_defaults(func=run_fmt)
