"""CLI edges: --version, unknown scenarios are usage errors, `check -q` is silent, no pybullet
banner from commands that do not simulate, and a console that cannot encode a Greek name."""

from __future__ import annotations

import os
import subprocess
import sys
from importlib.metadata import version

import pytest

import digfuzz
from digfuzz.rulesets import path as shipped

ARM = str(shipped("arm_digging"))
BANNER = "pybullet build time"
SCENARIOS = ("S-a", "S-b", "S-c", "S-d", "T-1", "T-2", "T-3", "T-4", "T-5")

GOOD = """ruleset r

input x in [0, 1] { L = triangle(0, 1, 1)  S = triangle(0, 0, 1) }

output y in [0, 1] default 0 { M = triangle(0, 0.5, 1) }

block b {
  rule 1: if x is L or x is S then y is M
}
"""
GREEK_ERROR = GOOD.replace("x is S", "x is SS").replace("x ", "\u03b1 ")


def run(*args, module="digfuzz", encoding=None, cwd=None):
    env = dict(os.environ)
    if encoding:
        env["PYTHONIOENCODING"] = encoding
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True,
                          env=env, cwd=cwd, encoding=encoding or "utf-8", errors="replace")


def write(tmp_path, text, name="r.fz"):
    f = tmp_path / name
    f.write_text(text, encoding="utf-8")
    return f


def no_crash(proc):
    out = proc.stdout + proc.stderr
    assert "Traceback" not in out and "internal error" not in out, out


def test_version_is_the_package_version():
    proc = run("--version")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"digfuzz {version('digfuzz')}\n"
    assert digfuzz.__version__ == version("digfuzz")


@pytest.mark.parametrize("args", [
    ("run", "nope"),
    ("campaign", "--scenarios", "S-a", "nope", "--seeds", "1"),
    ("demo", "--scenarios", "nope"),
])
def test_unknown_scenario_is_a_usage_error_listing_the_scenarios(args, tmp_path):
    proc = run(*args, cwd=tmp_path)
    assert proc.returncode == 2
    no_crash(proc)
    assert "unknown scenario 'nope';" in proc.stderr
    assert "known scenarios: " + ", ".join(SCENARIOS) in proc.stderr
    assert BANNER not in proc.stdout + proc.stderr
    assert not any(tmp_path.iterdir())  # nothing ran


def test_unknown_scenario_suggests_the_close_one():
    proc = run("run", "s-b")
    assert proc.returncode == 2
    assert "unknown scenario 's-b' (did you mean 'S-b'?)" in proc.stderr


def test_sim_run_all_with_an_unknown_scenario_is_a_usage_error(tmp_path):
    proc = run("run-all", "--out", str(tmp_path), "--only", "T-9", module="digfuzz.sim")
    assert proc.returncode == 2
    no_crash(proc)
    assert "known scenarios: " + ", ".join(SCENARIOS) in proc.stderr


def test_sim_list_prints_no_banner():
    proc = run("sim", "list")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("S-a ") and BANNER not in proc.stdout + proc.stderr


@pytest.mark.parametrize("flag", ["-q", "--quiet"])
def test_check_quiet_prints_nothing_the_exit_code_says_it(flag, tmp_path):
    good = run("check", flag, str(write(tmp_path, GOOD)))
    assert (good.returncode, good.stdout, good.stderr) == (0, "", "")
    bad = run("check", flag, str(write(tmp_path, GOOD.replace("x is S", "x is SS"), "bad.fz")))
    assert (bad.returncode, bad.stdout, bad.stderr) == (1, "", "")
    absent = run("check", flag, str(tmp_path / "absent.fz"), ARM)
    assert (absent.returncode, absent.stdout, absent.stderr) == (1, "", "")


def test_check_without_quiet_still_reports(tmp_path):
    bad = run("check", str(write(tmp_path, GOOD.replace("x is S", "x is SS"))))
    assert bad.returncode == 1
    assert "has no term 'SS'" in bad.stderr and "1 error(s)" in bad.stdout


@pytest.mark.parametrize("args", [
    ("check", ARM),
    ("fmt", "--check", ARM),
    ("explain", ARM, "--stage", "ir"),
    ("compile", ARM, "-o", "{tmp}/arm.py"),
    ("--help",),
])
def test_commands_that_do_not_simulate_print_no_banner(args, tmp_path):
    proc = run(*(a.format(tmp=tmp_path) for a in args))
    assert proc.returncode == 0, proc.stderr
    assert BANNER not in proc.stdout + proc.stderr


