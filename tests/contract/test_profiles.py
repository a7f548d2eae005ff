"""The machine profiles: they load, agree with the simulator's machines (relief, joint
limits, sonar range, control rate), use only known units, and the table in docs/runtime.md
is the one they generate."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from digfuzz.contract import GIVE_UP, OBSTACLE, TRIES, Signature, load_profile, profile_names
from digfuzz.contract import units
from digfuzz.contract.profile import ProfileError, markdown_table, parse_profile
from digfuzz.runtime.kernel_io import EFFECTS, SOURCES
from digfuzz.sim.config import MACHINES
from digfuzz.sim.env import EnvConfig
from digfuzz.sim.sonar import SonarConfig

DOCS = Path(__file__).resolve().parents[2] / "docs" / "runtime.md"


def test_every_machine_has_a_profile():
    assert set(profile_names()) == set(MACHINES)


@pytest.mark.parametrize("name", sorted(MACHINES))
def test_the_profile_agrees_with_the_simulated_machine(name):
    machine, profile = MACHINES[name], load_profile(name)
    assert profile.control_hz == EnvConfig().control_hz
    for s in profile.signals:
        assert s.source in SOURCES and 0 <= s.index < SOURCES[s.source][1], s.name
        if s.source in ("p_head", "p_rod"):
            assert (s.lo, s.hi) == (0.0, machine.relief), s.name
        elif s.source == "dp_head":
            assert (s.lo, s.hi) == (-machine.relief, machine.relief), s.name
        elif s.source == "theta":
            assert (s.lo, s.hi) == pytest.approx((machine.joint_lower[s.index],
                                                  machine.joint_upper[s.index])), s.name
        elif s.source == "sonar_range":
            assert (s.lo, s.hi, s.rate_hz) == (0.0, SonarConfig().max_range, SonarConfig().rate_hz)
    names = [s.name for s in profile.signals]
    assert len(names) == len(set(names))
    assert {r.name for r in profile.roles} >= {GIVE_UP, TRIES, OBSTACLE}
    effects = [c.effect for c in profile.channels]
    assert sorted(effects) == sorted(EFFECTS)  # each effect the runtime has, driven once


def test_the_20t_gains_are_the_lab_gains_times_the_reach_ratio_and_an_angles_the_same():
    from digfuzz.sim.config import Scale

    k = Scale.between("20t").factor("length")
    lab, big = load_profile("lab"), load_profile("20t")
    for c in lab.channels:
        factor = 1.0 if c.dimension == "angle" else k  # the bucket's curl turns as far on both
        assert big.channel(c.name).gain == pytest.approx(factor * c.gain, rel=1e-12)
    assert [c.name for c in lab.channels if c.dimension == "angle"] == ["bucket.dcurl"]


def test_the_docs_table_is_the_generated_one():
    text = DOCS.read_text(encoding="utf-8")
    begin, end = "<!-- profile-table:begin -->\n", "\n<!-- profile-table:end -->"
    shown = text[text.index(begin) + len(begin):text.index(end)]
    assert shown == markdown_table((load_profile("lab"), load_profile("20t")))


def test_a_profile_with_an_unknown_unit_or_role_kind_is_refused():
    good = {"machine": {"name": "x", "description": "", "control_hz": 100},
            "signal": [{"name": "a.b", "description": "", "unit": "Pa", "range": [0, 1],
                        "rate_hz": 100, "source": "p_head"}],
            "channel": [], "role": []}
    assert parse_profile(good).signal("a.b").dimension == "pressure"
    bad_unit = {**good, "signal": [{**good["signal"][0], "unit": "Mpa"}]}
    with pytest.raises(ProfileError, match="unknown unit"):
        parse_profile(bad_unit)
    with pytest.raises(ProfileError, match="kind"):
        parse_profile({**good, "role": [{"name": "r", "kind": "rule", "description": ""}]})
    with pytest.raises(ProfileError):
        parse_profile({"machine": {}})
    with pytest.raises(KeyError, match="known"):
        load_profile("30t")


def test_units_have_one_si_value_and_suggest_the_case_typo():
    assert units.si_factor("MPa") == 1e6 and units.si_factor("deg") == pytest.approx(math.pi / 180)
    assert units.suggest("Mpa") == "MPa" and units.suggest("kpa") == "kPa"
    assert units.suggest("furlong") is None
    assert set(u.dimension for u in units.UNITS.values()) <= set(units.DIMENSIONS)


def test_a_signature_round_trips_through_json():
    import digfuzz
    from digfuzz import rulesets

    sig = digfuzz.compile(digfuzz.load(rulesets.path("arm_digging"))).signature
    assert Signature.from_json(sig.to_json()) == sig
    with pytest.raises(ValueError, match="format"):
        Signature.from_json('{"format": 99}')
