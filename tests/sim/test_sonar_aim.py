"""The array's aim: a chord-aimed beam stays over the annulus its transducer sweeps, so an
obstacle inside the transducer's own radius on the swing path is seen; a tangent beam drifts
outward and misses it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from digfuzz.sim.env import EnvConfig, ExcavatorEnv
from digfuzz.sim.scene import ObstacleSpec
from digfuzz.sim.config import get_machine
from digfuzz.sim.sonar import LOOK_AHEAD, SonarConfig, look_ahead, sensor_frames

from .helpers import QUIET, exact_sonar, hold


def _boresight_radii(origin, cfg, s):
    rot = sensor_frames(np.array([origin]), 0.0, cfg)[0]
    points = np.asarray(origin)[None, :2] + s[:, None] * rot[:2, 0][None, :]
    return np.hypot(points[:, 0], points[:, 1])


@pytest.mark.parametrize("radius, look_ahead", [(1.9, 1.0), (2.3, 1.0), (6.5, 3.0), (1.2, 0.5)])
def test_chord_boresight_stays_inside_the_swept_annulus(radius, look_ahead):
    cfg = SonarConfig(aim="chord", look_ahead=look_ahead)
    origin = (radius, 0.2, 0.5)
    r_t = math.hypot(radius, 0.2)
    turn = look_ahead / r_t
    chord = 2 * r_t * math.sin(turn / 2)
    s = np.linspace(0.0, chord, 201)
    radii = _boresight_radii(origin, cfg, s)
    assert radii.max() == pytest.approx(r_t, abs=1e-9)  # back on its own circle at the far end
    assert radii[-1] == pytest.approx(r_t, abs=1e-9)
    assert radii.min() == pytest.approx(r_t * math.cos(turn / 2), rel=1e-4)


def test_tangent_boresight_only_moves_outward():
    cfg = SonarConfig(aim="tangent")
    radii = _boresight_radii((1.9, 0.2, 0.5), cfg, np.linspace(0.0, 1.0, 101))
    assert np.all(np.diff(radii) > 0)


def test_frames_are_rotations_with_a_horizontal_boresight():
    origins = np.array([[1.9, 0.2, 0.4], [2.3, 0.2, 0.5], [-1.0, 1.5, 0.3]])
    for aim in ("chord", "tangent"):
        frames = sensor_frames(origins, 0.3, SonarConfig(aim=aim, look_ahead=1.0))
        assert frames.shape == (3, 3, 3)
        for rot in frames:
            assert rot.T @ rot == pytest.approx(np.eye(3), abs=1e-12)
            assert rot[2, 0] == 0.0


def test_unknown_aim_is_an_error():
    with pytest.raises(ValueError, match="aim"):
        sensor_frames(np.zeros((1, 3)) + 1.0, 0.0, SonarConfig(aim="forward"))
    with pytest.raises(ValueError, match="look_ahead"):
        sensor_frames(np.zeros((1, 3)) + 1.0, 0.0, SonarConfig(aim="chord"))


def test_look_ahead_follows_the_machine_unless_set():
    assert look_ahead(SonarConfig(), get_machine("lab")) == LOOK_AHEAD
    big = get_machine("20t")
    assert look_ahead(SonarConfig(), big) == pytest.approx(LOOK_AHEAD * sum(big.lengths) / 2.85)
    assert look_ahead(SonarConfig(look_ahead=0.7), big) == 0.7


def _inner_post_env(aim: str) -> tuple[ExcavatorEnv, float]:
    """A 6 cm block on the swing path 0.5 m of arc ahead of the innermost transducer, its outer
    face 3 cm inside that transducer's radius (where the bucket's tip corner passes)."""
    sonar = exact_sonar(aim=aim)
    probe = ExcavatorEnv(EnvConfig(noise=QUIET, soil=None, sonar=sonar))
    probe.reset(0)
    origins = probe.sonar_origins()
    probe.close()
    inner = origins[np.argmin(np.hypot(origins[:, 0], origins[:, 1]))]
    r_t = math.hypot(inner[0], inner[1])
    half = 0.03
    angle = math.atan2(inner[1], inner[0]) + 0.5 / r_t
    post = ObstacleSpec(kind="carton", angle=angle, radius=r_t - 0.03 - half,
                        size=(2 * half, 2 * half, 2 * half), base_z=inner[2] - half)
    return ExcavatorEnv(EnvConfig(noise=QUIET, soil=None, sonar=sonar, obstacles=(post,))), 0.5


def test_chord_aim_sees_a_block_inside_the_transducer_radius_that_the_tangent_misses():
    with _inner_post_env("tangent")[0] as env:
        env.reset(0)
        assert not hold(env, 10).sonar_valid
    env, arc = _inner_post_env("chord")
    with env:
        env.reset(0)
        obs = hold(env, 10)
        assert obs.sonar_valid
        # the near face is a little nearer than the arc to the block's centre line
        assert arc - 0.1 < obs.sonar_range < arc