IN_PROCESS = """
import sys
from digfuzz.cli import main

arm, tmp = sys.argv[1:]
for argv in (["check", arm], ["fmt", "--check", arm], ["explain", arm, "--stage", "ir"],
             ["explain", arm, "--stage", "jaxpr"], ["compile", arm, "-o", tmp + "/arm.py"],
             ["--version"], ["--help"]):
    try:
        code = main(argv)
    except SystemExit as exit:
        code = exit.code
    assert code == 0, (argv, code)
print("pybullet" in sys.modules, "digfuzz.sim.env" in sys.modules, file=sys.stderr)
"""


def test_commands_that_do_not_simulate_never_import_pybullet(tmp_path):
    proc = subprocess.run([sys.executable, "-c", IN_PROCESS, ARM, str(tmp_path)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines()[-1] == "False False", proc.stderr


def test_explain_on_a_cp1252_console_escapes_what_it_cannot_encode():
    proc = run("explain", ARM, "--stage", "ir", encoding="cp1252")
    assert proc.returncode == 0, proc.stderr
    no_crash(proc)
    assert "\\u03b8" in proc.stdout  # θ2, θ3... written as escapes


def test_check_on_a_cp1252_console_reports_an_error_at_a_greek_name(tmp_path):
    f = write(tmp_path, GREEK_ERROR)
    proc = run("check", str(f), encoding="cp1252")
    assert proc.returncode == 1
    no_crash(proc)
    assert "'\\u03b1' has no term 'SS'" in proc.stderr
    assert f"{f}: 1 error(s)" in proc.stdout
    quiet = run("check", "-q", str(f), encoding="cp1252")
    assert (quiet.returncode, quiet.stdout, quiet.stderr) == (1, "", "")
    ok = run("explain", str(write(tmp_path, GOOD.replace("x ", "\u03b1 "), "ok.fz")),
             "--stage", "tree", encoding="cp1252")
    assert ok.returncode == 0 and "\\u03b1" in ok.stdout
    no_crash(ok)


@pytest.mark.parametrize("args, flag, message", [
    (("run", "S-a", "--seed", "-1"), "--seed", "a seed is an integer >= 0, got -1"),
    (("demo", "--seed", "-2"), "--seed", "a seed is an integer >= 0, got -2"),
    (("test", ARM, "--seed", "-1"), "--seed", "a seed is an integer >= 0, got -1"),
    (("test", ARM, "--examples", "0"), "--examples", "must be at least 1, got 0"),
    (("test", ARM, "--points", "-4"), "--points", "must be at least 1, got -4"),
    (("campaign", "--scenarios", "S-a", "--first-seed", "-5"), "--first-seed",
     "a seed is an integer >= 0, got -5"),
    (("sim", "run-all", "--out", "{tmp}", "--seed", "-1"), "--seed", "a seed is an integer >= 0"),
    (("sim", "run-all", "--out", "{tmp}", "--jitter-seed", "x"), "--jitter-seed",
     "expected a seed (an integer >= 0), got 'x'"),
])
def test_a_bad_seed_or_count_is_a_usage_error_naming_its_flag(args, flag, message, tmp_path,
                                                              capsys):
    from digfuzz.cli import main

    with pytest.raises(SystemExit) as exc:  # argparse's usage error, before anything runs
        main([a.format(tmp=tmp_path) for a in args])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {flag}: {message}" in err and "internal error" not in err
    assert not any(tmp_path.iterdir())


def test_a_bad_campaign_spec_is_an_error_without_the_banner(tmp_path):
    spec = write(tmp_path, '[experiment]\nname = "x"\nseeds = 2\nfoo = 1\n', "e.toml")
    proc = run("campaign", str(spec), cwd=tmp_path)
    assert proc.returncode == 1
    no_crash(proc)
    assert "e.toml: [experiment] unknown key 'foo'" in proc.stderr
    assert BANNER not in proc.stdout + proc.stderr


@pytest.mark.parametrize(("make", "args", "message"), [
    (lambda d: (d / "afile").write_text(""), ("plot", ARM, "--out", "afile"),
     "'afile' is a file, where a folder is needed"),
    (lambda d: (d / "afile").write_text(""), ("plot", ARM, "--out", "afile/sub"),
     "'afile/sub' goes through a file as if it were a folder"),
    (lambda d: None, ("compile", ARM, "-o", "no/such/dir/x.py"),
     "'no/such/dir/x.py': its folder 'no/such/dir' does not exist"),
    (lambda d: (d / "sub").mkdir(), ("compile", ARM, "-o", "sub"),
     "'sub' is a folder, where a file is needed"),
])
def test_a_path_that_cannot_be_written_is_named_with_what_is_wrong_not_an_errno(
        make, args, message, tmp_path):
    make(tmp_path)
    r = run(*args, cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    assert r.stderr.strip().splitlines()[-1] == f"digfuzz: error: {message}"
    assert "Errno" not in r.stderr and "Traceback" not in r.stderr
