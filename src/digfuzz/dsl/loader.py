"""Files -> a checked, self-contained RuleSet: read UTF-8, resolve includes, check.

An included file is a *library*: only `terms` declarations (and includes of further
libraries). Its term sets come before the including file's; the result has no includes
left, so it can be formatted, compiled or shipped on its own.

Includes are a boundary: a path is relative to the including file, and what it leads
to, symlinks resolved, must be a regular file inside the folder tree of the top-level
file (or of `include_root`). Absolute paths, paths leading outside, directories, FIFOs,
devices and sockets are refused at the include's string, before anything is read, and
the text of a refused file is never shown. A file is read with one bounded read after
its size is checked, so a file that grows, or a device, cannot cost more than the limit.
A file reached twice by two paths (a diamond) is included once; a cycle is an error.
"""

from __future__ import annotations

import hashlib
import os
import re
import stat
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..errors import Diagnostic, DslError, DslSyntaxError, SemanticError
from ..span import NO_SPAN, Span, normalise, position, source_line
from . import ast, limits
from .check_pass import check
from .parser import parse

_STRING = re.compile(r'"(?:[^"\\\n]|\\.)*"')
_OPEN_FLAGS = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) \
    | getattr(os, "O_CLOEXEC", 0)  # a FIFO that slipped past the stat must not block open()


def shown(path: str) -> str:
    """A path as it may be printed: non-printable characters escaped, bounded length."""
    text = "".join(c if c.isprintable() else f"\\u{ord(c):04x}" for c in path[:200])
    return text + ("…" if len(path) > 200 else "")


def kind_of(mode: int) -> str:
    for test, kind in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return kind
    return "not a regular file"


def _error(message: str, span: Span, code: str, hint: str | None = None, source=None):
    """A refused include is a SemanticError (as a cycle), a broken limit a DslSyntaxError (as
    the parser's), a file that cannot be read (missing-file, not-a-file) a DslError."""
    kind = SemanticError if code.startswith("include-") else \
        DslSyntaxError if code.startswith("limit-") else DslError
    return kind(Diagnostic("error", message, span, hint, code), source)


def read_bytes(path: Path, name: str, span: Span = NO_SPAN, limit: int | None = None,
               too_big: str = "", code: str = "not-a-file", source=None) -> tuple[bytes, tuple]:
    """(the bytes of a regular file, its (device, inode)); at most `limit` (default: the
    file size limit) bytes are ever read. Errors are at `span` (the include's string; no
    position for the top-level file)."""
    limit = limits.MAX_FILE_BYTES if limit is None else limit
    size_span = span if span.line > 0 else Span(name, 1, 1, 1, 2)
    over = _error(too_big or f"'{name}' is over the limit of {limit} bytes", size_span,
                  "limit-size", None, source)
    try:
        info = os.stat(path)
        if not stat.S_ISREG(info.st_mode):
            raise _error(f"cannot read '{name}': it is {kind_of(info.st_mode)}, not a regular "
                         "file", span, code, None, source)
        if info.st_size > limit:
            raise over
        fd = os.open(path, _OPEN_FLAGS)
        with open(fd, "rb", closefd=True) as file:
            info = os.fstat(file.fileno())
            if not stat.S_ISREG(info.st_mode):  # replaced between the stat and the open
                raise _error(f"cannot read '{name}': it is {kind_of(info.st_mode)}, not a "
                             "regular file", span, code, None, source)
            data = file.read(limit + 1)
    except OSError as err:
        raise _error(f"cannot read '{name}': {err.strerror or err}", span, "missing-file", None,
                     source) from None
    except ValueError:  # a NUL, or a lone surrogate that no file name can hold
        raise _error(f"cannot read '{name}': not a valid file name", span, "missing-file", None,
                     source) from None
    if len(data) > limit:  # it grew since the stat
        raise over
    return data, (info.st_dev, info.st_ino)


