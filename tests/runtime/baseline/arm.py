"""Tip targets to boom/arm/bucket joint velocities, through the simulator's inverse
kinematics (pure numpy, ``digfuzz.sim.kinematics``). Rows are solved one by one: the
batch is a handful of machines and the IK is closed form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from digfuzz.sim import kinematics as kin
from digfuzz.sim.config import LAB, Machine


@dataclass(frozen=True)
class ArmConfig:
    machine: Machine = LAB
    k_track: float = 6.0  # 1/s, joint-space tracking gain
    omega_max: float = 0.8  # rad/s, per joint
    margin: float = 0.02  # rad, keep the targets this far inside the joint limits


# pitch offsets tried, nearest first, when the wanted pitch puts a joint past its limit
_PITCH_OFFSETS = np.concatenate([[0.0], np.repeat(np.arange(0.1, 1.55, 0.1), 2) * np.tile([1, -1], 15)])


def solve(r: float, z: float, pitch: float, cfg: ArmConfig, free_pitch: bool):
    """Joints for the tip at (r, z): with the wanted pitch if that is within the joint limits,
    else (``free_pitch``) with the nearest pitch that is. None if there is none."""
    lo = np.array(cfg.machine.joint_lower[1:]) + cfg.margin
    hi = np.array(cfg.machine.joint_upper[1:]) - cfg.margin
    for off in (_PITCH_OFFSETS if free_pitch else _PITCH_OFFSETS[:1]):
        sol = kin.ik_or_none(r, z, pitch + off, cfg.machine)
        if sol is not None and np.all(np.asarray(sol) >= lo) and np.all(np.asarray(sol) <= hi):
            return np.asarray(sol)
    return None


def joint_targets(rzp: np.ndarray, fallback: np.ndarray, cfg: ArmConfig,
                  free_pitch: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) tip targets (r, z, pitch) -> ((N, 3) joint targets th2..th4, (N,) reachable).
    The tip position wins over the bucket pitch (``free_pitch``); a target that no pitch
    makes reachable, or a non-finite one, keeps the row's ``fallback`` joints."""
    out = np.array(fallback, dtype=float, copy=True)
    ok = np.zeros(len(rzp), dtype=bool)
    for i, (r, z, p) in enumerate(rzp):
        if not np.all(np.isfinite((r, z, p))):
            continue
        sol = solve(float(r), float(z), float(p), cfg, free_pitch)
        if sol is not None:
            out[i] = sol
            ok[i] = True
    return out, ok


def tip_of(theta: np.ndarray, machine: Machine) -> np.ndarray:
    """(N, 4) joints -> (N, 3) (r, z, pitch)."""
    return np.array([kin.fk(t, machine) for t in theta])


def track(theta: np.ndarray, target: np.ndarray, target_rate: np.ndarray, cfg: ArmConfig):
    """(N, 3) joint velocities: feed-forward of the target's rate plus a P term."""
    omega = target_rate + cfg.k_track * (target - theta)
    return np.clip(np.nan_to_num(omega), -cfg.omega_max, cfg.omega_max)
