"""Tip targets to boom/arm/bucket joint velocities, through the simulator's inverse
kinematics (pure numpy, ``digfuzz.sim.kinematics``). Rows are solved one by one: the
batch is a handful of machines and the IK is closed form.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..sim import kinematics as kin
from ..sim.config import LAB, Machine


@dataclass(frozen=True)
class ArmConfig:
    machine: Machine = LAB
    k_track: float = 6.0  # 1/s, joint-space tracking gain
    omega_max: float = 0.8  # rad/s, per joint
    margin: float = 0.02  # rad, keep the targets this far inside the joint limits

    @functools.cached_property
    def limits(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(lo, hi) of th2..th4, ``margin`` inside the joint limits (computed once)."""
        lo = np.array(self.machine.joint_lower[1:]) + self.margin
        hi = np.array(self.machine.joint_upper[1:]) - self.margin
        return tuple(lo.tolist()), tuple(hi.tolist())


# pitch offsets tried, nearest first, when the wanted pitch puts a joint past its limit
_PITCH_OFFSETS = np.concatenate([[0.0], np.repeat(np.arange(0.1, 1.55, 0.1), 2) * np.tile([1, -1], 15)])
_OFFSETS = _PITCH_OFFSETS.tolist()  # the same numbers as Python floats (pitch + off alike)


def _solve(r: float, z: float, pitch: float, cfg: ArmConfig, free_pitch: bool):
    """`solve` as a tuple of floats (or None), for the per-row loop."""
    (l2, l3, l4), (h2, h3, h4) = cfg.limits
    machine = cfg.machine
    for off in (_OFFSETS if free_pitch else _OFFSETS[:1]):
        sol = kin.ik_or_none(r, z, pitch + off, machine)
        if sol is not None and l2 <= sol[0] <= h2 and l3 <= sol[1] <= h3 and l4 <= sol[2] <= h4:
            return sol
    return None


def solve(r: float, z: float, pitch: float, cfg: ArmConfig, free_pitch: bool):
    """Joints for the tip at (r, z): with the wanted pitch if that is within the joint limits,
    else (``free_pitch``) with the nearest pitch that is. None if there is none."""
    sol = _solve(r, z, pitch, cfg, free_pitch)
    return None if sol is None else np.asarray(sol)


def joint_targets(rzp: np.ndarray, fallback: np.ndarray, cfg: ArmConfig,
                  free_pitch: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) tip targets (r, z, pitch) -> ((N, 3) joint targets th2..th4, (N,) reachable).
    The tip position wins over the bucket pitch (``free_pitch``); a target that no pitch
    makes reachable, or a non-finite one, keeps the row's ``fallback`` joints."""
    out = np.array(fallback, dtype=float, copy=True)
    ok = np.zeros(len(rzp), dtype=bool)
    isfinite = math.isfinite
    for i, (r, z, p) in enumerate(np.asarray(rzp, float).tolist()):
        if not (isfinite(r) and isfinite(z) and isfinite(p)):
            continue
        sol = _solve(r, z, p, cfg, free_pitch)
        if sol is not None:
            out[i] = sol
            ok[i] = True
    return out, ok


def tip_of(theta: np.ndarray, machine: Machine) -> np.ndarray:
    """(N, 4) joints -> (N, 3) (r, z, pitch)."""
    return np.array([kin.fk(t, machine) for t in theta])


def track(theta: np.ndarray, target: np.ndarray, target_rate: np.ndarray, cfg: ArmConfig):
    """(N, 3) joint velocities: feed-forward of the target's rate plus a P term; NaN -> 0
    and saturation at omega_max (what clip(nan_to_num(omega)) gives, without its wrappers:
    ±inf saturate either way)."""
    omega = target_rate + cfg.k_track * (target - theta)
    omega = np.where(np.isnan(omega), 0.0, omega)
    return np.minimum(np.maximum(omega, -cfg.omega_max), cfg.omega_max)
