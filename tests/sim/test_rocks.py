"""Breakable anchors: release at the breakout force, never for a too-hard rock, carry in the bucket."""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pybullet
import pytest
from pybullet_utils import bullet_client

from digfuzz.sim.config import LAB
from digfuzz.sim.kinematics import ik
from digfuzz.sim.rocks import Rock, RockSpec, effective_pull, passive_coefficient

from .helpers import hold, quiet_env


@contextlib.contextmanager
def one_rock(spec: RockSpec, lateral: float = 1.0, dt: float = 1e-3):
    """(client, rock, dt) in a bare world: gravity, no ground, a far-away dummy robot body."""
    c = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
    try:
        c.setGravity(0, 0, -9.81)
        c.setTimeStep(dt)
        dummy = c.createMultiBody(0.0, c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[0.1] * 3),
                                  basePosition=[5, 5, 5])
        yield c, Rock(c, spec, dummy, 0, lateral), dt
    finally:
        c.disconnect()


def pull_until_free(breakout: float, direction=(0.0, 0.0, 1.0), rate=2e5, f_max=3e5, lateral=1.0):
    """Ramp an external pull on an anchored rock; return the force at release (or None)."""
    with one_rock(RockSpec(position=(1.0, 0.0, -0.3), breakout=breakout), lateral) as (c, rock, dt):
        u = np.asarray(direction, dtype=float)
        u /= np.linalg.norm(u)
        f = 0.0
        while f < f_max:
            f += rate * dt
            rock.physics_step(dt, surface_z=0.0)
            if rock.freed:
                return f
            c.applyExternalForce(rock.body, -1, (f * u).tolist(), list(rock.spec.position), pybullet.WORLD_FRAME)
            c.stepSimulation()
        return None


@pytest.mark.parametrize("breakout", [2e3, 8e3, 40e3])
def test_rock_lets_go_at_its_breakout_force(breakout):
    released = pull_until_free(breakout, rate=breakout)  # 1 s ramp of uplift to the breakout force
    assert released == pytest.approx(breakout, rel=0.05)


@pytest.mark.parametrize("direction", [(1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0)])
def test_a_sideways_or_downward_shove_needs_k_p_times_more(direction):
    k_p = passive_coefficient(math.radians(35.0))
    released = pull_until_free(2e3, direction=direction, rate=2e3 * k_p, lateral=k_p)
    assert released == pytest.approx(2e3 * k_p, rel=0.05)


def test_effective_pull_weighs_the_direction():
    assert effective_pull(0.0, 0.0, 100.0, 4.0) == pytest.approx(100.0)
    assert effective_pull(400.0, 0.0, 0.0, 4.0) == pytest.approx(100.0)
    assert effective_pull(300.0, 0.0, 100.0, 3.0) == pytest.approx(math.hypot(100.0, 100.0))
    assert passive_coefficient(math.radians(35.0)) == pytest.approx(3.69, rel=1e-3)


def test_anchor_reads_the_pull_not_the_weight():
    # a 24 kg rock: if the anchor felt its weight too, it would let go ~235 N early
    assert pull_until_free(500.0, rate=500.0) == pytest.approx(500.0, rel=0.05)


def test_too_hard_rock_never_lets_go():
    assert pull_until_free(math.inf, f_max=2e5) is None


def test_loose_rock_is_carried_out_in_the_bucket():
    start = (0.0, *ik(1.8, 0.3, -3.3, LAB))  # curled, mouth up, above ground
    with quiet_env(initial_theta=start) as env:
        env.reset(0)
        pivot, rot = env.world.bucket_pose()
    spot = pivot + rot @ np.array([0.15, 0.0, -0.08])  # inside the cavity
    rock = RockSpec(shape="sphere", size=(0.12, 0.12, 0.12), position=tuple(spot), breakout=0.0)
    with quiet_env(initial_theta=start, rocks=(rock,)) as env:
        env.reset(0)
        hold(env, 50)
        z0 = env.info()["rocks"][0]["position"][2]
        hold(env, 150, joint_velocity=(0.25, 0.0, 0.0), swing_velocity=0.3)  # boom up while swinging
        info = env.info()["rocks"][0]
        assert info["in_bucket"]
        assert info["position"][2] > z0 + 0.15


def test_a_freed_rock_in_the_soil_moves_only_while_pushed():
    """A stone just broken loose, kicked sideways at 1 m/s while buried, stops within a few cm
    (it has soil to push aside); above the ground the same kick carries it much farther."""

    def travel(depth):
        with one_rock(RockSpec(position=(1.0, 0.0, depth), breakout=0.0)) as (c, rock, dt):
            c.resetBaseVelocity(rock.body, [1.0, 0.0, 0.0])
            for _ in range(300):
                rock.physics_step(dt, surface_z=0.0)
                c.stepSimulation()
            return abs(rock.position()[0] - 1.0)

    assert travel(-0.3) < 0.03
    assert travel(0.5) > 0.25
