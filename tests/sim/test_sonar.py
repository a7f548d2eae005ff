"""Ultrasonic sensor: range to a board, noise level, incidence rejection, latency, fault modes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from digfuzz.sim.env import EnvConfig, ExcavatorEnv
from digfuzz.sim.scene import ObstacleSpec
from digfuzz.sim.sonar import SonarConfig, corrupt, default_offset, transducer_offsets

from .helpers import QUIET, exact_sonar, hold


def facing(**kw) -> SonarConfig:
    """An exact sonar whose boresight is the plain tangent: these tests place boards square to it."""
    return exact_sonar(aim="tangent", **kw)


def board_env(sonar: SonarConfig, gap: float = 1.2, yaw: float = 0.0) -> ExcavatorEnv:
    """A board facing the sensor squarely, `gap` m ahead of it along +y (theta1 = 0)."""
    probe = ExcavatorEnv(EnvConfig(noise=QUIET, soil=None, sonar=sonar))
    probe.reset(0)
    origin = probe.sonar_origin()
    probe.close()
    y = origin[1] + gap + 0.009
    board = ObstacleSpec(kind="board", angle=math.atan2(y, origin[0]), radius=math.hypot(origin[0], y),
                         size=(2.0, 0.018, 1.5), yaw=yaw)
    return ExcavatorEnv(EnvConfig(noise=QUIET, soil=None, sonar=sonar, obstacles=(board,)))


def board_distance(env) -> float:
    """Exact range to the board's near face: the nearest point inside the cone is on the axis."""
    spec = env.config.obstacles[0]
    board_y = spec.radius * math.sin(spec.angle) - spec.size[1] / 2
    return board_y - env.sonar_origin()[1]


def readings(env, n: int):
    out = []
    for _ in range(n):
        obs = env.step(_zero())
        out.append((obs.sonar_range, obs.sonar_valid))
    return out


def _zero():
    from digfuzz.sim.env import Command

    return Command()


def test_exact_sonar_reads_the_board_distance():
    with board_env(facing()) as env:
        env.reset(0)
        hold(env, 20)
        d = board_distance(env)
        assert 0.5 < d < 3.5
        assert env.info()["sonar_true_range"] == pytest.approx(d, abs=0.01)
        assert env.observation.sonar_valid


def test_noisy_sonar_reads_the_board_within_three_sigma():
    cfg = SonarConfig(aim="tangent")
    with board_env(cfg) as env:
        env.reset(0)
        hold(env, 20)
        d = board_distance(env)
        sigma = cfg.sigma0 + cfg.sigma_rel * d
        values = np.array([r for r, ok in readings(env, 100) if ok])
        assert values.size >= 95
        assert np.all(np.abs(values - d) < 3 * sigma + 0.01)  # + the cone's geometric spread
        assert abs(values.mean() - d) < 0.01
        assert values.std() == pytest.approx(sigma, rel=0.4)


def test_nothing_in_range_is_no_echo():
    with ExcavatorEnv(EnvConfig(noise=QUIET, soil=None, sonar=facing())) as env:
        env.reset(0)
        obs = hold(env, 10)
        assert not obs.sonar_valid and obs.sonar_range == env.config.sonar.max_range


def test_oblique_board_is_rejected_by_the_incidence_limit():
    cfg = facing(half_angle=math.radians(3.0), incidence_limit=math.radians(10.0))
    with board_env(cfg, yaw=math.radians(30.0)) as env:
        env.reset(0)
        assert not hold(env, 10).sonar_valid
    with board_env(cfg, yaw=math.radians(5.0)) as env:  # same place, nearly square: echoes
        env.reset(0)
        assert hold(env, 10).sonar_valid


