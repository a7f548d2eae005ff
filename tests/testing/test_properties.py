"""`digfuzz test`: properties in the language, both methods, the paper's properties of
arm_digging (and a broken copy that fails), the pytest plugin. Budgets are small here;
`-m slow` runs the shipped property file at `digfuzz test`'s defaults."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from digfuzz.cli import main
from digfuzz.dsl import format_ruleset, format_source, load, parse
from digfuzz.rulesets import names, path as shipped, properties
from digfuzz.testing import run_file, run_ruleset
from digfuzz.testing.probe import Probe

ROOT = Path(__file__).resolve().parents[2]
PROPS = properties("arm_digging")
SMALL = {"examples": 60, "points": 60_000}

ALL_FORMS = """ruleset r
input x in [0, 1] { S = triangle(0, 0, 1)  L = triangle(0, 1, 1) }
output y in [-1, 1] default 0 { N = triangle(-1, -1, 0)  P = triangle(0, 1, 1) }
event stop above 0.5
counter c counts rule 1 above 0.5

block b {
  rule 1: if x is L then y is P and stop
  rule 2: if x is S and c < 3 then y is N
}

expect up: when x is very L then y > 0
expect y in [-1, 1]
expect y increasing in x where c < 3
expect |dy/dx| <= 4
expect no stop while x is very S
expect after 2 c within 5 ticks: stop
"""


def test_every_form_parses_formats_and_round_trips():
    rs = parse(ALL_FORMS)
    assert [e.kind for e in rs.expects] == ["bound", "range", "monotone", "slope", "never",
                                             "after"]
    text = format_ruleset(rs)
    assert parse(text) == rs and format_ruleset(parse(text)) == text
    assert "expect |dy/dx| <= 4" in text and "expect after 2 c within 5 ticks: stop" in text
    assert format_source(ALL_FORMS) == text  # canonical already


def test_small_ruleset_passes_both_methods():
    rs = parse(ALL_FORMS)
    from digfuzz.dsl import check

    assert [d for d in check(rs) if d.severity == "error"] == []
    result = run_ruleset(rs, examples=20, points=5000)
    failed = [(p.name, p.search.counterexample, p.sweep.worst) for p in result.properties
              if not p.passed]
    assert failed == []


@pytest.fixture(scope="module")
def probe():
    """One probe of the shipped property file for every test here (compiling costs)."""
    return Probe(load(PROPS))


def test_the_probe_changes_no_output(probe):
    rs = load(shipped("arm_digging"))
    import digfuzz

    kernel = digfuzz.compile(rs)
    x = np.random.default_rng(1).uniform(0, 1, (256, len(kernel.input_names)))
    _, y = kernel.step(kernel.init_state(256), x)
    _, yp = probe.step(x, probe.state(256))
    assert np.array_equal(np.asarray(y, np.float64), yp[:, : len(kernel.output_names)])


def test_property_file_is_not_a_shipped_ruleset():
    assert "arm_digging.properties" not in names()
    rs = load(PROPS)
    assert rs.name == "arm_digging" and len(rs.expects) >= 8


@pytest.mark.parametrize("pattern", ["dig_out", "give_up", "follow_path"])
def test_paper_properties_pass(pattern, probe):
    result = run_ruleset(probe.ruleset, str(PROPS), pattern=pattern, probe=probe, **SMALL)
    (prop,) = result.properties
    assert prop.passed, (prop.search.counterexample, prop.sweep.worst)
    assert prop.sweep.points > 10_000 and prop.search.applicable > 0


@pytest.mark.slow
def test_every_paper_property_passes_at_the_defaults():
    result = run_file(PROPS)
    assert [p.name for p in result.properties if not p.passed] == []


def broken_copy(tmp_path: Path) -> Path:
    """arm_digging with rule 4's sign flipped (dig down -> lift), and its property file."""
    text = shipped("arm_digging").read_text(encoding="utf-8")
    flipped = text.replace("then Δz is NM", "then Δz is PM")
    assert flipped != text
    (tmp_path / "broken.fz").write_text(flipped, encoding="utf-8")
    props = PROPS.read_text(encoding="utf-8").replace('"arm_digging.fz"', '"broken.fz"')
    (tmp_path / "broken.properties.fz").write_text(props, encoding="utf-8")
    return tmp_path / "broken.properties.fz"


