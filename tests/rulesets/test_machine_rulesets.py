"""The shipped rulesets and the machines they are written for: each default ruleset checks
against its machine's profile, and the 20 t one is the lab one with its pressure scales
changed (times the relief ratio) and inputs, an output and rules of its own (a bucket pinned
on a stone's top, a bucket closed on a loaded lip, the try its counter counts, a pinned bucket
pried up, for which rule 4 stands aside, and a slower scoop; docs/runtime.md), so both
machines run the same strategy."""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pytest

import digfuzz
from digfuzz import rulesets
from digfuzz.contract import load_profile
from digfuzz.dsl import ast, check
from digfuzz.sim.config import MACHINES


@pytest.mark.parametrize("machine", sorted(rulesets.DEFAULTS))
def test_each_default_ruleset_is_written_for_its_machine(machine):
    ruleset = digfuzz.load(rulesets.path(rulesets.default_for(machine)))
    assert ruleset.machine is not None and ruleset.machine.name == machine
    assert [d for d in check(ruleset, machine=machine) if d.severity == "error"] == []


# what arm_digging_20t.fz has that the lab ruleset has not: the boom's rod pressure and the
# rule that reads it, the bucket's curl and the block of rules that drive it, and the arm's
# pressure to relief with the try the tries counter counts instead of rule 4
OWN_20T_INPUTS = ("p2r", "p3f")
OWN_20T_OUTPUTS = ("Δc",)
OWN_20T_RULES = ("pinned", "close", "reopen", "try", "pry")
OWN_20T_COUNTED = "try"
OWN_20T_NARROWED = "dig_out"  # rule 4, off where the pry holds
OWN_20T_WEIGHTED = "scoop"  # rule 22, at a weight below 1: a slower lift


def _pinned(ruleset) -> ast.Expr:
    """The pry's premise without its last operand, θ3 (which rule 4 reads already)."""
    (pry,) = [r for b in ruleset.blocks for r in b.rules if r.name == "pry"]
    *pinned, arm = pry.premise.operands
    assert arm == ast.Is("θ3", "LR", ("not",))
    return ast.And(tuple(pinned))


def _unnarrowed(ruleset, rule):
    """Rules 4 and 22 as the lab writes them: rule 4's last operand, `not (pinned)`, and
    rule 22's weight taken off."""
    if rule.name == OWN_20T_WEIGHTED:
        assert 0.0 < rule.weight < 1.0
        return replace(rule, weight=None)
    if rule.name != OWN_20T_NARROWED:
        return rule
    *lab, last = rule.premise.operands
    assert last == ast.Not(_pinned(ruleset))
    return replace(rule, premise=ast.And(tuple(lab)))


def _unscaled(ruleset, ratio):
    """The ruleset with its pressure scales divided by ``ratio``, without its own input,
    output, rules and the blocks they leave empty, rules 4 and 22 as the lab's, and with the header of the lab one (name, description, machine): what must equal
    arm_digging.fz."""
    lab = digfuzz.load(rulesets.path("arm_digging"))
    pressure = load_profile("20t")

    def back(v):
        signal = pressure.signal(v.sensor)
        if signal.dimension != "pressure":
            return v
        lo, hi = v.scale.lo / ratio, v.scale.hi / ratio
        return replace(v, scale=replace(v.scale, lo=round(lo, 3), hi=round(hi, 3)))

    blocks = tuple(replace(b, rules=tuple(_unnarrowed(ruleset, r) for r in b.rules
                                          if r.name not in OWN_20T_RULES))
                   for b in ruleset.blocks)
    lab_counts = {c.name: c for c in lab.counters}
    counters = tuple(replace(c, rule=lab_counts[c.name].rule, threshold=lab_counts[c.name].threshold)
                     if _counts_own_try(ruleset, c) else c for c in ruleset.counters)
    return replace(ruleset, name=lab.name, description=lab.description, machine=lab.machine,
                   counters=counters,
                   inputs=tuple(back(v) for v in ruleset.inputs if v.name not in OWN_20T_INPUTS),
                   outputs=tuple(v for v in ruleset.outputs if v.name not in OWN_20T_OUTPUTS),
                   blocks=tuple(b for b in blocks if b.rules))


def _counts_own_try(ruleset, counter) -> bool:
    (number,) = [r.number for b in ruleset.blocks for r in b.rules if r.name == OWN_20T_COUNTED]
    return counter.rule in (number, OWN_20T_COUNTED)


def test_the_20t_ruleset_is_the_lab_one_with_its_pressure_scales_times_the_relief_ratio():
    ratio = MACHINES["20t"].relief / MACHINES["lab"].relief
    big = digfuzz.load(rulesets.path("arm_digging_20t"))
    lab = digfuzz.load(rulesets.path("arm_digging"))
    assert big != lab
    assert _unscaled(big, ratio) == lab


