"""The fast physics mode (the default): pybullet velocity motors set from the cylinder servo law
once per control step, physics substeps in C. Checked against the hand calculation, against
relief, and against the reference mode (the servo in Python on every 1 kHz physics step).
The closed-loop comparison over seeds is the table in docs/simulator.md
(`benchmarks/bench_sim.py --validate`)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pybullet
import pytest
from pybullet_utils import bullet_client

from digfuzz.sim import hydraulics
from digfuzz.sim.config import LAB, MACHINES
from digfuzz.sim.env import Command, EnvConfig, ExcavatorEnv
from digfuzz.sim.kinematics import fk, ik
from digfuzz.sim.planned import run_scenario
from digfuzz.sim.rocks import RockSpec
from digfuzz.sim.scenarios import load_scenario
from digfuzz.sim.scene import ObstacleSpec

from .helpers import gravity_torques, hold, quiet_env

POSES = {
    "lab": [None, (0.0, *ik(2.1, -0.1, -2.05, LAB)), (0.0, *ik(1.8, 0.3, -3.3, LAB)), (0.4, 0.1, 1.9, 0.6)],
    "20t": [None, (0.0, *ik(7.0, -0.3, -2.0, MACHINES["20t"]))],
}


def hand_pressures(env) -> list[tuple[str, float]]:
    """(side, pressure) per cylinder from gravity torque / moment arm / area (test_hydraulics)."""
    machine = env.machine
    tau_g = gravity_torques(env)
    arms = env.robot.moment_arms(env.robot.joint_state()[0])
    out = []
    for i, cyl in enumerate(machine.cylinders):
        force = -tau_g[i] / arms[i]  # the cylinder holds the load against gravity
        if force >= 0:
            out.append(("head", (force + machine.p_back * cyl.area_rod) / cyl.area_head))
        else:
            out.append(("rod", (machine.p_back * cyl.area_head - force) / cyl.area_rod))
    return out


def test_fast_is_the_default_and_reference_stays_selectable():
    assert EnvConfig().physics == "fast"
    with quiet_env() as env:
        env.reset(0)
        assert env.robot.fast and env.substeps == 1 and env.inner == 5  # one Python step, 5 in C
    with quiet_env(physics="reference") as env:
        env.reset(0)
        assert not env.robot.fast and env.substeps == 10 and env.inner == 1
    with pytest.raises(ValueError, match="physics"):
        ExcavatorEnv(EnvConfig(physics="turbo"))


@pytest.mark.parametrize("fast_hz", [500, 1000])
@pytest.mark.parametrize("machine, theta", [(m, t) for m, poses in POSES.items() for t in poses])
def test_static_pressures_are_the_hand_calculation(machine, theta, fast_hz):
    with quiet_env(machine=machine, initial_theta=theta, fast_physics_hz=fast_hz) as env:
        env.reset(0)
        obs = hold(env, 100)
        for i, (side, expected) in enumerate(hand_pressures(env)):
            got = obs.p_head[i] if side == "head" else obs.p_rod[i]
            assert got == pytest.approx(expected, rel=0.05), env.machine.cylinders[i].name
        assert np.all(np.abs(obs.theta_dot) < 1e-3)


@pytest.mark.parametrize("fast_hz", [500, 1000])
def test_arm_stalls_at_relief_against_an_immovable_rock(fast_hz):
    rock = RockSpec(shape="box", size=(0.2, 0.5, 0.2), position=(1.2, 0.0, -0.05))
    with quiet_env(rocks=(rock,), initial_theta=(0.0, 0.25, 1.35, 1.2), fast_physics_hz=fast_hz) as env:
        env.reset(0)
        obs = hold(env, 150, joint_velocity=(0.0, 0.4, 0.0))  # arm in, into the rock
        info = env.info()
        assert obs.p_head[1] == pytest.approx(LAB.relief, rel=0.05)
        assert info["stalled"][1] and not info["stalled"][0]
        assert abs(obs.theta_dot[2]) < 0.01
        push, _ = hydraulics.force_limits(LAB.cylinders[1], LAB.relief, LAB.p_back)
        assert info["cyl_force"][1] <= push * (1 + 1e-9)
        assert not info["rocks"][0]["freed"]


def test_boom_pressing_down_on_a_carton_stalls_the_rod_side_at_relief():
    theta = (0.0, *ik(1.9, 0.35, -2.0, LAB))
    r, z, _ = fk(theta, LAB)
    carton = ObstacleSpec(kind="carton", name="box", angle=0.0, radius=r, size=(0.5, 0.6, 0.25))
    for physics in ("fast", "reference"):
        with quiet_env(obstacles=(carton,), initial_theta=theta, physics=physics) as env:
            env.reset(0)
            obs = hold(env, 200, joint_velocity=(-0.15, 0.0, 0.0))  # boom down onto the carton
            info = env.info()
            assert info["contacts"] == ["box"], physics
            assert obs.p_rod[0] == pytest.approx(LAB.relief, rel=0.05), physics
            assert info["stalled"][0], physics
            assert abs(obs.theta_dot[1]) < 0.01, physics


def _contact_ramp(physics: str) -> np.ndarray:
    rock = RockSpec(shape="box", size=(0.2, 0.5, 0.2), position=(1.2, 0.0, -0.05))
    with quiet_env(rocks=(rock,), initial_theta=(0.0, 0.25, 1.35, 1.2), physics=physics) as env:
        env.reset(0)
        return np.array([env.step(Command(joint_velocity=(0.0, 0.4, 0.0))).p_head[1] for _ in range(150)])


def test_pressure_rise_on_contact_follows_the_reference():
    """What the rules read on meeting a stone: the rise from contact to relief (the oil column
    ramp k v_cmd) and the 50 ms pressure change, within 15 % of the reference mode."""
    # from tick 10 on: the reference's first reading carries the arm's start-up acceleration
    fast, ref = _contact_ramp("fast")[10:], _contact_ramp("reference")[10:]

    def crossing(p, level):
        return int(np.argmax(p > level))

    for level in (5e6, 10e6, 20e6):
        assert abs(crossing(fast, level) - crossing(ref, level)) <= 2, level  # ticks (10 ms)
    k = crossing(ref, 2e6)
    rise_ref, rise_fast = ref[k + 5] - ref[k], fast[k + 5] - fast[k]
    assert rise_fast == pytest.approx(rise_ref, rel=0.15)


def test_commands_are_followed_with_the_reference_servo_response():
    with quiet_env() as fast_env, quiet_env(physics="reference") as ref_env:
        fast_env.reset(0)
        ref_env.reset(0)
        for env in (fast_env, ref_env):
            obs = hold(env, 30, joint_velocity=(0.1, 0.0, -0.2))
            assert obs.theta_dot[1] == pytest.approx(0.1, rel=0.05)
            assert obs.theta_dot[3] == pytest.approx(-0.2, rel=0.05)
        # a step command: the boom moves off with the servo's lag, not with a jump; the fast
        # mode is at most one control step behind the reference
        for env in (fast_env, ref_env):
            env.reset(0)
        start = fast_env.observation.theta[1]
        ref_prev = 0.0
        for k in range(1, 8):
            a = fast_env.step(Command(joint_velocity=(0.1, 0.0, 0.0))).theta[1] - start
            b = ref_env.step(Command(joint_velocity=(0.1, 0.0, 0.0))).theta[1] - start
            assert ref_prev <= a <= b + 1e-5, k
            assert a < 0.1 * 0.01 * k  # behind the command
            ref_prev = b


def test_soil_tip_torques_are_what_the_cylinders_carry():
    """World._tip_torques (J^T f) against pybullet: a force at the tip changes each cylinder's
    motor force by -torque / moment arm."""
    with quiet_env() as env:
        env.reset(0)
        hold(env, 30)
        before = list(env.robot._fbar)
        world, c, body = env.world, env.client, env.robot.body
        f_r, f_z = 2000.0, -3000.0

        def push(states, dt):
            q = [s[0] for s in states]
            r, z, _ = fk(q, env.machine)
            c.applyExternalForce(body, 3, [f_r * math.cos(q[0]), f_r * math.sin(q[0]), f_z],
                                 [r * math.cos(q[0]), r * math.sin(q[0]), z], pybullet.WORLD_FRAME)
            return None

        world.before_physics_step = push
        hold(env, 30)
        q = list(env._q)
        tau = world._tip_torques(q, f_r, f_z)
        arms = env.robot.moment_arms(q)
        for i in range(3):
            assert env.robot._fbar[i] - before[i] == pytest.approx(-tau[i] / arms[i], rel=0.01, abs=20.0)


def test_pybullet_reports_motor_torque_and_contact_force_per_whole_step():
    """What the fast mode relies on: with numSubSteps n, a VELOCITY_CONTROL motor's force limit
    is n x the given force and getJointState / getContactPoints report 1/n of the substep's force
    (impulse over the whole step); getConstraintState and external forces are per substep."""
    for n in (1, 5, 10):
        c = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        try:
            c.setGravity(0, 0, -9.81)
            c.setPhysicsEngineParameter(fixedTimeStep=1e-3 * n, numSubSteps=n)
            floor = c.createMultiBody(0, c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[1, 1, 0.1]),
                                      basePosition=[0, 0, -0.1])
            box = c.createMultiBody(10.0, c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[0.1] * 3),
                                    basePosition=[0, 0, 0.1])
            for _ in range(200 // n):
                c.stepSimulation()
            assert sum(p[9] for p in c.getContactPoints(box, floor)) * n == pytest.approx(98.1, rel=1e-3)
        finally:
            c.disconnect()
    with quiet_env() as env:  # the lab boom held by its motor: reported torque x substeps = gravity
        env.reset(0)
        hold(env, 20)
        tau = env.client.getJointState(env.robot.body, 1)[3]
        assert tau * env.inner == pytest.approx(-gravity_torques(env)[0], rel=0.01)


def test_scripted_dig_under_the_s_c_rock_matches_the_reference():
    s = load_scenario("S-c")
    deep = replace(s, dig=replace(s.dig, depth=0.28))
    rocks = {}
    for physics in ("fast", "reference"):
        trace = run_scenario(replace(deep, env_config=replace(deep.env_config, physics=physics)))
        rocks[physics] = trace["final_info"]["rocks"][0]
    fast, ref = rocks["fast"], rocks["reference"]
    assert fast["freed"] and fast["in_bucket"] and ref["freed"] and ref["in_bucket"]
    assert fast["displacement"] == pytest.approx(ref["displacement"], rel=0.1)
    assert fast["breakout"] <= fast["peak_anchor_force"] <= 1.05 * fast["breakout"]


def test_scripted_cut_reads_the_reference_pressures():
    """S-a, scripted: the arm pressure in the cut, its 50 ms changes (what rule 2 reads) and the
    fill, fast against reference."""
    out = {}
    for physics in ("fast", "reference"):
        s = load_scenario("S-a")
        trace = run_scenario(replace(s, env_config=replace(s.env_config, physics=physics)))
        cut = np.abs(trace["soil_force"][:, 0]) > 100.0
        p3 = trace["p_head"][:, 1]
        out[physics] = (p3[cut].mean(), np.percentile(p3[cut], 95), trace["fill"].max(),
                        np.percentile(np.abs(p3[5:] - p3[:-5])[cut[5:]], 99))
    (mean_f, p95_f, fill_f, dp_f), (mean_r, p95_r, fill_r, dp_r) = out["fast"], out["reference"]
    assert mean_f == pytest.approx(mean_r, rel=0.05)
    assert p95_f == pytest.approx(p95_r, rel=0.05)
    assert fill_f == pytest.approx(fill_r, abs=0.05)
    assert dp_f < 1.5e6  # a clean cut never reads like meeting a stone (+1.5-4 MPa in 50 ms)
