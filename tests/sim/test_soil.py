"""The FEE tool force, against an independent McKyes computation, in isolation and in the env."""

from __future__ import annotations

import math

import numpy as np
import pytest

from digfuzz.sim import soil
from digfuzz.sim.config import LAB
from digfuzz.sim.kinematics import ik

from .helpers import QUIET, hold, quiet_env


def mckyes(depth, alpha, width, s, q=0.0):
    """Reference FEE: brute-force beta over a fine grid, N factors written out from the formula."""
    beta = np.linspace(1e-3, math.pi / 2, 200001)
    d = math.cos(alpha + s.delta) + math.sin(alpha + s.delta) / np.tan(beta + s.phi)
    ng = np.where(d > 0, (1 / math.tan(alpha) + 1 / np.tan(beta)) / (2 * d), np.inf)
    k = np.argmin(ng)
    nc = (1 + (1 / np.tan(beta[k])) / np.tan(beta[k] + s.phi)) / d[k]
    nq = 2 * ng[k]
    na = (1 - (1 / math.tan(alpha)) / np.tan(beta[k] + s.phi)) / d[k]
    return width * (s.gamma * depth**2 * ng[k] + s.cohesion * depth * nc + q * depth * nq + s.adhesion * depth * na)


@pytest.mark.parametrize("preset", sorted(soil.PRESETS))
@pytest.mark.parametrize("alpha_deg", [30, 45, 60, 80])
def test_fee_magnitude_matches_the_formula(preset, alpha_deg):
    s = soil.PRESETS[preset]
    alpha = math.radians(alpha_deg)
    for depth, q in ((0.05, 0.0), (0.12, 3e3)):
        assert soil.fee_magnitude(depth, alpha, 0.4, s, q) == pytest.approx(mckyes(depth, alpha, 0.4, s, q), rel=0.01)


def test_reference_table_magnitudes():
    """Physics note 3.1: 20 t bucket w=1.2 m, d=0.3 m at alpha=45 deg."""
    expected = {"sandy_loam": 10.5e3, "loam": 13.0e3, "clay_loam": 16.7e3, "dry_sand": 2.6e3}
    for name, force in expected.items():
        assert soil.fee_magnitude(0.3, math.radians(45), 1.2, soil.PRESETS[name]) == pytest.approx(force, rel=0.02)


def test_tool_force_direction_and_smoothing():
    s = soil.PRESETS["loam"]
    # blade from tip up and back (+r) while the tip drags toward the machine (v_r < 0)
    f_r, f_z, alpha = soil.tool_force(0.1, -0.2, 0.0, 0.25, 0.4, 0.4, 0.0135, s, 0.0)
    assert alpha == pytest.approx(math.atan2(0.4, 0.25))
    p = soil.fee_magnitude(0.1, alpha, 0.4, s) * math.tanh(0.2 / s.v_t)
    assert f_r == pytest.approx(p * math.sin(alpha + s.delta))  # resists the motion: pushes outward
    assert f_z == pytest.approx(-p * math.cos(alpha + s.delta))
    slow = soil.tool_force(0.1, -1e-4, 0.0, 0.25, 0.4, 0.4, 0.0135, s, 0.0)[0]
    assert 0 < slow < 0.01 * f_r  # tanh smoothing: no force jump at standstill
    assert soil.tool_force(0.0, -0.2, 0.0, 0.25, 0.4, 0.4, 0.0135, s, 0.0)[:2] == (0.0, 0.0)


def test_env_applies_the_fee_force_at_the_tip():
    start = (0.0, *ik(1.9, -0.08, -2.0, LAB))
    with quiet_env(soil="clay_loam", initial_theta=start) as env:
        env.reset(0)
        hold(env, 30, joint_velocity=(0.0, 0.15, 0.0))
        c, body = env.client, env.robot.body
        state = c.getLinkState(body, 3, computeLinkVelocity=1, computeForwardKinematics=1)
        applied = env.info()["soil_force"]
        pivot, orn = np.asarray(state[4]), state[5]
        rot = np.array(c.getMatrixFromQuaternion(orn)).reshape(3, 3)
        tip = pivot + LAB.lengths[2] * rot[:, 0]
        v_tip = np.asarray(state[6]) + np.cross(np.asarray(state[7]), tip - np.asarray(state[0]))
        depth = env.world.ground.height(tip[0] - 0.03, tip[1]) - tip[2]
        blade = -LAB.lengths[2] * rot[:, 0]
        alpha = math.atan2(blade[2], blade[0])
        s = soil.PRESETS["clay_loam"]
        q = s.gamma * env.world.fill_volume / (LAB.bucket.width * LAB.lengths[2])
        p = mckyes(depth, alpha, LAB.bucket.width, s, q) * math.tanh(abs(v_tip[0]) / s.v_t)
        expected_r = p * math.sin(alpha + s.delta)
        assert v_tip[0] < -0.05 and depth > 0.05
        assert applied[0] == pytest.approx(expected_r, rel=0.01)


def test_digging_removes_soil_and_fills_the_bucket():
    start = (0.0, *ik(2.0, -0.1, -2.05, LAB))
    with quiet_env(soil="sandy_loam", initial_theta=start) as env:
        env.reset(0)
        ground_before = env.world.ground.h.copy()
        hold(env, 100, joint_velocity=(0.0, 0.2, 0.0))
        after = env.world.ground.h
        removed = float((ground_before - after).sum() * env.world.ground.cell * LAB.bucket.width)
        assert removed > 0.005
        assert env.observation.fill == pytest.approx(min(1.0, removed / LAB.bucket.capacity), rel=1e-6)
        assert (after <= ground_before).all()


def test_no_soil_means_no_force():
    start = (0.0, *ik(1.9, -0.08, -2.0, LAB))
    with quiet_env(soil=None, initial_theta=start, noise=QUIET) as env:
        env.reset(0)
        hold(env, 20, joint_velocity=(0.0, 0.15, 0.0))
        assert np.all(env.info()["soil_force"] == 0.0)


def test_digging_outside_the_profile_still_fills_the_bucket():
    start = (0.9, *ik(2.0, -0.1, -2.05, LAB))  # swung out of the dig corridor
    with quiet_env(soil="sandy_loam", initial_theta=start) as env:
        env.reset(0)
        before = env.world.ground.h.copy()
        hold(env, 60, joint_velocity=(0.0, 0.2, 0.0))
        assert env.observation.fill > 0.1
        assert np.array_equal(env.world.ground.h, before)  # the 1-D profile is the dig plane's only