def test_reading_lags_one_sonar_cycle():
    cfg = facing(rate_hz=20.0)
    with board_env(cfg) as env:
        env.reset(0)
        obs = hold(env, 30)  # first readings settled
        truth_before = env.info()["sonar_true_range"]
        seen = []
        from digfuzz.sim.env import Command

        for _ in range(15):
            obs = env.step(Command(swing_velocity=0.3))
            seen.append((obs.sonar_range, env.info()["sonar_true_range"]))
        # every reported value equals the truth of the previous sonar cycle, never the current one
        ranges = [r for r, _ in seen]
        truths = [t for _, t in seen]
        assert ranges[0] == pytest.approx(truth_before, abs=1e-9)
        changes = [i for i in range(1, len(truths)) if truths[i] != truths[i - 1]]
        assert changes
        for i in changes[1:]:
            assert ranges[i] == pytest.approx(truths[i - 1], abs=1e-9)


def test_dropout_fault_reads_max_range_and_invalid():
    cfg = facing(dropout=0.10, rate_hz=100.0)
    with board_env(cfg) as env:
        env.reset(0)
        out = readings(env, 600)[2:]
        invalid = [r for r, ok in out if not ok]
        assert 0.06 < len(invalid) / len(out) < 0.14
        assert all(r == cfg.max_range for r in invalid)


def test_phantom_echo_fault_reports_valid_wrong_ranges():
    cfg = facing(phantom=1.0, rate_hz=100.0)
    with ExcavatorEnv(EnvConfig(noise=QUIET, soil=None, sonar=cfg)) as env:  # nothing there
        env.reset(0)
        out = readings(env, 50)[2:]
        assert all(ok for _, ok in out)
        assert len({round(r, 6) for r, _ in out}) > 40


def test_bias_fault_shifts_the_reading():
    with board_env(facing(bias=0.10)) as env:
        env.reset(0)
        obs = hold(env, 20)
        assert obs.sonar_range == pytest.approx(env.info()["sonar_true_range"] + 0.10, abs=1e-9)


def test_corrupt_always_draws_the_same_randoms():
    a, b = np.random.default_rng(1), np.random.default_rng(1)
    corrupt(None, SonarConfig(dropout=0.5), a)
    corrupt(1.0, SonarConfig(), b)
    assert a.random() == b.random()


def post_env(sonar: SonarConfig, gap: float = 0.8) -> tuple[ExcavatorEnv, float]:
    """A small block `gap` m ahead (+y) of the transducer farthest from the reference one, so
    the reference transducer's cone passes beside it; returns the env and the true range."""
    probe = ExcavatorEnv(EnvConfig(noise=QUIET, soil=None, sonar=SonarConfig(aim="tangent")))
    probe.reset(0)
    origins = probe.sonar_origins()
    probe.close()
    far = origins[np.argmax(np.linalg.norm(origins[:, [0, 2]] - origins[0, [0, 2]], axis=1))]
    half = 0.03
    y = far[1] + gap + half
    post = ObstacleSpec(kind="carton", angle=math.atan2(y, far[0]), radius=math.hypot(far[0], y),
                        size=(2 * half, 2 * half, 2 * half), base_z=far[2] - half)
    return ExcavatorEnv(EnvConfig(noise=QUIET, soil=None, sonar=sonar, obstacles=(post,))), gap


def test_transducer_array_spans_the_bucket_and_shares_one_facing():
    with ExcavatorEnv(EnvConfig(noise=QUIET, soil=None)) as env:
        env.reset(0)
        offsets = np.array(transducer_offsets(env.config.sonar, env.machine))
        assert tuple(offsets[0]) == pytest.approx(default_offset(env.config.sonar, env.machine))
        assert len(offsets) >= 3 and np.ptp(offsets[:, 1]) == 0.0 and np.ptp(offsets[:, 2]) == 0.0
        lk = env.machine.lengths[2]
        assert offsets[:, 0].min() <= 0.2 * lk and offsets[:, 0].max() >= 0.85 * lk
        assert env.sonar_origins().shape == (len(offsets), 3)


def test_array_sees_a_narrow_block_that_one_transducer_misses():
    single, gap = post_env(facing(n_transducers=1))
    with single as env:
        env.reset(0)
        assert not hold(env, 10).sonar_valid  # outside the single 7.5 deg cone
    array, gap = post_env(facing())
    with array as env:
        env.reset(0)
        obs = hold(env, 10)
        assert obs.sonar_valid and obs.sonar_range == pytest.approx(gap, abs=0.01)
