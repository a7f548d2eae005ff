"""Experiment specs: the runs they expand to, their keys, their checks, the TOML form (every
error naming the file, the table and the key) and the CLI's handling of a bad spec. No
episode runs here."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from digfuzz.cli import main as digfuzz_main
from digfuzz.experiments import variations
from digfuzz.experiments.spec import BASELINE, Experiment, RunSpec, SpecError
from digfuzz.experiments.spec_toml import experiment_from_dict, load_experiment

SPECS = Path(__file__).parents[2] / "src" / "digfuzz" / "experiments" / "specs"
STONES = ("S-b", "S-c", "S-d")  # the shipped scenarios with a stone


def test_runs_are_every_scenario_seed_and_variation_in_order():
    exp = Experiment("e", ("S-a", "S-b"), (3, 4), variations=(BASELINE, "stone-deeper-5cm", "noise-x2"),
                     variation_seeds=(7,))
    got = [(r.variation, r.scenario, r.seed) for r in exp.runs()]
    assert got == [("none", "S-a", 3), ("none", "S-a", 4), ("none", "S-b", 3), ("none", "S-b", 4),
                   ("stone-deeper-5cm", "S-b", 7),  # a stone move: only where there is a stone
                   ("noise-x2", "S-a", 7), ("noise-x2", "S-b", 7)]
    assert all(r.ruleset == "arm_digging" and r.law == "impedance" and r.machine == "lab" for r in exp.runs())


def test_machines_and_the_machine_default_ruleset():
    exp = Experiment("e", ("S-a", "T-1"), (0,), machines=("lab", "20t"))
    got = [(r.scenario, r.machine, r.ruleset) for r in exp.runs()]
    assert got == [("S-a", "lab", "arm_digging"), ("T-1", "lab", "arm_digging"),
                   ("S-a@20t", "20t", "arm_digging_20t"), ("T-1@20t", "20t", "arm_digging_20t")]
    shas = {r.machine: r.ruleset_sha256 for r in exp.runs()}
    assert len(shas["lab"]) == 64 and shas["lab"] != shas["20t"]


def test_run_keys_are_unique_and_deterministic():
    exp = Experiment("e", ("S-a", "S-b"), range(3), rulesets=("arm_digging", "cautious_digging"),
                     variations=(BASELINE, "noise-x2"))
    keys = [r.run_key for r in exp.runs()]
    assert len(set(keys)) == len(keys) == 2 * 2 * 3 * 2
    again = Experiment("e", ("S-a", "S-b"), range(3), rulesets=("arm_digging", "cautious_digging"),
                       variations=(BASELINE, "noise-x2"))
    assert [r.run_key for r in again.runs()] == keys
    r = exp.runs()[0]
    assert r.run_key == f"e|none|S-a|0|arm_digging|{r.ruleset_sha256[:12]}|impedance"


def test_specs_are_frozen():
    exp = Experiment("e", ("S-a",), (0,))
    with pytest.raises(dataclasses.FrozenInstanceError):
        exp.name = "f"
    with pytest.raises(dataclasses.FrozenInstanceError):
        exp.runs()[0].seed = 1
    assert isinstance(exp.runs()[0], RunSpec)


@pytest.mark.parametrize("kw, message", [
    ({"law": "pid"}, "law: must be one of impedance, apf"),
    ({"seeds": ()}, "seeds: an experiment needs at least one seed"),
    ({"seeds": (1, 1)}, "seeds: seed 1 named twice"),
    ({"seeds": (-1,)}, "seeds: seeds are integers >= 0, got -1"),
    ({"seeds": (True,)}, "seeds: seeds are integers >= 0"),
    ({"scenarios": ()}, "scenarios: an experiment needs at least one scenario"),
    ({"scenarios": ("S-z",)}, "scenarios: unknown scenario 'S-z'"),
    ({"scenarios": "S-a"}, "scenarios: expected a list of strings"),
    ({"variations": ("stone-left",)}, "variations: unknown variation 'stone-left'; known: none, "),
    ({"variations": ()}, "variations: name at least one"),
    ({"machines": ("5t",)}, "machines: unknown machine '5t'"),
    ({"rulesets": ("no_such_rules",)}, "rulesets: no shipped ruleset 'no_such_rules'"),
    ({"rulesets": ("missing.fz",)}, "rulesets: no rule file 'missing.fz'"),
    ({"name": "a|b"}, "name: must be a non-empty word"),
])
def test_experiment_rejects(kw, message):
    args = {"name": "e", "scenarios": ("S-a",), "seeds": (0,), **kw}
    with pytest.raises(SpecError) as exc:
        Experiment(**args)
    assert message in str(exc.value)


@pytest.mark.parametrize("spec, machines", [("robustness", ("lab",)), ("two_machines", ("lab", "20t"))])
def test_shipped_specs_run_200_seeds_a_scenario_and_20_a_variation_cell(spec, machines):
    exp = load_experiment(SPECS / f"{spec}.toml")
    runs = exp.runs()
    cells: dict[tuple[str, str], int] = {}
    for r in runs:
        cells[(r.variation, r.scenario)] = cells.get((r.variation, r.scenario), 0) + 1
    base = ("S-a", "S-b", "S-c", "S-d", "T-1", "T-2", "T-3", "T-4", "T-5")
    on = {m: tuple(s if m == "lab" else f"{s}@{m}" for s in base) for m in machines}
    scenarios = sum(on.values(), ())
    stones = tuple(s for s in scenarios if s.split("@")[0] in STONES)
    assert set(cells) >= {(BASELINE, s) for s in scenarios}
    assert all(cells[(BASELINE, s)] == 200 for s in scenarios)
    assert set(exp.variations) == {BASELINE, *variations.VARIATIONS}
    for v in variations.VARIATIONS:
        applies = stones if variations.get_variation(v).moves_stone else scenarios
        assert all(cells[(v, s)] >= 20 for s in applies), v
    # each machine digs with its own shipped ruleset
    assert {(r.machine, r.ruleset) for r in runs} == {(m, "arm_digging" if m == "lab" else f"arm_digging_{m}")
                                                      for m in machines}
    assert len({r.run_key for r in runs}) == len(runs)


def test_toml_seed_ranges_and_lists(tmp_path):
    exp = experiment_from_dict({"experiment": {"name": "e", "scenarios": ["S-a"], "seeds": {"first": 5, "count": 3}},
                                "variations": {"names": ["none", "noise-x2"], "seeds": [9]}}, "f.toml")
    assert exp.seeds == (5, 6, 7) and exp.variation_seeds == (9,)
    assert exp.variations == ("none", "noise-x2")


@pytest.mark.parametrize("raw, message", [
    ({"experiment": {"name": "e", "scenarios": ["S-a"], "seeds": [0], "seedz": 1}},
     "f.toml: [experiment] unknown key 'seedz'"),
    ({"experiment": {"name": "e", "scenarios": ["S-a"], "seeds": [0]}, "variation": {}},
     "f.toml: unknown table [variation]"),
    ({"experiment": {"name": "e", "scenarios": ["S-a"]}}, "f.toml: [experiment] missing key 'seeds'"),
    ({"experiment": {"name": "e", "scenarios": "S-a", "seeds": [0]}},
     "f.toml: [experiment] scenarios: expected a list of strings"),
    ({"experiment": {"name": "e", "scenarios": ["S-a"], "seeds": {"first": 0}}},
     "f.toml: [experiment] seeds: expected { first = F, count = N }"),
    ({"experiment": {"name": "e", "scenarios": ["S-a"], "seeds": {"first": 0, "count": 0}}},
     "f.toml: [experiment] seeds.count: expected an integer >= 1, got 0"),
    ({"experiment": {"name": "e", "scenarios": ["S-a"], "seeds": [0], "law": "pid"}},
     "f.toml: [experiment] law: must be one of impedance, apf"),
    ({"experiment": {"name": "e", "scenarios": ["S-a"], "seeds": [0]}, "variations": {"names": ["x"]}},
     "f.toml: [variations] names: unknown variation 'x'"),
    ({"experiment": {"name": "e", "scenarios": ["S-a"], "seeds": [0]}, "variations": {"seeds": [0, 0]}},
     "f.toml: [variations] seeds: seed 0 named twice"),
])
def test_toml_errors_name_the_file_table_and_key(raw, message):
    with pytest.raises(SpecError) as exc:
        experiment_from_dict(raw, "f.toml")
    assert str(exc.value).startswith(message), str(exc.value)


def test_cli_bad_spec_file_exits_1_with_its_message(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[experiment]\nname = "e"\nscenarios = ["S-a"]\nseeds = [0]\nworkers = 3\n', encoding="utf-8")
    assert digfuzz_main(["campaign", str(bad), "--out", str(tmp_path / "r.parquet")]) == 1
    err = capsys.readouterr().err
    assert f"{bad}: [experiment] unknown key 'workers'" in err and "Traceback" not in err
    broken = tmp_path / "broken.toml"
    broken.write_text("[experiment\n", encoding="utf-8")
    assert digfuzz_main(["campaign", str(broken)]) == 1
    assert f"{broken}: not valid TOML" in capsys.readouterr().err
    assert not (tmp_path / "r.parquet").exists()


def test_a_shipped_spec_by_name_and_a_missing_file(tmp_path):
    assert load_experiment("robustness") == load_experiment(SPECS / "robustness.toml")
    with pytest.raises(SpecError, match=r"no such spec file \(shipped specs: robustness"):
        load_experiment(tmp_path / "absent.toml")


def test_cli_spec_file_and_spec_flags_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        digfuzz_main(["campaign", str(SPECS / "robustness.toml"), "--seeds", "2"])
    assert exc.value.code == 2
    assert "--seeds cannot change it" in capsys.readouterr().err


def test_cli_ray_backend_without_ray_names_the_extra(monkeypatch, capsys, tmp_path):
    import sys

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    code = digfuzz_main(["campaign", "--scenarios", "T-1", "--seeds", "1", "--backend", "ray",
                         "--out", str(tmp_path / "r.parquet")])
    assert code == 1
    assert "pip install 'digfuzz[ray]'" in capsys.readouterr().err
    assert not (tmp_path / "r.parquet").exists()


def test_the_spec_file_example_in_the_docs_loads():
    import re
    import tomllib

    doc = (Path(__file__).parents[2] / "docs" / "experiments.md").read_text(encoding="utf-8")
    block = re.search(r"```text\n(\[experiment\].*?)```", doc, re.S).group(1)
    exp = experiment_from_dict(tomllib.loads(block), "docs/experiments.md")
    assert exp.machines == ("lab", "20t") and exp.variations == ("none", "noise-x2")
    assert {r.scenario for r in exp.runs()} == {"S-a", "S-b", "T-1", "S-a@20t", "S-b@20t", "T-1@20t"}
