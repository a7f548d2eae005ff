"""Every code example in README.md and docs/*.md runs here. The examples are read from the
Markdown at test time: the docs are their single source, none is copied into this file.

Conventions (README.md, "Examples in the docs", says the same for writers):

- An example is a fenced block (```). Its info string says what it is: `python` (run),
  `sh` (shell commands, one a line), `fz` (rule text) or `text` (not run: shown output,
  listings). An untagged fence is sniffed: only digfuzz/make command lines is `sh`, a first
  line starting with a rule-language keyword is `fz`; anything else fails here (tag it).
  Indented blocks are never examples (diagrams, formulas).
- Shown output: a ```text block right after an example (blank lines between at most) is
  what that example prints, compared with what it prints here. Numbers in it compare within
  a tolerance (`number_tolerance`), the rest of the text exactly (trailing blanks aside).
  Nowhere else: a `# ...` comment is a comment, never a checked value.
- python: the blocks of one file run in order in one namespace, as a reader pastes them
  into one session, in a scratch folder where `src` is the repository's (so relative paths
  to the shipped rulesets work and whatever an example writes stays out of the tree).
- sh: every line is a command, `# ...` comments dropped. `digfuzz ...`, `.venv/bin/digfuzz
  ...` and `python -m digfuzz[.sim] ...` are digfuzz commands. The cheap subcommands
  (`CHEAP`) run in-process through `digfuzz.cli.main` and must exit 0; the expensive ones
  are in `SKIPPED` with the reason, and are only parsed by the CLI's argument parser (a
  renamed option still fails); a synopsis (an upper-case placeholder like FILE, `a|b`
  alternatives, `[optional]` parts) is parsed the same way, once per alternative. A command
  in neither list fails: classify it. A shell block with shown output holds one command.
- fz: a block that starts with its `ruleset NAME` header is a complete file and must load
  without errors (warnings are fine). Any other block is a fragment: it is parsed, syntax
  only, after a `ruleset doc_fragment` header line, since it may name terms and variables
  it does not declare.
"""

from __future__ import annotations

import contextlib
import io
import re
import shlex
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md")])

# The cheap digfuzz subcommands, run for real (each well under a second or two).
CHEAP = {("check",), ("fmt",), ("explain",), ("compile",), ("sim", "list")}

# What is not run, and why. Keys are prefixes of the command (digfuzz: its subcommands).
SKIPPED = {
    ("run",): "runs a closed-loop scenario in the simulator (tens of seconds to minutes)",
    ("campaign",): "runs scenarios x seeds in the simulator (minutes)",
    ("demo",): "runs the paper's scenarios in closed loop (minutes)",
    ("sim", "run-all"): "runs every scenario with the scripted path follower (minutes)",
    ("make", "demo"): "`digfuzz demo` in a fresh .venv (minutes)",
    ("make", "test"): "the whole test suite, this module included",
    ("test",): "searches and sweeps every property of a file (seconds to a minute)",
}

FZ_KEYWORDS = ("ruleset", "include", "operators", "terms", "input", "output", "fact",
               "event", "counter", "block", "rule", "machine", "role", "expect")
FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})\s*([\w+-]*)")
NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?(?![\w.])")
PLACEHOLDER = re.compile(r"^[A-Z][A-Z_]*(\.\.\.)?$")


@dataclass(frozen=True)
class Example:
    doc: str  # path relative to the repository root
    line: int  # 1-based line of the opening fence
    kind: str  # "python", "sh" or "fz"
    text: str
    output: str | None  # the ```text block right after it, if any

    @property
    def id(self) -> str:
        return f"{self.doc}:{self.line}"


