"""Artificial potential field baseline for the swing (Khatib 1986), for comparison with
the paper's variable impedance (transport.impedance_torque has the same signature).

    tau = -Kp (theta - theta_d) - Cv (omega - omega_d) + tau_rep
    tau_rep = -direction * eta (1/d - 1/rho0) / d^2 * l      for d < rho0, else 0

The attraction keeps its free-space stiffness everywhere; the repulsion grows like 1/d^2,
so the bucket stops where the two balance (tune eta so that this is near dd). Unlike the
impedance scheme it amplifies sonar noise near the obstacle.
"""

from __future__ import annotations

import numpy as np

D_MIN = 1e-3  # m, keeps 1/d^2 finite; the safety layer stops the machine long before


def repulsive_force(d, eta: float, rho0: float):
    """Khatib's repulsion magnitude eta (1/d - 1/rho0) / d^2 inside rho0 (N, normal)."""
    d = np.asarray(d, dtype=float)
    inside = np.isfinite(d) & (d < rho0)
    dc = np.maximum(np.where(inside, d, rho0), D_MIN)
    return np.where(inside, eta * (1.0 / dc - 1.0 / rho0) / dc**2, 0.0)


def apf_torque(theta, omega, theta_d, omega_d, lever, d, direction, cfg):
    """Returns (tau, trace) like transport.impedance_torque; ``cfg`` a TransportConfig."""
    rep = repulsive_force(d, cfg.apf_eta, cfg.apf_rho0)
    tau_rep = -direction * rep * lever
    tau_att = -cfg.kp * (theta - theta_d) - cfg.cv * (omega - omega_d)
    tau = np.clip(tau_att + tau_rep, -cfg.tau_max, cfg.tau_max)
    ones = np.ones_like(np.asarray(theta, dtype=float))
    return tau, {"sigma": ones, "tau_r": 0.0 * ones, "tau_surface": tau_rep}
