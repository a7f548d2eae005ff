"""Planar FK/IK against each other, against pybullet's link frames, and the Jacobian."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from digfuzz.sim import kinematics
from digfuzz.sim.config import LAB, MACHINES

from .helpers import quiet_env


def joint_angles(machine):
    lo, hi = machine.joint_lower, machine.joint_upper
    return st.tuples(*(st.floats(lo[j] + 0.01, hi[j] - 0.01) for j in (1, 2, 3)))


@pytest.mark.parametrize("name", sorted(MACHINES))
@given(data=st.data())
def test_ik_inverts_fk_inside_the_joint_ranges(name, data):
    machine = MACHINES[name]
    theta = data.draw(joint_angles(machine))
    r, z, pitch = kinematics.fk(theta, machine)
    back = kinematics.ik(r, z, pitch, machine)
    assert np.allclose(back, theta, atol=1e-7)


def test_ik_rejects_an_unreachable_target():
    assert kinematics.ik_or_none(10.0, 0.0, -2.0, LAB) is None
    with pytest.raises(ValueError, match="out of reach"):
        kinematics.ik(10.0, 0.0, -2.0, LAB)
    assert kinematics.ik_or_none(float("nan"), 0.0, 0.0, LAB) is None


def test_fk_matches_the_pybullet_model():
    with quiet_env() as env:
        env.reset(0)
        c, body = env.client, env.robot.body
        for theta in ((0.3, 0.1, 0.9, 0.4), (-1.0, -0.4, 2.2, 1.7), (2.0, 0.6, 0.5, -0.3)):
            for j, a in enumerate(theta):
                c.resetJointState(body, j, a)
            pivot, orn = c.getLinkState(body, 3, computeForwardKinematics=1)[4:6]
            rot = np.array(c.getMatrixFromQuaternion(orn)).reshape(3, 3)
            tip = np.asarray(pivot) + LAB.lengths[2] * rot[:, 0]
            assert np.allclose(tip, kinematics.tip_world(theta, LAB), atol=1e-5)
            pts = kinematics.joint_points(theta, LAB)
            assert math.hypot(pivot[0], pivot[1]) == pytest.approx(pts[2, 0], abs=1e-5)
            assert pivot[2] == pytest.approx(pts[2, 1], abs=1e-5)


def test_jacobian_matches_finite_differences():
    theta = np.array([0.2, 1.3, 0.8])
    jac = kinematics.jacobian(theta, LAB)
    eps = 1e-6
    for j in range(3):
        d = np.zeros(3)
        d[j] = eps
        num = (np.array(kinematics.fk(theta + d, LAB)) - np.array(kinematics.fk(theta - d, LAB))) / (2 * eps)
        assert np.allclose(jac[:, j], num, atol=1e-6)


def test_arm_digging_increases_theta3_and_pulls_the_tip_in():
    """The documented convention the digging controller relies on."""
    theta = np.array(kinematics.ik(2.0, -0.1, -2.05, LAB))
    r0, _, _ = kinematics.fk(theta, LAB)
    r1, _, _ = kinematics.fk(theta + np.array([0.0, 0.05, 0.0]), LAB)
    assert r1 < r0


def test_runtime_safe_modules_import_without_pybullet():
    import subprocess
    import sys

    code = ("import sys; sys.modules['pybullet'] = None\n"
            "import digfuzz.sim.kinematics, digfuzz.sim.config\n"
            "print(digfuzz.sim.kinematics.fk(digfuzz.sim.config.LAB.home))\n")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
