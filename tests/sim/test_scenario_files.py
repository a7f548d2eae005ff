"""Scenario files: every key the loader reads takes effect, every other key is an error
naming the file, the table and the key (an edit never silently does nothing)."""

from __future__ import annotations

from pathlib import Path

import pytest

from digfuzz.sim.scenarios import (SCENARIO_DIR, ScenarioFileError, list_scenarios,
                                   load_scenario)
from digfuzz.sim.soil import PRESETS


def copy_of(name: str, folder: Path, edit=lambda text: text) -> Path:
    target = folder / f"{name}.toml"
    target.write_text(edit((SCENARIO_DIR / f"{name}.toml").read_text(encoding="utf-8")),
                      encoding="utf-8")
    return target


@pytest.mark.parametrize("name", list_scenarios())
def test_every_shipped_file_follows_the_schema(name):
    assert load_scenario(name, jitter_seed=3).name == name


def test_soil_under_scenario_takes_effect(tmp_path):
    other = next(s for s in sorted(PRESETS) if s != "sandy_loam")
    copy_of("S-a", tmp_path, lambda t: t.replace('soil = "sandy_loam"', f'soil = "{other}"'))
    assert load_scenario("S-a", directory=tmp_path).env_config.soil == other


def test_machine_under_scenario_takes_effect(tmp_path):
    copy_of("T-1", tmp_path, lambda t: t.replace('machine = "lab"', 'machine = "20t"'))
    assert load_scenario("T-1", directory=tmp_path).env_config.machine == "20t"
    copy_of("T-1", tmp_path, lambda t: t.replace('machine = "lab"', 'machine = "nowhere"'))
    with pytest.raises(ValueError, match="nowhere"):
        load_scenario("T-1", directory=tmp_path)


@pytest.mark.parametrize(("edit", "words"), [
    (lambda t: t.replace("[scenario]", 'soli = "clay"\n\n[scenario]'),
     ["S-a.toml", "unknown top-level key", "soli"]),
    (lambda t: 'machine = "lab"\n' + t.replace('machine = "lab"\n', ""),
     ["S-a.toml", "machine", "under [scenario]"]),
    (lambda t: t.replace('kind = "dig"', 'kind = "dig"\nlable = "x"'),
     ["S-a.toml", "[scenario]", "lable"]),
    (lambda t: t.replace("depth = 0.10", "depht = 0.10"), ["S-a.toml", "[dig]", "depht"]),
    (lambda t: t.replace("[jitter]", '[jitter]\n"rock.alnog" = [0, 1]'),
     ["S-a.toml", "[jitter]", "rock.alnog"]),
    (lambda t: t.replace('kind = "dig"', 'kind = "swim"'), ["S-a.toml", "swim", "kinds"]),
])
def test_unknown_keys_name_the_file_table_and_key(tmp_path, edit, words):
    copy_of("S-a", tmp_path, edit)
    with pytest.raises(ScenarioFileError) as info:
        load_scenario("S-a", directory=tmp_path)
    for word in words:
        assert word in str(info.value)


def test_a_key_inside_an_array_of_tables_is_checked(tmp_path):
    copy_of("S-b", tmp_path, lambda t: t.replace("top_depth", "top_dpeth"))
    with pytest.raises(ScenarioFileError, match=r"\[rocks\].*top_dpeth"):
        load_scenario("S-b", directory=tmp_path)