def test_the_20t_rulesets_own_rule_reads_the_booms_rod_side_and_raises_the_obstacle():
    big = digfuzz.load(rulesets.path("arm_digging_20t"))
    (p2r,) = [v for v in big.inputs if v.name == "p2r"]
    assert p2r.sensor == "boom.p_rod"
    assert (p2r.scale.lo, p2r.scale.hi) == (0.0, MACHINES["20t"].relief / 1e6)
    (rule,) = [r for b in big.blocks for r in b.rules if r.name == "pinned"]
    assert [c.target for c in rule.conclusions] == ["obstacle"]


def test_the_20t_rulesets_curl_drives_the_buckets_curl_channel_from_the_bucket_cylinder():
    big = digfuzz.load(rulesets.path("arm_digging_20t"))
    (curl,) = [v for v in big.outputs if v.name in OWN_20T_OUTPUTS]
    assert curl.drives == "bucket.dcurl"
    rules = [r for b in big.blocks for r in b.rules if r.name in ("close", "reopen")]
    assert [c.target for r in rules for c in r.conclusions] == ["Δc", "Δc"]
    # a bucket cylinder at 26 MPa (a stone on the lip) closes it; at 7 MPa (soil) opens it
    assert _output("arm_digging_20t", "Δc", p4=0.75) > 0.5
    assert _output("arm_digging_20t", "Δc", p4=0.2) < -0.5


def test_the_20t_tries_counter_counts_its_own_try_rule_which_concludes_as_rule_4():
    big = digfuzz.load(rulesets.path("arm_digging_20t"))
    (tries,) = big.counters
    assert _counts_own_try(big, tries)
    # from a firing degree of 0.3, where the lab's counts from 0.1: the push, not its first touch
    (lab_tries,) = digfuzz.load(rulesets.path("arm_digging")).counters
    assert (tries.threshold, lab_tries.threshold) == (0.3, 0.1)
    rules = {r.name: r for b in big.blocks for r in b.rules}
    assert rules["try"].conclusions == rules["dig_out"].conclusions
    (p3f,) = [v for v in big.inputs if v.name == "p3f"]
    assert p3f.sensor == "arm.p_head"
    assert (p3f.scale.lo, p3f.scale.hi) == (0.0, MACHINES["20t"].relief / 1e6)


def test_the_20t_try_is_rule_4_except_for_the_arm_loaded_short_of_relief():
    """At 24 MPa the arm reads LT on p3's scale (to 21.4 MPa) and not on p3f's (to relief):
    the cut's own load at the depth bound, where rule 21 raises the obstacle and rule 4
    holds, but no try is counted. At relief (a stone holds the bucket), or with the obstacle
    from the bucket cylinder, the try is rule 4."""
    soil_stall = dict(p3=1.0, p3f=24 / 35, θ3=0.3)
    assert _rule("arm_digging_20t", "dig_out", **soil_stall) > 0.9
    assert _rule("arm_digging_20t", "try", **soil_stall) == 0.0
    at_relief = dict(p3=1.0, p3f=1.0, θ3=0.3)
    assert _rule("arm_digging_20t", "try", **at_relief) == pytest.approx(
        _rule("arm_digging_20t", "dig_out", **at_relief)) and _rule(
        "arm_digging_20t", "try", **at_relief) > 0.9
    stuck = dict(p3=0.3, p3f=0.3 * 15 / 35, p4=1.0, θ3=0.3)  # rule 23: the bucket cylinder at relief
    assert _rule("arm_digging_20t", "try", **stuck) == pytest.approx(
        _rule("arm_digging_20t", "dig_out", **stuck)) and _rule("arm_digging_20t", "try", **stuck) > 0.9


def test_the_20t_try_counts_a_bucket_held_at_relief_with_the_arm_short_of_it():
    """The bucket cylinder at relief and the arm at 24 MPa (LT on p3's scale, not on p3f's):
    a stone holds the bucket, so the cut's exception does not apply and the push counts. It
    went uncounted, and the bucket stayed pushed at relief until a watchdog stopped it."""
    held = dict(p3=1.0, p3f=24 / 35, p4=1.0, θ3=0.3)
    assert _rule("arm_digging_20t", "pry", **held) == 0.0  # the arm short of relief: no pry
    assert _rule("arm_digging_20t", "try", **held) == pytest.approx(
        _rule("arm_digging_20t", "dig_out", **held)) and _rule("arm_digging_20t", "try", **held) > 0.9


def test_the_20t_cut_exception_holds_at_the_foot_of_p3s_lt():
    """p3 at 20.2 MPa, a dip from the cut's 21-23 MPa: LT to 0.66 only, and read as `somewhat
    LT` (0.81) the exception still keeps the try below the counter's 0.3; read plainly it let
    0.34 through, a count between two pushes."""
    dip = dict(p3=20.2 / 21.4286, p3f=20.2 / 35, θ3=0.3)
    (tries,) = digfuzz.load(rulesets.path("arm_digging_20t")).counters
    assert _rule("arm_digging_20t", "dig_out", **dip) > 0.6  # rule 21: obstacle at LT, 0.66
    assert _rule("arm_digging_20t", "try", **dip) < tries.threshold


