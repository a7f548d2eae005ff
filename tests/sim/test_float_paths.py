"""The simulator's per-tick paths on plain floats give the vector forms' results to the last bit.

Each float path (sensors, ground cut, sonar cast, McKyes search) is compared with the numpy
formulation it stands for, on random inputs including the edge values where numpy's clip and
Python's comparisons could part ways (-0.0, NaN, values past the bounds).
"""

from __future__ import annotations

import math

import numpy as np
import pybullet

from digfuzz.sim import soil
from digfuzz.sim.config import get_machine
from digfuzz.sim.env import EnvConfig, ExcavatorEnv
from digfuzz.sim.hydraulics import pressures
from digfuzz.sim.scene import ObstacleSpec
from digfuzz.sim.sensors import NoiseConfig, read_sensors, sigma_vector
from digfuzz.sim.sonar import SonarConfig, boresights, cast, sensor_frames, true_range

from .helpers import QUIET, hold

LAB = get_machine("lab")
EDGES = (0.0, -0.0, math.nan, 1e9, -1e9)


def bits(values) -> bytes:
    return np.asarray(values, dtype=np.float64).tobytes()


def vector_sensors(force, q, qd, machine, noise, sigma, rng):
    """read_sensors as whole-array numpy operations."""
    p_head, p_rod = pressures(force, machine)
    exact = np.concatenate([p_head, p_rod, q, qd])
    noisy = exact + sigma * rng.standard_normal(14) if noise.enabled else exact
    p = np.clip(noisy[:6], 0.0, machine.relief)
    if noise.pressure_scale != 1.0:
        p = p * noise.pressure_scale
    return p[:3], p[3:], noisy[6:10], noisy[10:]


def test_read_sensors_matches_the_vector_form():
    rng = np.random.default_rng(7)
    for k in range(400):
        noise = NoiseConfig(enabled=k % 3 != 0, pressure_scale=1.05 if k % 4 == 0 else 1.0,
                            pressure_sigma=float(rng.choice([1e5, 1e7])))
        sigma = sigma_vector(LAB, noise)
        force = rng.normal(scale=3e4, size=3)
        q, qd = rng.normal(size=4), rng.normal(size=4)
        if k % 5 == 0:
            force[k % 3] = EDGES[k % len(EDGES)]
            q[k % 4] = EDGES[(k + 1) % len(EDGES)]
        seed = int(rng.integers(1 << 30))
        got = read_sensors(force, list(q), list(qd), LAB, noise, sigma, np.random.default_rng(seed))
        want = vector_sensors(force, q, qd, LAB, noise, sigma, np.random.default_rng(seed))
        assert [bits(g) for g in got] == [bits(w) for w in want]


def vector_cut(ground: soil.Ground, x_from, x_to, z, width) -> float:
    """Ground.cut as numpy slices (the corridor check left out: y = 0)."""
    i0, i1 = sorted((ground.index(x_from), ground.index(x_to)))
    i0, i1 = max(i0, 0), min(i1, ground.h.size - 1)
    if i1 < i0:
        return 0.0
    seg = ground.h[i0:i1 + 1]
    removed = np.clip(seg - z, 0.0, None)
    ground.h[i0:i1 + 1] = seg - removed
    return float(removed.sum() * ground.cell * width)


def test_ground_cut_matches_the_vector_form():
    rng = np.random.default_rng(3)
    for k in range(3000):
        ground, ref = soil.Ground(1.0, 0.3 / 45, 1.0), soil.Ground(1.0, 0.3 / 45, 1.0)
        ground.h[:] = rng.normal(scale=0.05, size=ground.h.size) * (rng.random(ground.h.size) < 0.6)
        ground.h[rng.random(ground.h.size) < 0.1] = -0.0
        ref.h[:] = ground.h
        x0 = rng.uniform(-1.1, 1.1)
        x1 = x0 + rng.normal(scale=0.01 if k % 2 else 0.05)
        z = (rng.normal(scale=0.05), 0.0, -0.0, math.nan)[k % 4]
        got = ground.cut(x0, x1, z, 0.0, 0.3)
        assert bits(got) == bits(vector_cut(ref, x0, x1, z, 0.3))
        assert ground.h.tobytes() == ref.h.tobytes()


def test_cast_matches_true_range_on_its_frames():
    """The float cast against true_range with sensor_frames, the board seen and not seen."""
    board = ObstacleSpec(kind="board", angle=0.5, radius=2.0, size=(2.0, 0.05, 2.0))
    rng = np.random.default_rng(5)
    with ExcavatorEnv(EnvConfig(noise=QUIET, soil=None, obstacles=(board,))) as env:
        env.reset(0)
        sonar, body, seen = env.sonar, env.robot.body, 0
        for aim in ("chord", "tangent"):
            cfg = SonarConfig(aim=aim, look_ahead=1.0)
            for _ in range(60):
                swing = float(rng.uniform(-math.pi, math.pi))
                at = swing + rng.normal(scale=0.1, size=3)
                origins = np.column_stack([1.6 * np.cos(at), 1.6 * np.sin(at), rng.uniform(0.0, 0.6, 3)]).tolist()
                want = true_range(env.client, np.array(origins), sensor_frames(np.array(origins), swing, cfg),
                                  sonar.dirs, cfg, body)
                got = cast(env.client, origins, boresights(origins, swing, cfg), sonar._dirs, cfg, body)
                assert got == want
                seen += want is not None
        assert 0 < seen < 120  # both branches ran


def test_sonar_sees_a_body_added_after_reset():
    """No body but the machine: the cast is skipped; a board created later is cast at again."""
    with ExcavatorEnv(EnvConfig(noise=QUIET, soil=None, sonar=SonarConfig(aim="tangent"))) as env:
        env.reset(0)
        hold(env, 10)
        assert env.sonar.truth is None
        origin = env.sonar_origin()
        wall = env.client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[2.0, 0.05, 2.0])
        env.client.createMultiBody(0.0, wall, -1, basePosition=[origin[0], origin[1] + 1.05, origin[2]])
        hold(env, 10)
        assert abs(env.sonar.truth - 1.0) < 0.01


def direct_factors(alpha_mrad: int, phi: float, delta: float):
    """The McKyes search with every table computed afresh."""
    alpha = alpha_mrad * 1e-3
    beta = np.linspace(math.radians(1.0), math.pi / 2 - 1e-3, 4000)
    cot_a = 1.0 / math.tan(alpha)
    cot_b = 1.0 / np.tan(beta)
    cot_bp = 1.0 / np.tan(np.minimum(beta + phi, math.pi - 1e-6))
    d = math.cos(alpha + delta) + math.sin(alpha + delta) * cot_bp
    ng = np.where(d > 1e-9, (cot_a + cot_b) / (2.0 * np.where(d > 1e-9, d, 1.0)), np.inf)
    k = int(np.argmin(ng))
    nc = (1.0 + cot_b[k] * cot_bp[k]) / d[k]
    na = (1.0 - cot_a * cot_bp[k]) / d[k]
    return float(ng[k]), float(nc), float(2.0 * ng[k]), float(na), float(beta[k])


def test_mckyes_factors_match_the_direct_search():
    for preset in soil.PRESETS.values():
        for alpha_mrad in range(350, 1571, 97):
            got = soil._n_factors_cached(alpha_mrad, preset.phi, preset.delta)
            assert bits(got) == bits(direct_factors(alpha_mrad, preset.phi, preset.delta))
