"""`digfuzz plot FILE.fz`: a membership PNG per input and output and a control surface per
output, on a two-input ruleset; the surface's numbers are the kernel's; bad arguments exit
1 (names the file lacks) or 2 (usage), never with a traceback."""

from __future__ import annotations

import numpy as np
import pytest

import digfuzz
from digfuzz.cli import main as digfuzz_main
from digfuzz.compiler.reference import evaluate
from digfuzz.experiments.report.ruleset_figures import (
    SurfaceSpec,
    default_surfaces,
    surface_values,
)

TINY = """ruleset tiny "two inputs, one output"

terms lmh = uniform L M H

input a "first" in [0, 1] from [0, 10] MPa uses lmh
input b "second" in [0, 1] uses lmh
input c "third, read by no rule" in [0, 1] uses lmh
output y "result" in [-1, 1] default 0 {
  N = triangle(-1, -1, 0)
  Z = triangle(-1, 0, 1)
  P = triangle(0, 1, 1)
}

block main {
  rule 1: if a is H and b is L then y is P
  rule 2: if a is L then y is N
  rule 3: if b is H then y is Z
}
"""


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.fz"
    path.write_text(TINY, encoding="utf-8")
    return path


def test_plot_writes_every_variable_and_a_surface(tiny, tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "plots"
    assert digfuzz_main(["plot", str(tiny), "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["mf_a.png", "mf_b.png", "mf_c.png", "mf_y.png", "surface_y_a_b.png"]
    for p in out.iterdir():
        with Image.open(p) as image:
            image.verify()
            assert image.format == "PNG"
    assert "wrote 4 membership plots and 1 control surface to" in capsys.readouterr().out


def test_plot_of_a_one_input_ruleset_says_why_it_has_no_surface(tmp_path, capsys):
    one = tmp_path / "one.fz"
    one.write_text(TINY.replace("and b is L ", "").replace("if b is H", "if a is M")
                   .replace('input b "second" in [0, 1] uses lmh\n', "")
                   .replace('input c "third, read by no rule" in [0, 1] uses lmh\n', ""),
                   encoding="utf-8")
    assert digfuzz_main(["plot", str(one), "--out", str(tmp_path / "plots")]) == 0
    assert capsys.readouterr().out.strip().endswith(
        "and 0 control surfaces to " + str(tmp_path / "plots")
        + " (a control surface needs two inputs; tiny has 1)")


def test_surface_is_the_kernel_and_the_reference(tiny):
    ruleset = digfuzz.load(tiny)
    kernel = digfuzz.compile(ruleset)
    (spec,) = default_surfaces(ruleset, kernel, at=(("c", 0.25),))
    assert (spec.output, spec.x, spec.y) == ("y", "a", "b")  # c is read by no rule
    xs, ys, z = surface_values(kernel, ruleset, spec)
    for i, j in ((0, 0), (5, 30), (40, 40), (10, 38)):
        row = {"a": xs[j], "b": ys[i], "c": 0.25}
        assert z[i, j] == pytest.approx(evaluate(ruleset, row)[1]["y"], abs=1e-4)  # float32 kernel
    assert spec.held(ruleset) == (("c", 0.25),)
    assert SurfaceSpec("y", "b", "c", hold=1.0).held(ruleset) == (("a", 1.0),)
    assert np.ptp(z) > 1.0  # from N to P across the plane


@pytest.mark.parametrize("argv, code, message", [
    (["--surface", "y:a,d"], 1, "unknown input(s) in --surface 'd'; known: a, b, c"),
    (["--surface", "q:a,b"], 1, "unknown output in --surface 'q'; known: y"),
    (["--surface", "y:a,a"], 1, "names one input twice"),
    (["--at", "d=0.5"], 1, "unknown input(s) in --at 'd'"),
    (["--at", "a"], 2, "expected NAME=VALUE"),
    (["--surface", "y:a"], 2, "expected OUTPUT:INPUT,INPUT"),
    (["--hold", "1.5"], 2, "expected a fraction from 0 to 1"),
])
def test_bad_arguments(tiny, tmp_path, capsys, argv, code, message):
    with pytest.raises(SystemExit) if code == 2 else _nothing() as raised:
        result = digfuzz_main(["plot", str(tiny), "--out", str(tmp_path / "p"), *argv])
    assert (raised.value.code if code == 2 else result) == code
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "p").exists()


def test_a_ruleset_with_errors_exits_1_with_its_diagnostics(tmp_path, capsys):
    bad = tmp_path / "bad.fz"
    bad.write_text(TINY.replace("then y is P", "then y is Q"), encoding="utf-8")
    assert digfuzz_main(["plot", str(bad), "--out", str(tmp_path / "p")]) == 1
    err = capsys.readouterr().err
    assert "bad.fz:15:37: error: 'y' has no term 'Q'" in err


class _nothing:
    """A context manager that raises nothing (the exit-1 cases return)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False
