"""`digfuzz import` and `digfuzz export`: exit 0 ok, 1 bad input (positioned), 2 usage."""

from __future__ import annotations

import pytest

from digfuzz.cli import main
from digfuzz.rulesets import path as ruleset_path
from tests.interchange.test_formats import FIS, FLL


def run(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as e:  # argparse's usage errors
        code = e.code
    out = capsys.readouterr()
    return code, out.out, out.err


def test_import_writes_checked_text(tmp_path, capsys):
    src = tmp_path / "dimmer.fll"
    src.write_text(FLL)
    out = tmp_path / "dimmer.fz"
    code, _, err = run(["import", str(src), "--nan-default", "0.25", "-o", str(out)], capsys)
    assert code == 0 and "wrote" in err
    assert run(["check", str(out)], capsys)[0] == 0


def test_import_keeps_a_nan_default_without_the_option(tmp_path, capsys):
    src = tmp_path / "dimmer.fll"
    src.write_text(FLL)
    out = tmp_path / "dimmer.fz"
    code, _, _ = run(["import", str(src), "-o", str(out)], capsys)
    assert code == 0 and "default nan" in out.read_text()
    assert run(["check", str(out)], capsys)[0] == 0


def test_the_format_comes_from_from_or_the_extension(tmp_path, capsys):
    src = tmp_path / "system.txt"
    src.write_text(FIS)
    code, _, err = run(["import", str(src)], capsys)
    assert code == 1 and "--from" in err
    code, out, _ = run(["import", str(src), "--from", "fis"], capsys)
    assert code == 0 and out.startswith("ruleset t\n")


@pytest.mark.parametrize("argv", [["import", "x.fll", "--from", "xml"],
                                  ["import", "x.fll", "--nan-default", "nan"],
                                  ["export", "x.fz"]])
def test_usage_errors_exit_2(argv, capsys):
    assert run(argv, capsys)[0] == 2


def test_export_refuses_by_name_and_strips_on_request(tmp_path, capsys):
    arm = str(ruleset_path("arm_digging"))
    code, out, err = run(["export", arm, "--to", "fll"], capsys)
    assert code == 1 and out == "" and "FLL has no counter 'tries'" in err
    code, out, _ = run(["export", arm, "--to", "fll", "--strip-runtime"], capsys)
    assert code == 0 and out.startswith("Engine: arm_digging\n")
    code, out, err = run(["export", arm, "--to", "fis", "--strip-runtime"], capsys)
    assert code == 0 and out.startswith("[System]\nName='arm_digging'\n")
    assert "MF8='not_L_not_LT':'trapmf'" in out  # rules 14, 17 and 18's `not obstacle`
    assert ":26:1: warning: FIS: input 'p3' gets the term 'not_L_not_LT' = trapezoid(0, 0, " \
           "0.5, 0.6666666666666666)" in err and "(rules 14, 17, 18)" in err