def decode(data: bytes, name: str) -> str:
    """The bytes as UTF-8 text; bad bytes give an error at their line and column, with the
    line up to them as the excerpt."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        before = normalise(data[: err.start].decode("utf-8"))
        end = data.find(b"\n", err.start)
        rest = data[err.start : end if end >= 0 else len(data)].decode("utf-8", "replace")
        line, col = position(before, len(before))
        raise DslSyntaxError(Diagnostic(
            "error", f"the file is not valid UTF-8 (byte 0x{data[err.start]:02x})",
            Span(name, line, col, line, col + 1), "save the file as UTF-8", "bad-encoding",
        ), before + rest) from None


def read_text(path: Path, span: Span = NO_SPAN) -> str:
    """The file as UTF-8 text (as written: see span.normalise for what positions count in);
    bad bytes give an error at their line and column."""
    name = str(path)
    data, _ = read_bytes(Path(path), name, span)
    return decode(data, name)


@dataclass
class _Loading:
    """The state of one load: the include boundary, what is read so far."""

    root: Path
    sources: dict[str, str]
    done: set[tuple] = field(default_factory=set)  # (device, inode) of files merged already
    files: int = 0
    budget: int = 0  # bytes left to read
    explicit_root: bool = False  # `include_root` was given


def path_span(inc: ast.Include, sources: dict[str, str]) -> Span:
    """The span of an include's string (the include's own span covers the keyword too)."""
    s = inc.span
    line = source_line(sources.get(s.file, ""), s.end_line) or ""
    for found in _STRING.finditer(line):
        if found.end() == s.end_col - 1:
            return Span(s.file, s.end_line, found.start() + 1, s.end_line, found.end() + 1)
    return s


def resolve_include(inc: ast.Include, including: Path, state: _Loading) -> tuple[Path, Span]:
    """The file an include names, once it is known to be inside the boundary."""
    span = path_span(inc, state.sources)
    source = state.sources

    def refuse(message: str, code: str, hint: str | None = None):
        return _error(message, span, code, hint, source)

    if not inc.path:
        raise refuse("an include path is empty", "include-bad-path")
    if "\0" in inc.path:
        raise refuse("an include path cannot hold a NUL character", "include-bad-path")
    if len(inc.path) > limits.MAX_INCLUDE_PATH:
        raise refuse(f"an include path is {len(inc.path)} characters long, over the limit of "
                     f"{limits.MAX_INCLUDE_PATH}", "include-bad-path")
    if Path(inc.path).is_absolute():
        raise refuse(f"include path '{shown(inc.path)}' is absolute", "include-outside",
                     "an include path is relative to the including file")
    try:
        target = (including.parent / inc.path).resolve()
    except RuntimeError:  # Python < 3.13 on a symlink loop
        raise refuse(f"cannot read '{shown(inc.path)}': a loop of symbolic links",
                     "missing-file") from None
    except ValueError:  # a lone surrogate, which no file name can hold
        raise refuse(f"include path '{shown(inc.path)}' is not a valid file name",
                     "include-bad-path") from None
    except OSError as err:  # a name too long...
        raise refuse(f"cannot read '{shown(inc.path)}': {err.strerror or err}",
                     "missing-file") from None
    if not target.is_relative_to(state.root):
        where = "the include root" if state.explicit_root else "the folder of the loaded file"
        raise refuse(f"include path '{shown(inc.path)}' leads outside {where}",
                     "include-outside", "include only files in that folder or below it")
    return target, span


def load_library(target: Path, inc: ast.Include, span: Span, stack: tuple,
                 state: _Loading) -> tuple[ast.TermSet, ...]:
    """`stack`: ((path, identity), ...) of the files being loaded, outermost first."""
    name = shown(inc.path)
    if len(stack) > limits.MAX_INCLUDE_DEPTH:
        raise _error(f"includes nested more than {limits.MAX_INCLUDE_DEPTH} deep", span,
                     "limit-includes", None, state.sources)
    if state.files >= limits.MAX_INCLUDED_FILES:
        raise _error(f"more than {limits.MAX_INCLUDED_FILES} files included", span,
                     "limit-includes", None, state.sources)

    def seen(identity) -> bool:
        """True for a file merged already (reached again by another path: a diamond)."""
        if identity in (ident for _, ident in stack):
            chain = " -> ".join(p.name for p, _ in stack) + f" -> {target.name}"
            raise SemanticError(Diagnostic("error", f"include cycle: {chain}", span, None,
                                           "include-cycle"), state.sources)
        return identity in state.done

    try:
        info = os.stat(target)
        if seen((info.st_dev, info.st_ino)):  # known before reading it again
            return ()
    except (OSError, ValueError):
        pass  # read_bytes says what is wrong
    limit = max(0, min(limits.MAX_FILE_BYTES, state.budget))
    too_big = "" if limit == limits.MAX_FILE_BYTES else (
        f"'{name}' goes over the limit of {limits.MAX_TOTAL_BYTES} bytes for all included "
        f"files together ({state.budget} bytes were left)")
    data, identity = read_bytes(target, name, span, limit, too_big, "include-not-file",
                                state.sources)
    if seen(identity):  # replaced since the stat
        return ()
    state.files += 1
    state.budget -= len(data)
    file = str(target)
    text = normalise(decode(data, file))
    state.sources[file] = text
    lib = parse(text, file, start="library")
    others = lib.inputs + lib.outputs + lib.facts + lib.events + lib.counters + lib.blocks \
        + lib.roles + lib.expects + ((lib.machine,) if lib.machine else ())
    problems = [Diagnostic("error", "an included file may contain only 'terms' declarations",
                           d.span, "move this into the including file", "include-not-library")
                for d in others + lib.operators]
    if problems:
        raise SemanticError(problems, text)
    found = merged_termsets(lib, target, stack + ((target, identity),), state)
    state.done.add(identity)
    return found


def merged_termsets(ruleset: ast.RuleSet, path: Path, stack: tuple,
                    state: _Loading) -> tuple[ast.TermSet, ...]:
    found: tuple[ast.TermSet, ...] = ()
    for inc in ruleset.includes:
        target, span = resolve_include(inc, path, state)
        found += load_library(target, inc, span, stack, state)
    return found + ruleset.termsets


def load_unchecked(path, *, include_root=None, _for: tuple | None = None
                   ) -> tuple[ast.RuleSet, dict[str, str]]:
    """(ruleset with includes merged, file name -> normalised source text), without the
    checker. Includes must stay inside `include_root` (default: the file's folder). The
    ruleset's `source_sha256` is that of the file's bytes (its text as written), so
    `sha256sum` on the file gives the same."""
    path = Path(path)
    name = str(path)
    sources: dict[str, str] = {}
    data, identity = read_bytes(path, name)
    text = normalise(decode(data, name))
    sources[name] = text
    ruleset = parse(text, name)
    top = path.resolve()
    root = Path(include_root).resolve() if include_root is not None else top.parent
    state = _Loading(root, sources, budget=limits.MAX_TOTAL_BYTES - len(data),
                     explicit_root=include_root is not None)
    try:
        if ruleset.properties_for is not None:
            if _for is not None:  # (the naming property file's path, its span, its sources)
                raise SemanticError(Diagnostic(
                    "error", f"'{shown(_for[0])}' is itself a property file", _for[1],
                    f"name the ruleset it is for, {shown(ruleset.properties_for.path)}",
                    "properties-cycle"), _for[2])
            return properties_of(ruleset, top, state)
        termsets = merged_termsets(ruleset, top, ((top, identity),), state)
    except DslError as err:
        if err.source is None:  # positioned in some file of the load: show its line
            raise type(err)(err.diagnostics, sources) from None
        raise
    return replace(ruleset, includes=(), termsets=termsets,
                   source_sha256=hashlib.sha256(data).hexdigest()), sources


def properties_of(props: ast.RuleSet, path: Path, state: _Loading):
    """A property file (`properties for "FILE"`, then `expect` lines only): the ruleset FILE,
    loaded as the top-level file would be (its own includes, inside the same boundary), with
    the file's properties after its own."""
    others = props.includes + props.operators + props.termsets + props.inputs + \
        props.outputs + props.facts + props.events + props.counters + props.blocks + props.roles \
        + ((props.machine,) if props.machine else ())
    problems = [Diagnostic("error", "a property file may contain only 'expect' lines", d.span,
                           f"move this into {shown(props.properties_for.path)}, the ruleset the "
                           "properties are for", "properties-only") for d in others]
    if problems:
        raise SemanticError(problems, state.sources)
    target, span = resolve_include(props.properties_for, path, state)
    if target == path:
        raise SemanticError(Diagnostic("error", "a property file cannot be for itself", span,
                                       None, "properties-cycle"), state.sources)
    ruleset, sources = load_unchecked(target, include_root=state.root,
                                      _for=(props.properties_for.path, span, state.sources))
    state.sources.update(sources)
    return replace(ruleset, expects=ruleset.expects + props.expects), state.sources


def load(path, *, include_root=None, machine=None) -> ast.RuleSet:
    """Read, resolve includes (see the module's doc), check; raise a DslError on any error.
    The contract with a machine is checked too when one is known: the file's `machine`
    line, or `machine` (a profile name or a MachineProfile; see check_pass.check)."""
    ruleset, sources = load_unchecked(path, include_root=include_root)
    errors = [d for d in check(ruleset, machine=machine) if d.severity == "error"]
    if errors:
        raise SemanticError(errors, sources)
    return ruleset
