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
    enabled: bool = True

    @staticmethod
    def off() -> "NoiseConfig":
        return NoiseConfig(enabled=False)


def read_pressures(force: np.ndarray, machine: Machine, noise: NoiseConfig,
                   rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    p_head, p_rod = hydraulics.pressures(force, machine)
    if noise.enabled:
        sigma = machine.sensor_sigma_p if noise.pressure_sigma is None else noise.pressure_sigma
        p_head = p_head + rng.normal(0.0, sigma, 3)
        p_rod = p_rod + rng.normal(0.0, sigma, 3)
    # a transducer cannot read below zero; relief is the physical ceiling
    return np.clip(p_head, 0.0, machine.relief), np.clip(p_rod, 0.0, machine.relief)


def read_angles(q: np.ndarray, qd: np.ndarray, noise: NoiseConfig,
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    if not noise.enabled:
        return q.copy(), qd.copy()
    return q + rng.normal(0.0, noise.angle_sigma, 4), qd + rng.normal(0.0, noise.rate_sigma, 4)
