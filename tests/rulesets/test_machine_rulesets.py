"""The shipped rulesets and the machines they are written for: each default ruleset checks
against its machine's profile, and the 20 t one is the lab one with only its pressure
scales changed (times the relief ratio), so both machines run the same strategy."""

from __future__ import annotations

from dataclasses import replace

import pytest

import digfuzz
from digfuzz import rulesets
from digfuzz.contract import load_profile
from digfuzz.dsl import check
from digfuzz.sim.config import MACHINES


@pytest.mark.parametrize("machine", sorted(rulesets.DEFAULTS))
def test_each_default_ruleset_is_written_for_its_machine(machine):
    ruleset = digfuzz.load(rulesets.path(rulesets.default_for(machine)))
    assert ruleset.machine is not None and ruleset.machine.name == machine
    assert [d for d in check(ruleset, machine=machine) if d.severity == "error"] == []


def _unscaled(ruleset, ratio):
    """The ruleset with its pressure scales divided by ``ratio`` and the header of the lab
    one (name, description, machine): what must equal arm_digging.fz."""
    lab = digfuzz.load(rulesets.path("arm_digging"))
    pressure = load_profile("20t")

    def back(v):
        signal = pressure.signal(v.sensor)
        if signal.dimension != "pressure":
            return v
        lo, hi = v.scale.lo / ratio, v.scale.hi / ratio
        return replace(v, scale=replace(v.scale, lo=round(lo, 3), hi=round(hi, 3)))

    return replace(ruleset, name=lab.name, description=lab.description, machine=lab.machine,
                   inputs=tuple(back(v) for v in ruleset.inputs))


def test_the_20t_ruleset_is_the_lab_one_with_its_pressure_scales_times_the_relief_ratio():
    ratio = MACHINES["20t"].relief / MACHINES["lab"].relief
    big = digfuzz.load(rulesets.path("arm_digging_20t"))
    lab = digfuzz.load(rulesets.path("arm_digging"))
    assert big != lab
    assert _unscaled(big, ratio) == lab


def test_the_lab_ruleset_does_not_check_against_the_20t_profile():
    ruleset = digfuzz.load(rulesets.path("arm_digging"))
    errors = [d for d in check(ruleset, machine="20t") if d.severity == "error"]
    assert errors and errors[0].span.line > 0
