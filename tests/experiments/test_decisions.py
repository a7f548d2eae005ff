"""Which decision a varied episode took, and which decisions its case allows."""

from __future__ import annotations

import numpy as np
import pytest

from digfuzz.experiments.decisions import Decision, allowed_decisions, stone_on_cut
from digfuzz.experiments.robustness import VariedPlan, run_varied
from digfuzz.experiments.variations import get_variation
from digfuzz.experiments.verdicts import Context

PATH = np.array([[2.1, 0.0], [2.0, -0.10], [1.3, -0.10]])  # (r, z): down to 10 cm, then drag


def ctx(label, top=-0.06, r=(1.7, 1.9)):
    return Context(name="S-x", label=label, planned=PATH, rock_box=(r[0], r[1], top - 0.18, top))


def test_a_stone_below_the_cut_allows_only_following():
    assert stone_on_cut(ctx("dig_out"))
    assert not stone_on_cut(ctx("dig_out", top=-0.11))
    assert allowed_decisions(ctx("return", top=-0.11)) == ("follow",)


def test_a_stone_off_the_path_radially_is_not_on_the_cut():
    assert not stone_on_cut(ctx("lift_over", r=(0.9, 1.1)))


def test_a_stone_on_the_cut_allows_its_decision_and_what_the_variation_names():
    later, earlier = get_variation("stone-along+10cm"), get_variation("stone-along-10cm")
    assert allowed_decisions(ctx("dig_out")) == ("dig_out",)
    assert allowed_decisions(ctx("dig_out"), get_variation("noise-x2")) == ("dig_out",)
    assert allowed_decisions(ctx("dig_out"), later) == ("dig_out", "lift_over")
    assert allowed_decisions(ctx("return"), later) == ("return", "lift_over")
    assert allowed_decisions(ctx("lift_over"), later) == ("lift_over",)
    assert allowed_decisions(ctx("lift_over"), earlier) == ("lift_over", "return")
    assert allowed_decisions(Context(name="S-a", label="follow", planned=PATH)) == ("follow",)


def test_a_fault_fails_an_allowed_decision():
    d = Decision("S-c", 1, "noise-x2", "dig_out", ("dig_out",), True, "ok")
    assert d.ok
    bad = Decision("S-c", 1, "noise-x2", "dig_out", ("dig_out",), True, "ok", ("watchdog x",))
    assert not bad.ok and "watchdog x" in bad.line()
    assert not Decision("S-c", 1, "v", None, ("dig_out",), True, "none").ok


def test_unknown_variation_is_refused_before_anything_runs():
    with pytest.raises(ValueError, match="unknown variation"):
        VariedPlan(("S-c",), (0,), ("stone-left",))


def test_stone_moves_skip_scenarios_without_a_stone():
    plan = VariedPlan(("S-a", "S-c"), (0, 1), ("stone-deeper-5cm", "noise-x2"))
    assert plan.episodes() == (("stone-deeper-5cm", "S-c", 0), ("stone-deeper-5cm", "S-c", 1),
                               ("noise-x2", "S-a", 0), ("noise-x2", "S-a", 1),
                               ("noise-x2", "S-c", 0), ("noise-x2", "S-c", 1))


def test_a_stone_moved_below_the_cut_is_dug_past():
    done = run_varied(VariedPlan(("S-c",), (3000,), ("stone-deeper-5cm",)))
    (d,) = done.decisions
    assert not d.stone_on_cut and d.taken == "follow" and d.ok, d.line()
    assert "| stone-deeper-5cm | S-c | 1/1 (100 %) | follow 1 | - |" in done.markdown()


def test_cli_vary_refuses_an_unknown_variation_with_the_list(capsys):
    from digfuzz.cli import main as digfuzz_main

    with pytest.raises(SystemExit) as exc:
        digfuzz_main(["campaign", "--vary", "stone-left"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "unknown variation 'stone-left'" in err and "noise-x2" in err


def test_cli_vary_writes_the_decision_table(tmp_path, capsys):
    from digfuzz.cli import main as digfuzz_main

    out = tmp_path / "wider.md"
    code = digfuzz_main(["campaign", "--seeds", "1", "--first-seed", "3000", "--scenarios", "S-a",
                         "--vary", "noise-x2", "--workers", "1", "--write", str(out),
                         "--out", str(tmp_path / "wider.parquet")])
    assert code == 0
    text = out.read_text(encoding="utf-8")
    assert text.startswith("## Beyond the scenarios' ranges")
    assert "| noise-x2 | S-a | 1/1 (100 %) | follow 1 | - |" in text
