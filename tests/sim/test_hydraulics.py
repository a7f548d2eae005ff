"""Cylinder geometry, pressures, the relief-limited servo, and pressures under gravity."""

from __future__ import annotations

import numpy as np
import pytest

from digfuzz.sim import hydraulics
from digfuzz.sim.config import LAB, MACHINES
from digfuzz.sim.rocks import RockSpec

from .helpers import gravity_torques, hold, quiet_env


@pytest.mark.parametrize("name", sorted(MACHINES))
def test_moment_arm_is_the_derivative_of_cylinder_length(name):
    machine = MACHINES[name]
    for j, cyl in enumerate(machine.cylinders):
        lo, hi = machine.joint_lower[j + 1], machine.joint_upper[j + 1]
        for th in np.linspace(lo, hi, 7):
            eps = 1e-6
            num = (hydraulics.cylinder_length(cyl, th + eps, lo) - hydraulics.cylinder_length(cyl, th - eps, lo)) / (2 * eps)
            assert hydraulics.moment_arm(cyl, th, lo) == pytest.approx(num, rel=1e-5)
            assert hydraulics.moment_arm(cyl, th, lo) > 0.0  # extension and joint angle share a sign


@pytest.mark.parametrize("name", sorted(MACHINES))
def test_stroke_and_length_ratio_are_those_of_a_real_cylinder(name):
    machine = MACHINES[name]
    for j, cyl in enumerate(machine.cylinders):
        lo, hi = machine.joint_lower[j + 1], machine.joint_upper[j + 1]
        l_min, l_max = hydraulics.cylinder_length(cyl, lo, lo), hydraulics.cylinder_length(cyl, hi, lo)
        assert 1.4 < l_max / l_min < 2.3  # retracted length = stroke + dead length


def test_pressures_reproduce_the_net_force():
    forces = np.array([20e3, -5e3, 0.0])
    p_head, p_rod = hydraulics.pressures(forces, LAB)
    a_h = np.array([c.area_head for c in LAB.cylinders])
    a_r = np.array([c.area_rod for c in LAB.cylinders])
    assert np.allclose(p_head * a_h - p_rod * a_r, forces, atol=1e-6)
    assert p_rod[0] == LAB.p_back and p_head[1] == LAB.p_back


def test_static_pose_reads_gravity_torque_over_moment_arm_over_area():
    with quiet_env() as env:
        env.reset(0)
        obs = hold(env, 100)
        tau_g = gravity_torques(env)
        arms = env.robot.moment_arms(env.robot.joint_state()[0])
        for i, cyl in enumerate(LAB.cylinders):
            force = -tau_g[i] / arms[i]  # the cylinder holds the load against gravity
            if force >= 0:
                expected, got = (force + LAB.p_back * cyl.area_rod) / cyl.area_head, obs.p_head[i]
            else:
                expected, got = (LAB.p_back * cyl.area_head - force) / cyl.area_rod, obs.p_rod[i]
            assert got == pytest.approx(expected, rel=0.05), LAB.cylinders[i].name
        assert np.all(np.abs(obs.theta_dot) < 1e-3)


def test_cylinder_stalls_at_relief_against_an_immovable_rock():
    rock = RockSpec(shape="box", size=(0.2, 0.5, 0.2), position=(1.2, 0.0, -0.05))
    with quiet_env(rocks=(rock,), initial_theta=(0.0, 0.25, 1.35, 1.2)) as env:
        env.reset(0)
        obs = hold(env, 150, joint_velocity=(0.0, 0.4, 0.0))  # arm in, into the rock
        info = env.info()
        assert obs.p_head[1] == pytest.approx(LAB.relief, rel=0.01)
        assert info["stalled"][1]
        assert abs(obs.theta_dot[2]) < 0.01
        assert not info["rocks"][0]["freed"]
        push, _ = hydraulics.force_limits(LAB.cylinders[1], LAB.relief, LAB.p_back)
        assert info["cyl_force"][1] <= push * (1 + 1e-9)


def test_max_tip_force_is_of_the_right_order():
    theta = (0.0, 0.4, 1.12, 1.33)
    lab = hydraulics.max_tip_force(theta, LAB)
    assert 5e3 < lab < 30e3
    cat = MACHINES["20t"]
    from digfuzz.sim.kinematics import ik

    big = hydraulics.max_tip_force((0.0, *ik(7.0, -0.3, -2.0, cat)), cat)
    assert 60e3 < big < 200e3  # CAT 320 ISO stick force is 106.7 kN
