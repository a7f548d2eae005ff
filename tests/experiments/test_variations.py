"""The wider-range variations change exactly what they name, in the units they state."""

from __future__ import annotations

import pytest

from digfuzz.experiments.variations import VARIATIONS, WIDER, Variation, get_variation
from digfuzz.sim.config import get_machine
from digfuzz.sim.scenarios import load_scenario
from digfuzz.sim.soil import PRESETS


def test_stone_moves_along_the_path_and_in_depth_only():
    base = load_scenario("S-d", jitter_seed=3)
    moved = get_variation("stone-along-10cm").apply(base)
    (x0, y0, z0), (x1, y1, z1) = base.env_config.rocks[0].position, moved.env_config.rocks[0].position
    assert (x1 - x0, y1 - y0, z1 - z0) == pytest.approx((0.10, 0.0, 0.0))  # nearer the start
    deeper = get_variation("stone-deeper-5cm").apply(base).env_config.rocks[0].position
    assert (deeper[0] - x0, deeper[2] - z0) == pytest.approx((0.0, -0.05))
    assert moved.dig == base.dig and moved.env_config.noise == base.env_config.noise


def test_stone_variations_do_not_apply_without_a_stone():
    s_a = load_scenario("S-a", jitter_seed=0)
    assert not get_variation("stone-along+10cm").applies_to(s_a)
    assert get_variation("noise-x2").applies_to(s_a)


def test_noise_and_pressure_gain():
    base = load_scenario("S-c", jitter_seed=1)
    lab = get_machine("lab")
    noisy = get_variation("noise-x2").apply(base).env_config
    assert noisy.noise.pressure_sigma == pytest.approx(2 * lab.sensor_sigma_p)
    assert noisy.noise.angle_sigma == pytest.approx(2 * base.env_config.noise.angle_sigma)
    assert noisy.sonar.sigma0 == pytest.approx(2 * base.env_config.sonar.sigma0)
    assert noisy.noise.pressure_scale == 1.0
    biased = get_variation("pressure+5%").apply(base).env_config
    assert biased.noise.pressure_scale == pytest.approx(1.05)
    assert biased.noise.pressure_sigma == pytest.approx(lab.sensor_sigma_p)


def test_soil_preset_replaces_the_jittered_scales():
    base = load_scenario("S-b", jitter_seed=2)
    cfg = get_variation("soil-clay_loam").apply(base).env_config
    assert cfg.soil == "clay_loam" and cfg.soil_overrides == ()


def test_every_preset_has_a_variation_and_names_are_unique():
    assert {f"soil-{p}" for p in PRESETS} <= set(VARIATIONS)
    assert len(VARIATIONS) == len(WIDER)


def test_bad_variations_are_errors():
    with pytest.raises(ValueError, match="unknown variation"):
        get_variation("stone-left")
    with pytest.raises(ValueError, match="unknown soil"):
        Variation("x", soil="marsh")
    with pytest.raises(ValueError, match="pressure_scale"):
        Variation("x", pressure_scale=0.0)


def test_pressure_gain_scales_the_reading():
    import numpy as np

    from digfuzz.sim.sensors import NoiseConfig, read_sensors, sigma_vector

    lab = get_machine("lab")
    force = np.array([2.0e4, -1.0e4, 5.0e3])
    q, qd = np.zeros(4), np.zeros(4)
    rng = np.random.default_rng(0)
    exact = NoiseConfig.off()
    high = NoiseConfig(enabled=False, pressure_scale=1.05)
    ph0, pr0, _, _ = read_sensors(force, q, qd, lab, exact, sigma_vector(lab, exact), rng)
    ph1, pr1, _, _ = read_sensors(force, q, qd, lab, high, sigma_vector(lab, high), rng)
    assert np.allclose(ph1, 1.05 * ph0) and np.allclose(pr1, 1.05 * pr0)