def _fences(path: Path):
    """(1-based line of the opening fence, info string, body, 0-based index of the line after
    the closing fence)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, info, start = m.group(1), m.group(2).lower(), i
        i += 1
        body = []
        while i < len(lines) and not lines[i].lstrip().startswith(fence):
            body.append(lines[i])
            i += 1
        yield start + 1, info, "\n".join(body) + "\n", i + 1
        i += 1


def _sniff(body: str) -> str | None:
    code = [ln.strip() for ln in body.splitlines() if ln.strip() and not ln.strip().startswith("#")]
    if not code:
        return None
    if all(re.match(r"(\S*/)?(digfuzz|python3?|make)\s", ln + " ") for ln in code):
        return "sh"
    if code[0].split()[0] in FZ_KEYWORDS:
        return "fz"
    return None


def examples() -> tuple[list[Example], list[str]]:
    """Every example of every doc, with its shown output; and the blocks that are none."""
    found, unplaced = [], []
    for path in DOCS:
        lines = path.read_text(encoding="utf-8").splitlines()
        blocks = list(_fences(path))
        used_as_output = set()
        for k, (line, info, body, after) in enumerate(blocks):
            if line in used_as_output:
                continue
            kind = info or _sniff(body)
            if kind == "text":
                continue
            if kind not in ("python", "sh", "fz"):
                unplaced.append(f"{path.relative_to(ROOT)}:{line} (info {info!r})")
                continue
            output = None
            if k + 1 < len(blocks):
                nline, ninfo, nbody, _ = blocks[k + 1]
                between = lines[after:nline - 1]
                if ninfo == "text" and all(not s.strip() for s in between):
                    output = nbody
                    used_as_output.add(nline)
            found.append(Example(str(path.relative_to(ROOT)), line, kind, body, output))
    return found, unplaced


EXAMPLES, UNPLACED = examples()


def of_kind(kind):
    return [pytest.param(e, id=e.id) for e in EXAMPLES if e.kind == kind]


# --- shown output ---------------------------------------------------------------------


def number_tolerance(namespace: dict) -> float:
    """How far a printed number may be from the one a doc shows.

    The float32 kernel is within 16 eps w / min(1, alpha) + one float32 step of the exact
    value (docs/semantics.md §5.3; eps = 2^-23, w the output's universe width), about
    2e-6 w for a rule firing at 1. Docs print four decimals or so; we allow 1e-3 of the
    widest output universe among the kernels the example made (1e-3 when it made none): far
    above rounding and the float type, far below what a changed rule or ruleset moves.
    """
    from digfuzz.compiler.kernel import Kernel

    widths = [float(hi - lo) for k in namespace.values() if isinstance(k, Kernel)
              for lo, hi in zip(k.params.out_lo, k.params.out_hi)]
    return 1e-3 * max(widths, default=1.0)


def assert_shows(shown: str, printed: str, tol: float, where: str) -> None:
    def norm(text):
        return "\n".join(ln.rstrip() for ln in text.strip("\n").splitlines())

    shown, printed = norm(shown), norm(printed)
    same_words = NUMBER.sub("#", shown) == NUMBER.sub("#", printed)
    close = same_words and all(
        abs(float(a) - float(b)) <= tol
        for a, b in zip(NUMBER.findall(shown), NUMBER.findall(printed)))
    assert close, (f"{where} shows (numbers within {tol:g}):\n{shown}\n"
                   f"but prints:\n{printed}")


# --- python ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    """A folder to run examples in: `src` is the repository's, anything written stays here."""
    folder = tmp_path_factory.mktemp("doc_examples")
    (folder / "src").symlink_to(ROOT / "src", target_is_directory=True)
    return folder


PY_DOCS = sorted({e.doc for e in EXAMPLES if e.kind == "python"})


@pytest.mark.parametrize("doc", PY_DOCS)
def test_python_examples(doc, scratch, monkeypatch):
    monkeypatch.chdir(scratch)
    namespace: dict = {"__name__": "__doc_example__"}
    for e in (e for e in EXAMPLES if e.doc == doc and e.kind == "python"):
        buffer = io.StringIO()
        with contextlib.redirect_stdout(buffer):
            # compiled as the doc's own lines, so a traceback shows the doc's line
            code = compile("\n" * e.line + e.text, f"<{e.doc}>", "exec")
            exec(code, namespace)  # noqa: S102 - the docs' own code
        if e.output is not None:
            assert_shows(e.output, buffer.getvalue(), number_tolerance(namespace), e.id)


# --- sh -------------------------------------------------------------------------------


def commands(e: Example) -> list[list[str]]:
    return [words for ln in e.text.splitlines() if (words := shlex.split(ln, comments=True))]


def digfuzz_argv(words: list[str]) -> list[str] | None:
    """The digfuzz arguments of a command line, or None when it is not a digfuzz command."""
    prog = words[0].rsplit("/", 1)[-1]
    if prog == "digfuzz":
        return words[1:]
    if prog.startswith("python") and words[1:2] == ["-m"] and len(words) > 2:
        if words[2] == "digfuzz":
            return words[3:]
        if words[2] == "digfuzz.sim":
            return ["sim", *words[3:]]
    return None


def _matches(argv: list[str], table) -> tuple | None:
    positional = [w for w in argv if not w.startswith("-")]
    return next((key for key in table if tuple(positional[:len(key)]) == key), None)


def is_synopsis(words: list[str]) -> bool:
    return any(PLACEHOLDER.match(w) or "|" in w or w.startswith("[") for w in words[1:])


def synopsis_variants(argv: list[str]) -> list[list[str]]:
    """Concrete argument lists for a synopsis: placeholders filled in, `[x]` kept as x, one
    list per alternative of each `a|b|c` (the alternatives of one word, in turn)."""
    base = [w.strip("[]") for w in argv]
    base = ["doc_example.fz" if PLACEHOLDER.match(w) else w for w in base if w]
    variants = [[w.split("|")[0] for w in base]]
    for i, w in enumerate(base):
        for alt in w.split("|")[1:]:
            variants.append([*variants[0][:i], alt, *variants[0][i + 1:]])
    return variants


def assert_parses(argv: list[str], where: str) -> None:
    """The CLI's argument parser accepts argv (nothing is run)."""
    from digfuzz.cli import build_parser

    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            build_parser().parse_args(argv)
    except SystemExit as exc:
        raise AssertionError(f"{where}: digfuzz {shlex.join(argv)}: {err.getvalue()}") from exc


def sh_params():
    params = []
    for e in (e for e in EXAMPLES if e.kind == "sh"):
        cmds = commands(e)
        for n, words in enumerate(cmds):
            output = e.output if n == len(cmds) - 1 else None
            params.append(pytest.param(e, words, output, len(cmds),
                                       id=f"{e.id}:{shlex.join(words)}"))
    return params


@pytest.mark.parametrize("example, words, output, n_commands", sh_params())
def test_shell_command(example, words, output, n_commands, scratch, monkeypatch, capsys):
    where = f"{example.id}: {shlex.join(words)}"
    if output is not None:
        assert n_commands == 1, f"{example.id}: a block with shown output holds one command"
    argv = digfuzz_argv(words)
    if argv is None:  # not digfuzz: only the make targets the skip list names
        key = next((k for k in SKIPPED if tuple(words[:len(k)]) == k), None)
        assert key, f"{where}: not a digfuzz command; add it to SKIPPED with the reason"
        makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
        assert re.search(rf"^{re.escape(words[1])}:", makefile, re.M), f"{where}: no such target"
        pytest.skip(f"not run: {SKIPPED[key]}")
    if is_synopsis(words):
        assert output is None, f"{where}: a synopsis cannot show output"
        for variant in synopsis_variants(argv):
            assert_parses(variant, where)
        pytest.skip("a synopsis (placeholders or alternatives): checked by the CLI's parser, "
                    "not run")
    if key := _matches(argv, SKIPPED):
        assert output is None, f"{where}: shows output but is not run"
        assert_parses(argv, where)
        pytest.skip(f"not run: {SKIPPED[key]}; checked by the CLI's parser")
    assert _matches(argv, CHEAP), f"{where}: classify it in CHEAP or SKIPPED (with the reason)"

    from digfuzz.cli import main

    monkeypatch.chdir(scratch)
    capsys.readouterr()
    code = main(argv)
    printed = capsys.readouterr()
    assert code == 0, f"{where}: exit {code}\n{printed.out}{printed.err}"
    if output is not None:
        assert_shows(output, printed.out + printed.err, number_tolerance({}), where)


# --- fz -------------------------------------------------------------------------------


@pytest.mark.parametrize("example", of_kind("fz"))
def test_fz_example(example):
    from digfuzz.dsl import parse, parse_checked

    first = next(ln for ln in example.text.splitlines() if ln.strip())
    if first.split()[0] == "ruleset":
        parse_checked(example.text, example.id)  # syntax and checker: an error raises
    else:
        parse(f"ruleset doc_fragment\n{example.text}", example.id)  # syntax only


def test_every_block_is_placed():
    """Each fenced block is an example or text: an untagged one that is neither is a mistake."""
    assert not UNPLACED, f"tag these blocks python, sh, fz or text: {', '.join(UNPLACED)}"


def test_every_doc_is_read():
    """The extraction finds the examples at all (a changed fence syntax would hide them)."""
    kinds = {(e.doc, e.kind) for e in EXAMPLES}
    assert ("README.md", "python") in kinds
    assert ("README.md", "sh") in kinds
    assert ("docs/language.md", "fz") in kinds
    assert any(e.output for e in EXAMPLES if e.doc == "README.md" and e.kind == "python")


def test_shown_numbers_are_compared():
    assert_shows("Δz = -0.1665\n", "Δz = -0.16653448\n", 2e-3, "here")
    with pytest.raises(AssertionError, match="shows"):
        assert_shows("Δz = -0.64\n", "Δz = -0.1665\n", 2e-3, "here")
    with pytest.raises(AssertionError, match="shows"):
        assert_shows("Δx = -0.1665\n", "Δz = -0.1665\n", 2e-3, "here")
