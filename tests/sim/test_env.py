"""Env contract: determinism, command sanitising and conversion, limits, ground truth."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from digfuzz.sim.config import LAB
from digfuzz.sim.env import Command, EnvConfig, ExcavatorEnv, Observation
from digfuzz.sim.planned import observation_hash
from digfuzz.sim.scene import ObstacleSpec

from .helpers import hold, quiet_env

TRACE_CODE = """
from digfuzz.sim.env import Command, ExcavatorEnv
from digfuzz.sim.planned import observation_hash
from digfuzz.sim.scenarios import load_scenario
env = load_scenario("S-c").make_env()
obs = [env.reset(seed=7)]
for k in range(120):
    obs.append(env.step(Command(joint_velocity=(-0.1, 0.3, 0.1 * (k % 3)), swing_velocity=0.0)))
print(observation_hash(obs))
"""


def trace_hash() -> str:
    scope: dict = {}
    lines = TRACE_CODE.replace("print(observation_hash(obs))", "result = observation_hash(obs)")
    exec(lines, scope)  # noqa: S102 - the same script as the subprocess runs
    return scope["result"]


def test_same_seed_gives_bit_identical_traces_in_process_and_in_a_fresh_process():
    first, second = trace_hash(), trace_hash()
    assert first == second
    fresh = subprocess.run([sys.executable, "-c", TRACE_CODE], check=True, capture_output=True, text=True)
    assert fresh.stdout.strip().splitlines()[-1] == first


def test_another_seed_changes_the_noise():
    with ExcavatorEnv(EnvConfig(soil=None)) as env:
        a = observation_hash([env.reset(1), env.step(Command())])
        b = observation_hash([env.reset(2), env.step(Command())])
        c = observation_hash([env.reset(1), env.step(Command())])
    assert a != b and a == c


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e300, -1e12])
def test_garbage_commands_never_produce_nan_state(bad):
    with ExcavatorEnv(EnvConfig(soil="clay_loam")) as env:
        env.reset(0)
        commands = [Command(cylinder_velocity=(bad, bad, bad), swing_torque=bad),
                    Command(joint_velocity=(bad, 0.1, bad), swing_velocity=bad),
                    Command(joint_velocity=(1e3, -1e3, 1e3), swing_velocity=1e3)]
        for cmd in commands:
            for _ in range(30):
                obs = env.step(cmd)
                for name in ("p_head", "p_rod", "theta", "theta_dot", "tip", "tip_rz"):
                    assert np.all(np.isfinite(getattr(obs, name))), name
                assert math.isfinite(obs.sonar_range) and 0.0 <= obs.fill <= 1.0
        q = obs.theta
        assert all(lo - 0.05 <= v <= hi + 0.05 for v, lo, hi in zip(q, LAB.joint_lower, LAB.joint_upper))


def test_nan_command_is_treated_as_zero():
    with quiet_env() as env:
        env.reset(0)
        a = hold(env, 20, cylinder_velocity=(math.nan, math.nan, math.nan))
        env.reset(0)
        b = hold(env, 20, cylinder_velocity=(0.0, 0.0, 0.0))
        assert np.array_equal(a.theta, b.theta)


def test_joint_velocity_command_is_followed_and_flow_limited():
    with quiet_env() as env:
        env.reset(0)
        obs = hold(env, 30, joint_velocity=(0.1, 0.0, -0.2))
        assert obs.theta_dot[1] == pytest.approx(0.1, rel=0.05)
        assert obs.theta_dot[3] == pytest.approx(-0.2, rel=0.05)
        obs = hold(env, 30, cylinder_velocity=(5.0, 0.0, 0.0))  # far beyond the pump
        v = obs.theta_dot[1] * env.arms[0]
        assert v == pytest.approx(LAB.cylinders[0].v_max, rel=0.05)


def test_swing_velocity_and_torque_limits():
    with quiet_env() as env:
        env.reset(0)
        obs = hold(env, 150, swing_velocity=0.3)
        assert obs.theta_dot[0] == pytest.approx(0.3, rel=0.03)
        obs = hold(env, 200, swing_velocity=99.0)
        assert obs.theta_dot[0] == pytest.approx(LAB.swing.speed_max, rel=0.03)
        hold(env, 1, swing_torque=1e9)
        assert env.robot.servo.swing_torque == LAB.swing.torque_max


def test_observation_is_frozen_and_tip_is_consistent():
    with quiet_env() as env:
        obs = env.reset(0)
        assert isinstance(obs, Observation)
        with pytest.raises(AttributeError):
            obs.t = 1.0  # type: ignore[misc]
        assert obs.tip_rz[0] == pytest.approx(math.hypot(obs.tip[0], obs.tip[1]))
        assert obs.tip_rz[1] == obs.tip[2]


def test_contacts_and_clearance_with_an_obstacle():
    board = ObstacleSpec(kind="board", name="wall", angle=0.5, radius=2.0, size=(1.0, 0.05, 1.5))
    with quiet_env(obstacles=(board,)) as env:
        env.reset(0)
        info = env.info()
        assert 0.2 < info["clearance"] < 1.5 and info["contacts"] == []
        for _ in range(300):
            env.step(Command(swing_velocity=0.5))
            if env.info()["contacts"]:
                break
        info = env.info()
        assert info["contacts"] == ["wall"]
        assert info["min_clearance"] < 1e-3 and info["contact_count"] >= 1  # touching (contact margin)


def test_step_before_reset_is_an_error():
    env = ExcavatorEnv(EnvConfig())
    with pytest.raises(RuntimeError):
        env.step(Command())
    env.close()


def test_physics_rate_must_divide():
    with pytest.raises(ValueError):
        ExcavatorEnv(EnvConfig(physics_hz=750, control_hz=100))


def test_the_20t_machine_holds_its_pose():
    with quiet_env(machine="20t") as env:
        env.reset(0)
        obs = hold(env, 100)
        assert np.all(np.abs(obs.theta_dot) < 1e-2)
        assert np.all(obs.p_head < env.machine.relief)


def test_truck_body_is_solid_and_the_dump_marker_is_not(tmp_path):
    truck = ObstacleSpec(kind="truck", name="truck", angle=0.9, radius=2.0, size=(1.2, 0.8, 0.5))
    target = ObstacleSpec(kind="target", name="dump", angle=0.2, radius=2.0, base_z=0.25)
    with quiet_env(obstacles=(truck, target)) as env:
        env.reset(0)
        truck_ids = env.world.obstacles[0][1]
        assert len(truck_ids) == 5  # floor and four walls
        hold(env, 60, swing_velocity=0.4)  # passes through the marker's place without a contact
        assert env.info()["contacts"] == []
        for _ in range(300):
            env.step(Command(swing_velocity=0.5))
            if env.info()["contacts"]:
                break
        assert env.info()["contacts"] == ["truck"]
        env.render_png(str(tmp_path / "cam.png"))
        assert (tmp_path / "cam.png").stat().st_size > 5_000


def test_two_envs_in_one_process_do_not_interfere():
    def run(envs):
        obs = {id(e): [e.reset(seed=3)] for e in envs}
        for k in range(40):
            for e in envs:
                obs[id(e)].append(e.step(Command(joint_velocity=(0.1, 0.2 * (k % 2), -0.1))))
        return [observation_hash(obs[id(e)]) for e in envs]

    cfg = EnvConfig(soil="loam")
    with ExcavatorEnv(cfg) as alone:
        (single,) = run([alone])
    with ExcavatorEnv(cfg) as a, ExcavatorEnv(cfg) as b:
        assert run([a, b]) == [single, single]
