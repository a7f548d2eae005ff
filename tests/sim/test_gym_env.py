"""gymnasium conventions (`ExcavatorGymEnv`), `Command`'s either/or checks, `scenario.make_env()`."""

from __future__ import annotations

import ast
import math
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from digfuzz.sim import ENV_ID
from digfuzz.sim.env import Command, EnvConfig, ExcavatorEnv
from digfuzz.sim.gym_env import ExcavatorGymEnv, joint_speed_limits, observation_dict
from digfuzz.sim.scenarios import load_scenario, make_env
from digfuzz.sim.scene import ObstacleSpec
from digfuzz.sim.sensors import NoiseConfig

# check_env's advice that does not fit a physical test bed: velocities are unbounded, actions in rad/s
EXPECTED_WARNINGS = ("symmetric and normalized space", "infinity", "not having a spec")


def same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def checked(env) -> list[str]:
    """check_env's warnings other than the expected ones."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    return [str(w.message) for w in caught if not any(e in str(w.message) for e in EXPECTED_WARNINGS)]


def test_check_env_passes_on_a_constructed_env_with_rendering():
    with ExcavatorGymEnv(render_mode="rgb_array") as env:
        assert checked(env.unwrapped) == []
        env.reset(seed=0)
        image = env.render()
    assert image.shape == (240, 320, 3) and image.dtype == np.uint8 and image.std() > 0


def test_registered_id_makes_the_env_and_check_env_passes_with_its_spec():
    made = gymnasium.make(ENV_ID, scenario="T-1")
    try:
        assert made.spec.id == ENV_ID and isinstance(made.unwrapped, ExcavatorGymEnv)
        assert checked(made.unwrapped) == []  # with a spec: also each render mode and close twice
    finally:
        made.close()
    lazy = gymnasium.make(f"digfuzz.sim.gym_env:{ENV_ID}")
    lazy.close()


def test_same_seed_same_first_observation_as_the_closed_loops_reset():
    cfg = EnvConfig(soil="loam")
    with ExcavatorGymEnv(config=cfg) as env, ExcavatorEnv(cfg) as plain:
        first, info = env.reset(seed=11)
        again, _ = env.reset(seed=11)
        assert same(first, again) and info["seed"] == 11
        assert same(first, observation_dict(plain.reset(seed=11)))
        action = np.array([0.2, 0.1, -0.3, 0.4])
        stepped = env.step(action)[0]
        assert same(stepped, observation_dict(plain.step(Command(swing_velocity=0.2,
                                                                 joint_velocity=(0.1, -0.3, 0.4)))))


def test_seed_none_keeps_the_generator():
    with ExcavatorGymEnv(config=EnvConfig(soil=None)) as env:
        seeded, _ = env.reset(seed=5)
        rng = env.np_random
        follow, info = env.reset()  # the stream goes on: not a repeat of seed 5
        assert not same(seeded, follow) and info["seed"] != 5
        assert env.np_random is not rng
        follow_2, _ = env.reset()
        assert not same(follow, follow_2)
        env.reset(seed=5)
        assert same(env.reset()[0], follow)  # reproducible from the seeded reset on
    with ExcavatorGymEnv(config=EnvConfig(soil=None)) as fresh:
        obs, info = fresh.reset()  # never seeded: OS entropy
        assert obs in fresh.observation_space and isinstance(info["seed"], int)


def test_step_tuple_types_and_spaces_contain_a_random_rollout():
    with ExcavatorGymEnv("S-c") as env:
        env.action_space.seed(3)
        obs, info = env.reset(seed=3)
        assert obs in env.observation_space and isinstance(info, dict)
        for _ in range(40):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            assert obs in env.observation_space, obs
            assert type(reward) is float and reward == 0.0
            assert type(terminated) is bool and type(truncated) is bool and not (terminated or truncated)
            assert {"tip", "cyl_force", "rocks", "contacts", "sonar_true_range"} <= info.keys()
        assert obs["t"][0] == pytest.approx(0.40)


def test_actions_are_clipped_to_the_box_and_must_have_four_entries():
    with ExcavatorGymEnv(config=EnvConfig(soil=None, noise=NoiseConfig.off())) as env:
        env.reset(seed=0)
        fast = env.step(np.array([50.0, 0.0, 0.0, 0.0]))[0]
        env.reset(seed=0)
        limit = env.step(env.action_space.high * np.array([1.0, 0.0, 0.0, 0.0]))[0]
        assert same(fast, limit)
        with pytest.raises(ValueError, match="shape"):
            env.step(np.zeros(3))


def test_truncated_at_max_episode_time_from_options():
    with ExcavatorGymEnv(config=EnvConfig(soil=None), max_episode_time=1.0) as env:
        env.reset(seed=0, options={"max_episode_time": 0.05})
        flags = [env.step(np.zeros(4))[3] for _ in range(5)]
        assert flags == [False] * 4 + [True]
        with pytest.raises(ValueError, match="max_episode_time"):
            env.reset(options={"max_episode_time": -1})


def test_terminated_when_the_machine_touches_an_obstacle():
    board = ObstacleSpec(kind="board", name="wall", angle=0.35, radius=2.0, size=(1.0, 0.05, 1.5))
    with ExcavatorGymEnv(config=EnvConfig(soil=None, obstacles=(board,))) as env:
        env.reset(seed=0)
        for _ in range(200):
            _, _, terminated, _, info = env.step(np.array([0.5, 0.0, 0.0, 0.0]))
            if terminated:
                break
        assert terminated and info["contacts"] == ["wall"]


def test_a_reward_function_is_called_with_obs_action_info():
    seen = []

    def reward(obs, action, info):
        seen.append((obs["fill"][0], action.copy(), info["t"]))
        return 2.5

    with ExcavatorGymEnv(config=EnvConfig(soil=None), reward_fn=reward) as env:
        env.reset(seed=0)
        assert env.step(np.array([0.1, 0.0, 0.0, 0.0]))[1] == 2.5
    assert len(seen) == 1 and seen[0][1][0] == 0.1


def test_reset_options_switch_scenario_and_jitter():
    with ExcavatorGymEnv("S-a") as env:
        env.reset(seed=0, options={"scenario": "S-c", "jitter_seed": 4})
        assert env.sim.config == load_scenario("S-c", jitter_seed=4).env_config
        env.reset(seed=0, options={"jitter_seed": 5})  # the current scenario, another jitter draw
        assert env.sim.config == load_scenario("S-c", jitter_seed=5).env_config
        sim = env.sim
        env.reset(seed=0)  # the setting is kept
        assert env.sim is sim
        with pytest.raises(ValueError, match="unknown reset options"):
            env.reset(options={"scenaro": "S-a"})
    with ExcavatorGymEnv(config=EnvConfig(machine="20t", soil=None)) as big:
        with pytest.raises(ValueError, match="other spaces"):
            big.reset(options={"scenario": "S-a"})  # a lab scenario
        with pytest.raises(ValueError, match="needs a scenario"):
            big.reset(options={"jitter_seed": 1})


def test_action_table_in_the_docstring_matches_the_machines():
    doc = ExcavatorGymEnv.__doc__
    rows = [line.split("|") for line in doc.splitlines() if line.strip().startswith("| 0 ")
            or line.strip()[:4] in ("| 1 ", "| 2 ", "| 3 ")][:4]
    lab, big = joint_speed_limits("lab"), joint_speed_limits("20t")
    for i, row in enumerate(rows):
        for text, value in ((row[5], lab[i]), (row[6], big[i])):
            digits = len(text.strip().split(".")[1])
            assert float(text) == pytest.approx(round(value, digits)), (i, text, value)


# --- Command: either/or and lengths checked at construction ---------------------------------------
@pytest.mark.parametrize("kw, match", [
    ({"cylinder_velocity": (0.0, 0.0, 0.0), "joint_velocity": (0.0, 0.0, 0.0)}, "not both"),
    ({"swing_torque": 1.0, "swing_velocity": 0.0}, "not both"),
    ({"joint_velocity": (0.1, 0.2)}, "3 values"),
    ({"cylinder_velocity": [0.1, 0.2, 0.3, 0.4]}, "3 values"),
    ({"joint_velocity": 0.1}, "3 values"),
    ({"joint_velocity": np.zeros((1, 3))}, "3 values"),
    ({"swing_velocity": (0.1, 0.2)}, "one number"),
])
def test_command_rejects_both_of_a_pair_and_wrong_lengths(kw, match):
    with pytest.raises(ValueError, match=match):
        Command(**kw)


@pytest.mark.parametrize("kw", [{"joint_velocity": ("a", 0.0, 0.0)}, {"swing_torque": "1"},
                                {"swing_velocity": None, "swing_torque": object()}])
def test_command_rejects_non_numbers(kw):
    with pytest.raises(TypeError, match="number"):
        Command(**kw)


def test_command_accepted_forms_are_stored_as_floats():
    cmd = Command(joint_velocity=np.array([1, 2, 3]), swing_velocity=np.float32(0.5))
    assert cmd.joint_velocity == (1.0, 2.0, 3.0) and type(cmd.swing_velocity) is float
    assert hash(cmd) == hash(Command(joint_velocity=(1.0, 2.0, 3.0), swing_velocity=0.5))
    nan = Command(cylinder_velocity=[math.nan] * 3, swing_torque=math.inf)  # read as 0 by step()
    assert math.isnan(nan.cylinder_velocity[0]) and nan.swing_torque == math.inf
    assert Command() == Command(None, None, None, None)


# --- scenarios build envs; env.py does not import scenarios ---------------------------------------
def test_scenario_make_env_and_no_import_circle():
    s = load_scenario("T-2")
    with s.make_env() as env:
        assert env.config == s.env_config
    with make_env("S-c", jitter_seed=2, noise=NoiseConfig.off()) as env:
        assert env.config.rocks == load_scenario("S-c", jitter_seed=2).env_config.rocks
        assert not env.config.noise.enabled
    with pytest.raises(ValueError, match="jitter_seed"):
        make_env(s, jitter_seed=1)
    assert not hasattr(ExcavatorEnv, "from_scenario")
    tree = ast.parse(Path(sys.modules[ExcavatorEnv.__module__].__file__).read_text(encoding="utf-8"))
    imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert "scenarios" not in imported and "digfuzz.sim.scenarios" not in imported


def test_importing_digfuzz_sim_loads_neither_gymnasium_nor_pybullet():
    code = ("import sys, digfuzz.sim as s\n"
            "print('before', 'gymnasium' in sys.modules, 'pybullet' in sys.modules)\n"
            "s.ExcavatorGymEnv\n"
            "print('after', 'gymnasium' in sys.modules, s.ENV_ID in __import__('gymnasium').registry)\n")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    marked = [line.split() for line in out.splitlines() if line.startswith(("before", "after"))]
    assert marked == [["before", "False", "False"], ["after", "True", "True"]]