def test_broken_copy_fails_with_a_minimal_counterexample(tmp_path, capsys):
    path = broken_copy(tmp_path)
    code = main(["test", str(path), "-k", "dig_out", "--examples", "60", "--points", "60000"])
    out = capsys.readouterr().out
    assert code == 1
    assert "FAIL" in out and "minimal counterexample" in out and "swept p3" in out
    assert "row = {'p2': " in out and "reproduce: pytest" in out
    assert "sweep: " in out and "applicable grid points fail" in out
    # the output there is the lift the flipped rule makes: at or above the bound
    value = float(out.split("the claim's output there: ")[1].split()[0])
    assert value >= -0.1


def test_cli_passes_and_writes_json(capsys):
    code = main(["test", str(PROPS), "-k", "give_up", "--examples", "30", "--points",
                 "30000", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["passed"]
    (prop,) = data["files"][0]["properties"]
    assert prop["name"] == "give_up" and prop["sweep"]["violations"] == 0
    assert prop["search"]["counterexample"] is None


def test_cli_json_of_a_file_that_does_not_check_lists_its_errors(tmp_path, capsys):
    """--json keeps stdout JSON when a file cannot be tested: the results of the files
    before it and the diagnostics, with their positions; stderr shows them as text too."""
    bad = tmp_path / "bad.fz"
    claim = "expect empty: y in [0.6, 0.4]"
    bad.write_text(ALL_FORMS + claim + "\n", encoding="utf-8")
    code = main(["test", str(PROPS), str(bad), "-k", "give_up", "--examples", "5", "--points",
                 "1000", "--json"])
    out, err = capsys.readouterr()
    data = json.loads(out)
    assert code == 1 and not data["passed"]
    assert [f["path"] for f in data["files"]] == [str(PROPS)]  # the file before it was tested
    (d,) = data["errors"]
    line, column = ALL_FORMS.count("\n") + 1, claim.index("[") + 1
    assert (d["code"], d["file"], d["line"], d["column"]) == ("empty-range", str(bad), line, column)
    assert d["hint"] == "write the lower end first"
    assert f"{bad}:{line}:{column}: error: range [0.6, 0.4]" in err


def _pytest(*args, cwd=ROOT):
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", *args],
                          cwd=cwd, capture_output=True, text=True, env=env, timeout=300)


def test_pytest_collects_properties_only_where_asked(tmp_path):
    # named on the command line: one item per property
    done = _pytest("--collect-only", "-q", str(PROPS.parent))
    assert done.returncode == 0, done.stdout + done.stderr
    assert "arm_digging.properties.fz::dig_out" in done.stdout
    # elsewhere: a .fz below a folder pytest walks without being told is left alone
    (tmp_path / "r.fz").write_text(ALL_FORMS, encoding="utf-8")
    (tmp_path / "test_nothing.py").write_text("def test_ok():\n    pass\n", encoding="utf-8")
    (tmp_path / "pytest.ini").write_text("[pytest]\ntestpaths = .\n", encoding="utf-8")
    done = _pytest("--collect-only", "-q", cwd=tmp_path)
    assert "r.fz" not in done.stdout and "test_ok" in done.stdout


@pytest.mark.slow
def test_pytest_runs_a_failing_property(tmp_path):
    path = broken_copy(tmp_path)
    done = _pytest(f"{path}::dig_out", "--digfuzz-examples", "40", "--digfuzz-points", "30000",
                   cwd=tmp_path)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "minimal counterexample" in done.stdout


def test_plugin_import_loads_neither_jax_nor_lark():
    code = ("import sys, digfuzz.testing.pytest_plugin\n"
            "assert not {'jax', 'lark', 'digfuzz.compiler'} & set(sys.modules), sys.modules\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_a_ruleset_with_a_sibling_property_file_is_tested_with_it(tmp_path):
    from digfuzz import rulesets
    from digfuzz.cli.test_cmds import with_property_file

    shipped = rulesets.path("arm_digging")
    assert with_property_file(str(shipped)) == str(rulesets.properties("arm_digging"))
    lone = tmp_path / "lone.fz"
    lone.write_text("ruleset lone\n", encoding="utf-8")
    assert with_property_file(str(lone)) == str(lone)  # no sibling: the file itself
    props = str(rulesets.properties("arm_digging"))
    assert with_property_file(props) == props
