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


def read_sensors(force, q, qd, machine: Machine, noise: NoiseConfig, sigma,
                 rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pressures from the actuator forces plus angles and rates, with one seeded noise draw.

    `sigma`: sigma_vector's 14 values (an array or a list). Plain floats element by element
    (the same roundings as the vector form, exact + sigma z, then the clip): it runs every
    control step."""
    p_head, p_rod = hydraulics.pressure_lists(force, machine)
    exact = [*p_head, *p_rod, *map(float, q), *map(float, qd)]
    if len(exact) != 14:
        raise ValueError(f"read_sensors needs 3 forces and 4 angles and rates, got {len(exact)} values")
    if noise.enabled:
        z = rng.standard_normal(14).tolist()
        noisy = [e + s * w for e, s, w in zip(exact, sigma.tolist() if isinstance(sigma, np.ndarray) else sigma, z)]
    else:
        noisy = exact
    # a transducer cannot read below zero; relief is the physical ceiling (np.clip's order:
    # NaN and -0.0 pass the lower bound untouched)
    relief, scale = machine.relief, noise.pressure_scale
    p = []
    for v in noisy[:6]:
        v = 0.0 if v < 0.0 else v
        v = relief if v > relief else v
        p.append(v * scale if scale != 1.0 else v)
    return np.array(p[:3]), np.array(p[3:]), np.array(noisy[6:10]), np.array(noisy[10:])
