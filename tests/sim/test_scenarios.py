"""Scenario files: they load, their rocks sit where the paper's cases need them, jitter is seeded."""

from __future__ import annotations

import math

import pytest

from digfuzz.sim import kinematics
from digfuzz.sim.config import get_machine
from digfuzz.sim.scenarios import list_scenarios, load_scenario

ALL = ["S-a", "S-b", "S-c", "S-d", "T-1", "T-2", "T-3", "T-4", "T-5"]


def test_every_scenario_is_listed():
    assert list_scenarios() == ALL


@pytest.mark.parametrize("name", ALL)
def test_scenario_loads_with_a_reachable_start_inside_the_joint_ranges(name):
    s = load_scenario(name)
    machine = get_machine(s.env_config.machine)
    assert kinematics.within_limits(s.env_config.initial_theta, machine)
    assert s.kind in ("dig", "transport") and s.description
    if s.kind == "dig":
        for frac in (0.0, 0.5, 1.0):
            r = s.dig.start_r - frac * s.dig.length
            assert kinematics.within_limits(kinematics.ik(r, -s.dig.depth, s.dig.pitch, machine), machine)


def rock_fraction(s) -> float:
    rock = s.env_config.rocks[0]
    near_face = rock.position[0] + rock.size[0] / 2
    return (s.dig.start_r - near_face) / s.dig.length


@pytest.mark.parametrize("seed", [None, 0, 1, 2, 3, 4])
def test_rock_placement_and_hardness_match_the_paper_cases(seed):
    assert load_scenario("S-a", seed).env_config.rocks == ()
    b, c, d = (load_scenario(n, seed) for n in ("S-b", "S-c", "S-d"))
    assert rock_fraction(b) >= 0.6 and b.env_config.rocks[0].breakout == math.inf
    assert rock_fraction(c) <= 0.3 and 0.3 <= c.env_config.rocks[0].breakout / c.max_tip_force <= 0.8
    assert rock_fraction(d) <= 0.3 and d.env_config.rocks[0].breakout > d.max_tip_force


def test_rock_top_is_above_the_planned_cut():
    for name in ("S-b", "S-c", "S-d"):
        s = load_scenario(name)
        rock = s.env_config.rocks[0]
        assert rock.position[2] + rock.half_height > -s.dig.depth
        assert rock.position[2] + rock.half_height < 0.0  # buried


def test_jitter_is_seeded_and_changes_something():
    assert load_scenario("T-2", 5) == load_scenario("T-2", 5)
    assert load_scenario("T-2", 5) != load_scenario("T-2", 6)
    assert load_scenario("T-2", None) == load_scenario("T-2")


def test_transport_faults_are_configured():
    sonar = load_scenario("T-5").env_config.sonar
    assert sonar.dropout == 0.10 and sonar.bias == 0.10 and sonar.phantom > 0
    board_high = load_scenario("T-3")
    board = [o for o in board_high.env_config.obstacles if o.kind == "board"][0]
    assert board.base_z + board.size[2] > board_high.transport.dump_z
    board_low = load_scenario("T-2")
    board = [o for o in board_low.env_config.obstacles if o.kind == "board"][0]
    assert board_low.transport.carry_z < board.size[2] < board_low.transport.dump_z


def test_unknown_scenario_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown scenario"):
        load_scenario("S-z")


def test_an_unknown_jitter_key_is_rejected(tmp_path, monkeypatch):
    from digfuzz.sim import scenarios

    text = (scenarios.SCENARIO_DIR / "T-1.toml").read_text(encoding="utf-8")
    (tmp_path / "X-1.toml").write_text(text.replace('"transport.dump_angle"', '"transport.dump_angel"'))
    monkeypatch.setattr(scenarios, "SCENARIO_DIR", tmp_path)
    with pytest.raises(ValueError, match=r"X-1.toml: \[jitter\] has unknown key.*dump_angel"):
        scenarios.load_scenario("X-1")
