"""Pressure and angle sensors: exact values from the simulation plus seeded Gaussian noise."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import hydraulics
from .config import Machine


@dataclass(frozen=True)
class NoiseConfig:
    pressure_sigma: float | None = None  # Pa; None = the machine's sensor_sigma_p
    angle_sigma: float = 1.0e-3  # rad, encoder noise [assumption]
    rate_sigma: float = 5.0e-3  # rad/s [assumption]
    # gain error of every pressure transducer: 1.05 reads 5 % high (a calibration fault)
    pressure_scale: float = 1.0
    enabled: bool = True

    @staticmethod
    def off() -> "NoiseConfig":
        return NoiseConfig(enabled=False)


def sigma_vector(machine: Machine, noise: NoiseConfig) -> np.ndarray:
    """Noise sigma for the 14 readings (p_head[3], p_rod[3], theta[4], theta_dot[4])."""
    sp = machine.sensor_sigma_p if noise.pressure_sigma is None else noise.pressure_sigma
    return np.array([sp] * 6 + [noise.angle_sigma] * 4 + [noise.rate_sigma] * 4)


def read_sensors(force: np.ndarray, q, qd, machine: Machine, noise: NoiseConfig, sigma: np.ndarray,
                 rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pressures from the actuator forces plus angles and rates, with one seeded noise draw."""
    p_head, p_rod = hydraulics.pressures(force, machine)
    exact = np.concatenate([p_head, p_rod, q, qd])
    noisy = exact + sigma * rng.standard_normal(14) if noise.enabled else exact
    # a transducer cannot read below zero; relief is the physical ceiling
    p = np.clip(noisy[:6], 0.0, machine.relief)
    if noise.pressure_scale != 1.0:
        p = p * noise.pressure_scale
    return p[:3], p[3:], noisy[6:10], noisy[10:]
