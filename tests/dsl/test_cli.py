"""`digfuzz check / fmt / explain`: exit codes, messages, no tracebacks."""

from __future__ import annotations

import subprocess
import sys

from digfuzz.cli import main
from digfuzz.rulesets import path as shipped

GOOD = """ruleset r

input x in [0, 1] { L = triangle(0, 1, 1)  S = triangle(0, 0, 1) }

output y in [0, 1] default 0 { M = triangle(0, 0.5, 1) }

block b {
  rule 1: if x is L or x is S then y is M
}
"""


def write(tmp_path, text, name="r.fz"):
    f = tmp_path / name
    f.write_text(text, encoding="utf-8")
    return f


def run_module(*args):
    return subprocess.run([sys.executable, "-m", "digfuzz", *args], capture_output=True, text=True)


def test_check_of_the_shipped_ruleset_exits_0():
    proc = run_module("check", str(shipped("arm_digging")))
    assert proc.returncode == 0, proc.stderr
    assert "error" not in proc.stderr


def test_misspelt_term_gives_position_and_did_you_mean(tmp_path, capsys):
    f = write(tmp_path, GOOD.replace("x is S", "x is SS"))
    assert main(["check", str(f)]) == 1
    err = capsys.readouterr().err
    assert f"{f}:8:24: error: 'x' has no term 'SS' (did you mean 'S'?)" in err
    assert "^^^^^^^" in err


def test_syntax_error_in_subprocess_has_no_traceback(tmp_path):
    f = write(tmp_path, "ruleset r\nblock b { rule 1: if x is then }\n")
    proc = run_module("check", str(f))
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr and f"{f}:2:27: error:" in proc.stderr


def test_usage_error_exits_2():
    assert run_module("check").returncode == 2
    assert run_module("fmt", "a.fz", "--check", "--write").returncode == 2


def test_missing_file_and_bad_encoding_exit_1(tmp_path, capsys):
    assert main(["check", str(tmp_path / "absent.fz")]) == 1
    bad = tmp_path / "bad.fz"
    bad.write_bytes(b"ruleset r\n\"\xff\"\n")
    assert main(["check", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "cannot read" in err and f"{bad}:2:2: error: the file is not valid UTF-8" in err


def test_warnings_print_but_exit_0(tmp_path, capsys):
    f = write(tmp_path, GOOD.replace("x is L or x is S", "x is L"))
    assert main(["check", str(f)]) == 0
    assert "warning: no rule for 'y' fires" in capsys.readouterr().err


def test_fmt_prints_canonical_text_and_check_mode(tmp_path, capsys):
    f = write(tmp_path, GOOD.replace("  rule", "rule     "))
    assert main(["fmt", str(f)]) == 0
    canonical = capsys.readouterr().out
    assert canonical == GOOD
    assert main(["fmt", "--check", str(f)]) == 1
    assert f.read_text(encoding="utf-8") != GOOD  # never rewritten without --write
    f.chmod(0o644)
    assert main(["fmt", "--write", str(f)]) == 0
    assert f.read_text(encoding="utf-8") == GOOD
    assert f.stat().st_mode & 0o777 == 0o644
    assert main(["fmt", "--check", str(f)]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["r.fz"]  # no temporary file left


def test_fmt_write_keeps_comments(tmp_path, capsys):
    text = GOOD.replace("block b {", "# why\nblock b {").replace("  rule", "rule     ")
    f = write(tmp_path, text)
    assert main(["fmt", "--write", str(f)]) == 0
    assert f.read_text(encoding="utf-8") == GOOD.replace("block b {", "# why\nblock b {")


def test_explain_tree_and_ast(tmp_path, capsys):
    f = write(tmp_path, GOOD)
    assert main(["explain", str(f), "--stage", "tree"]) == 0
    assert capsys.readouterr().out.startswith("start\n  header")
    assert main(["explain", str(f), "--stage", "ast"]) == 0
    assert "RuleSet(name='r'" in capsys.readouterr().out


def test_explain_compiler_stages_run_or_say_unavailable(tmp_path, capsys):
    f = write(tmp_path, GOOD)
    for stage in ("ir", "jaxpr"):
        code = main(["explain", str(f), "--stage", stage])
        out = capsys.readouterr()
        assert (code == 0 and out.out.strip()) or (code == 1 and "not available yet" in out.err)


def test_fmt_of_a_broken_file_exits_1_with_the_diagnostic(tmp_path, capsys):
    f = write(tmp_path, "ruleset r\ninput x uses lv\n")
    assert main(["fmt", str(f)]) == 1
    assert f"{f}:2:9: error: a variable needs its universe" in capsys.readouterr().err
