"""The runtime's lab-tuned numbers on another machine (runtime.scaling): each named field is
multiplied by its quantity's factor, the lab rig is its own reference (the very objects come
back), the 20 t ruleset differs from the lab one only in its scales, so a 20 t arm at relief reads
as the lab arm at relief, and setup.build hands the 20 t machine its scaled dig, lift,
transport and loop configurations."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from digfuzz.runtime import scaling
from digfuzz.runtime import transport as tr
from digfuzz.runtime.controller import Obs
from digfuzz.runtime.digging import DigPlan, DiggingConfig
from digfuzz.contract import load_profile
from digfuzz.runtime.kernel_io import KernelIo
from digfuzz.runtime.loop import LoopConfig
from digfuzz.runtime.workcycle import LiftConfig
from digfuzz.sim.config import (CAT320, LAB, QUANTITIES, REFERENCE_DIG_POSE, Scale, arm_drag_speed,
                                dig_pose, swing_inertia)

BIG = Scale.between(CAT320)
PLAN = DigPlan(start=(2.1, 0.25), depth=0.1, length=0.8)


def configs():
    return [DiggingConfig(kernel=None, profile=load_profile("lab"), plan=PLAN), LiftConfig(),
            tr.TransportConfig(),
            LoopConfig()]


def test_the_lab_rig_is_its_own_reference():
    scale = Scale.between(LAB)
    assert scale.identity and Scale.between(CAT320, CAT320).identity and not BIG.identity
    for cfg in configs():
        assert scaling.scaled(cfg, scale) is cfg


def test_every_named_field_exists_and_names_a_known_quantity():
    for cfg in configs():
        table = scaling.QUANTITY[type(cfg).__name__]
        assert set(table) <= {f.name for f in fields(cfg)}
        assert set(table.values()) <= set(QUANTITIES)


@pytest.mark.parametrize("cfg", configs(), ids=lambda c: type(c).__name__)
def test_named_fields_are_multiplied_by_their_factor_and_the_rest_kept(cfg):
    table = scaling.QUANTITY[type(cfg).__name__]
    out = scaling.scaled(cfg, BIG)
    for f in fields(cfg):
        before, after = getattr(cfg, f.name), getattr(out, f.name)
        if f.name not in table:
            assert after is before, f.name
            continue
        k = BIG.factor(table[f.name])
        if before is None:  # an unset bound (DiggingConfig.dive_lead) stays unset
            assert after is None, f.name
        elif isinstance(before, dict):
            assert after == pytest.approx({key: k * v for key, v in before.items()})
        else:
            assert np.asarray(after) == pytest.approx(k * np.asarray(before)), f.name


def test_factors_follow_the_quantity():
    assert BIG.factor("length") == pytest.approx(sum(CAT320.lengths) / sum(LAB.lengths))
    assert BIG.factor("pressure") == pytest.approx(CAT320.relief / LAB.relief)
    assert BIG.factor("swing torque") == pytest.approx(CAT320.swing.torque_max / LAB.swing.torque_max)
    assert BIG.factor("angle") == 1.0
    assert BIG.factor("swing braking") == pytest.approx(BIG.inertia / BIG.length**2)
    assert BIG.factor("tip speed") == pytest.approx(arm_drag_speed(CAT320) / arm_drag_speed(LAB))
    assert Scale.between(LAB).factor("tip speed") == 1.0
    with pytest.raises(ValueError, match="no scaling"):
        BIG.factor("furlongs")


def test_the_tip_speed_factor_is_what_the_arm_cylinders_allow_along_the_drag():
    """arm_drag_speed: the drag speed at which the arm joint turns at its cylinder's flow
    limit (v_max / moment arm), checked against a finite difference of the inverse kinematics;
    the 20 t machine drives 1.57 x the rig's tip speed there, not the reach's 3.53."""
    from digfuzz.sim import hydraulics, kinematics

    for m in (LAB, CAT320):
        theta = dig_pose(m)
        r, z, pitch = kinematics.fk(theta, m)
        k = sum(m.lengths) / sum(LAB.lengths)
        assert (r, z, pitch) == pytest.approx((k * REFERENCE_DIG_POSE[0], k * REFERENCE_DIG_POSE[1],
                                               REFERENCE_DIG_POSE[2]))
        h = 1e-5
        dth3 = (kinematics.ik(r - h, z, pitch, m)[1] - kinematics.ik(r + h, z, pitch, m)[1]) / (2 * h)
        arm = m.cylinders[1]
        rate = arm.v_max / hydraulics.moment_arm(arm, theta[2], m.joint_lower[2])
        assert arm_drag_speed(m) == pytest.approx(rate / abs(dth3), rel=1e-6)
    assert 1.5 < BIG.speed < 1.6 and BIG.speed < BIG.length
    # the lab's top drag speed keeps its share of the arm's limit on the 20 t machine
    top = DiggingConfig.__dataclass_fields__["speed_range"].default[1]
    assert top * BIG.speed / arm_drag_speed(CAT320) == pytest.approx(top / arm_drag_speed(LAB))


def test_the_reference_dig_pose_is_where_the_scenarios_drag_starts():
    from digfuzz.sim.scenarios import load_scenario

    for name in ("S-a", "S-b", "S-c", "S-d"):
        d = load_scenario(name).dig
        assert (d.start_r, -d.depth, d.pitch) == REFERENCE_DIG_POSE


def obs(p_head, dp_source=None) -> Obs:
    n = len(p_head)
    return Obs(t=np.zeros(n), p_head=np.asarray(p_head, float), p_rod=np.zeros((n, 3)),
               theta=np.tile([0.0, 0.2, 1.5, 1.0], (n, 1)), theta_dot=np.zeros((n, 4)),
               tip_rz=np.zeros((n, 2)), sonar_range=np.full(n, 4.0), sonar_valid=np.zeros(n, bool),
               fill=np.zeros(n))


def test_the_20t_ruleset_reads_a_machines_pressures_as_the_lab_one_reads_the_lab_rigs():
    """A 20 t arm at relief reads as the lab arm at relief; angles read as they are."""
    import digfuzz
    from digfuzz import rulesets

    def kio(name, machine):
        kernel = digfuzz.compile(digfuzz.load(rulesets.path(name)))
        return KernelIo.build(kernel, load_profile(machine), fast=False)

    lab, big = kio("arm_digging", "lab"), kio("arm_digging_20t", "20t")
    dp = np.array([[0.0, 2e6 * BIG.pressure, 0.0]])
    big_x = big.inputs(obs([[1e6 * BIG.pressure, CAT320.relief, 1e6 * BIG.pressure]]), dp)
    lab_x = lab.inputs(obs([[1e6, LAB.relief, 1e6]]), dp / BIG.pressure)
    # the 20 t ruleset's own input (the boom's rod side, tests/rulesets) has no lab twin
    lab_names = {v.name for v in digfuzz.load(rulesets.path("arm_digging")).inputs}
    names = [v.name for v in digfuzz.load(rulesets.path("arm_digging_20t")).inputs]
    shared = [i for i, name in enumerate(names) if name in lab_names]
    assert len(shared) == lab_x.shape[1]
    assert big_x[:, shared] == pytest.approx(lab_x, abs=1e-5)  # the 20t scales are written to 6 digits


def test_setup_builds_the_20t_controller_in_its_own_units():
    from digfuzz.experiments.episode import prepare

    env, ctl, loop, _, scenario = prepare("S-b@20t", 0)
    env.close()
    _, lab_ctl, lab_loop, _, _ = prepare("S-b", 0)
    dig, lab_dig = ctl.cfg.dig, lab_ctl.cfg.dig
    # the 20 t machine's own depth bound (scaling.DIG_RETUNE), in lab units, scaled by reach
    own_dz = scaling.dig_retune("20t").get("dz_range", lab_dig.dz_range)
    assert dig.dz_range == pytest.approx(tuple(BIG.length * v for v in own_dz))
    assert dig.speed_range == pytest.approx(tuple(BIG.speed * v for v in lab_dig.speed_range))
    assert dig.return_speed == pytest.approx(BIG.speed * lab_dig.return_speed)
    assert dig.plan.speed == pytest.approx(BIG.speed * lab_dig.plan.speed)
    assert dig.plan.start[1] == pytest.approx(BIG.length * lab_dig.plan.start[1])
    assert dig.profile.name == "20t" and lab_dig.profile.name == "lab"
    gains = {c.effect: c.gain for c in dig.profile.channels}
    # the tip's channels scale with the reach; the bucket's curl is an angle and does not
    assert gains == pytest.approx({c.effect: (1.0 if c.dimension == "angle" else BIG.length) * c.gain
                                   for c in lab_dig.profile.channels})
    assert ctl.cfg.lift.height == pytest.approx(BIG.length * lab_ctl.cfg.lift.height)
    assert loop.torque_step == pytest.approx(BIG.torque * lab_loop.torque_step)


def test_the_20t_swing_is_planned_no_faster_than_it_stops_within_dd():
    from digfuzz.experiments.episode import prepare

    env, ctl, loop, _, scenario = prepare("T-2@20t", 0)
    env.close()
    swing = ctl.cfg.swing
    cap = scaling.stoppable_swing_speed(CAT320, scenario.transport.radius, swing.dd)
    assert swing.omega_plan == pytest.approx(min(scenario.transport.swing_speed, cap))
    assert cap < scenario.transport.swing_speed  # the 20 t plan is capped
    # stopping from the plan at full torque takes no more than dd of arc
    alpha = CAT320.swing.torque_max / swing_inertia(CAT320)
    arc = scenario.transport.radius * swing.omega_plan**2 / (2 * alpha)
    assert arc <= swing.dd * (1 + 1e-9)
    _, lab_ctl, _, _, lab_s = prepare("T-2", 0)
    assert lab_ctl.cfg.swing.omega_plan == lab_s.transport.swing_speed  # the lab rig is not capped
