"""The `digfuzz` command. Each area registers its subcommands from its own module.

Exit codes: 0 ok, 1 bad input (diagnostics printed), 2 usage error, 3 internal error.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from .. import __version__
from ..errors import DslError

# module name -> it defines register(subparsers); the order is the help order.
COMMAND_MODULES = ("dsl_cmds", "explain", "compile_cmds", "interchange_cmds", "test_cmds", "sim_cmds", "run_cmds", "report_cmds", "demo")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="digfuzz", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"digfuzz {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:  # an area not built yet
            if exc.name != f"{__name__}.{name}":
                raise
            continue
        module.register(sub)
    return parser


def safe_streams() -> None:
    """Text stdout/stderr cannot encode (a Greek name on a cp1252 console) is written as
    backslash escapes (\\u03b1) instead of failing the command."""
    for stream in (sys.stdout, sys.stderr):
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")


# what an OSError means for the path it names, in the words of someone who gave that path
_OS_ERROR_MEANING = (
    (FileExistsError, "is a file, where a folder is needed"),
    (NotADirectoryError, "goes through a file as if it were a folder"),
    (IsADirectoryError, "is a folder, where a file is needed"),
    (FileNotFoundError, "does not exist"),
    (PermissionError, "may not be written or read here (permission denied)"),
)


def os_error_line(err: Exception) -> str:
    """One line for a failed file operation: the path and what is wrong with it, not an
    errno (`[Errno 17] File exists: 'out'`); other errors as they print."""
    name = getattr(err, "filename", None)
    if name is None:
        return str(err)
    folder = Path(name).parent
    if isinstance(err, FileNotFoundError) and not folder.is_dir():
        return f"'{name}': its folder '{folder}' does not exist"
    for kind, meaning in _OS_ERROR_MEANING:
        if isinstance(err, kind):
            return f"'{name}' {meaning}"
    return f"'{name}': {err.strerror or err}"


def main(argv: list[str] | None = None) -> int:
    safe_streams()
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except DslError as err:
        print(err.render(), file=sys.stderr)
        return 1
    except (OSError, UnicodeDecodeError) as err:
        print(f"digfuzz: error: {os_error_line(err)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except Exception as err:  # noqa: BLE001 - the CLI never shows a traceback unasked
        if args.debug:
            raise
        print(f"digfuzz: internal error: {type(err).__name__}: {err} (rerun with --debug)",
              file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