def test_the_20t_ruleset_pries_a_pinned_bucket_up_where_the_lab_one_pushes_it_down():
    """The bucket cylinder and the arm at relief, short of the path's end: the lab rules push
    down (rule 4 on rule 23's obstacle); the 20 t ones lift (rule 28), and rule 4 and the try
    stand aside. One of the two off relief, rule 4 pushes down as on the lab rig."""
    pinned = dict(p3=1.0, p3f=1.0, p4=1.0, θ3=0.3)
    assert _output("arm_digging", "Δz", p3=1.0, p4=1.0, θ3=0.3) < -0.5
    assert _rule("arm_digging_20t", "pry", **pinned) == 1.0
    assert _rule("arm_digging_20t", "dig_out", **pinned) == 0.0
    assert _rule("arm_digging_20t", "try", **pinned) == 0.0
    assert _output("arm_digging_20t", "Δz", **pinned) > 0.5
    for loaded in ("p3f", "p4"):
        off = {**pinned, loaded: 5 / 6}  # LR, 29 MPa: short of relief
        assert _rule("arm_digging_20t", "pry", **off) == 0.0
        assert _output("arm_digging_20t", "Δz", **off) < -0.5
    assert _rule("arm_digging_20t", "pry", **{**pinned, "θ3": 5 / 6}) == 0.0  # θ3 LR: the path's end


def test_the_20t_scoop_lifts_a_loaded_bucket_slower_than_the_lab_one():
    """The bucket cylinder at M, the arm at M, no obstacle: rule 22 lifts (PS) against rule
    18's hold (ZE); at its weight below 1 the 20 t lift per tick is smaller, still a lift."""
    loaded = dict(p3=0.5, p4=0.5, θ3=0.3)
    lab = _output("arm_digging", "Δz", **loaded)
    big = _output("arm_digging_20t", "Δz", **loaded)
    assert 0.0 < big < lab
    assert _output("arm_digging_20t", "Δz", **{**loaded, "p4": 0.2}) == pytest.approx(0.0, abs=1e-6)


def test_the_lab_ruleset_does_not_check_against_the_20t_profile():
    ruleset = digfuzz.load(rulesets.path("arm_digging"))
    errors = [d for d in check(ruleset, machine="20t") if d.severity == "error"]
    assert errors and errors[0].span.line > 0


@functools.cache
def _kernel(name: str):
    return digfuzz.compile(digfuzz.load(rulesets.path(name)))


def _tick(name: str, **universe):
    """(kernel, outputs, trace) after one tick at these inputs (universe units, [0, 1]);
    every other input at its middle."""
    kernel = _kernel(name)
    x = np.array([[universe.get(n, 0.5) for n in kernel.input_names]])
    _, y, trace = kernel.step_traced(kernel.init_state(1), x)
    return kernel, y, trace


def _obstacle(name: str, **universe) -> float:
    """The obstacle fact's degree after one tick at these inputs (``_tick``)."""
    kernel, _, trace = _tick(name, **universe)
    return float(np.asarray(trace.facts)[0, kernel.ir.fact_names.index("obstacle")])


def _rule(name: str, rule: str, **universe) -> float:
    """A rule's (by its name) firing degree after one tick at these inputs (``_tick``)."""
    kernel, _, trace = _tick(name, **universe)
    names = [label.split()[-1] for label in kernel.ir.rule_labels]  # "4 dig_out" -> "dig_out"
    return float(np.asarray(trace.rules)[0, names.index(rule)])


def _output(name: str, output: str, **universe) -> float:
    """An output's crisp value after one tick at these inputs (``_tick``)."""
    kernel, y, _ = _tick(name, **universe)
    return float(np.asarray(y)[0, kernel.output_names.index(output)])


def test_a_20t_boom_pushing_down_at_relief_on_an_unloaded_bucket_is_an_obstacle():
    """The lip plate on a stone's top: the boom's rod side at relief, the arm at M (which the
    lab rules do not read as an obstacle), the bucket cylinder unloaded. In the soil the
    bucket cylinder is loaded, and the same boom pressure is no obstacle."""
    resting = dict(p2r=1.0, p3=0.5, p4=0.02)  # 35, 10.7 and 0.7 MPa
    assert _obstacle("arm_digging_20t", **resting) == pytest.approx(1 - 0.02 * 6)  # p4 ST
    assert _obstacle("arm_digging", p3=0.5, p4=0.02) == 0.0
    assert _obstacle("arm_digging_20t", **{**resting, "p4": 0.75}) == 0.0  # 26 MPa: cutting
    assert _obstacle("arm_digging_20t", **{**resting, "p2r": 0.5}) == 0.0  # the boom not at relief
