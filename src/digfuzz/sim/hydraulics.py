"""Cylinder geometry (triangle law), force limits, pressures and the servo-valve force law.

All functions are pure over floats/arrays; the servo state (the valve's reference extension) is
passed in and returned explicitly.
"""

from __future__ import annotations

import math

import numpy as np

from .config import Cylinder, Machine


def pin_angle(cyl: Cylinder, theta_j: float, theta_lo: float) -> float:
    return cyl.gamma_lo + cyl.ratio * (theta_j - theta_lo)


def cylinder_length(cyl: Cylinder, theta_j: float, theta_lo: float) -> float:
    g = pin_angle(cyl, theta_j, theta_lo)
    return math.sqrt(cyl.a**2 + cyl.b**2 - 2.0 * cyl.a * cyl.b * math.cos(g))


def moment_arm(cyl: Cylinder, theta_j: float, theta_lo: float) -> float:
    """r = dL/dtheta (m): joint torque = cylinder force * r, cylinder speed = r * joint rate."""
    g = pin_angle(cyl, theta_j, theta_lo)
    return cyl.ratio * cyl.a * cyl.b * math.sin(g) / cylinder_length(cyl, theta_j, theta_lo)


def force_limits(cyl: Cylinder, relief: float, p_back: float) -> tuple[float, float]:
    """(max push, max pull) magnitudes in N: relief on one side, back pressure on the other."""
    push = relief * cyl.area_head - p_back * cyl.area_rod
    pull = relief * cyl.area_rod - p_back * cyl.area_head
    return push, pull


def pressures(force: np.ndarray, machine: Machine) -> tuple[np.ndarray, np.ndarray]:
    """Head and rod pressures (Pa) that produce the net cylinder forces `force` (3,)."""
    a_h = np.array([c.area_head for c in machine.cylinders])
    a_r = np.array([c.area_rod for c in machine.cylinders])
    pb = machine.p_back
    p_head = np.where(force >= 0.0, (force + pb * a_r) / a_h, pb)
    p_rod = np.where(force >= 0.0, pb, (pb * a_h - force) / a_r)
    return np.clip(p_head, 0.0, machine.relief), np.clip(p_rod, 0.0, machine.relief)


def servo_force(v_cmd: float, v: float, err: float, k_p: float, k_v: float,
                limits: tuple[float, float]) -> tuple[float, float, bool]:
    """Valve + oil column as a stiff spring-damper toward the integrated flow reference.

    `err` = reference extension minus actual extension (m). Returns (force, new err clipped for
    anti-windup, stalled). The force saturates at the relief force: then the cylinder stalls.
    """
    f = k_p * err + k_v * (v_cmd - v)
    push, pull = limits
    stalled = f > push or f < -pull
    f = min(max(f, -pull), push)
    if stalled:  # anti-windup: keep the reference just at the relief-force boundary
        err = (f - k_v * (v_cmd - v)) / k_p
    return f, err, stalled


def joint_torque_limits(theta, machine: Machine) -> list[tuple[float, float]]:
    """(max positive, max negative) joint torque magnitudes of boom, arm, bucket at theta (full 4)."""
    out = []
    for j, cyl in enumerate(machine.cylinders):
        r = moment_arm(cyl, theta[j + 1], machine.joint_lower[j + 1])
        push, pull = force_limits(cyl, machine.relief, machine.p_back)
        out.append((push * r, pull * r))
    return out


def max_tip_force(theta, machine: Machine, direction=(-1.0, 0.0)) -> float:
    """Largest static tip force (N) along `direction` (unit, in r-z) that relief allows at theta.

    tau = J^T F for the tip (r, z) rows of the Jacobian; each joint's torque limit caps |F|.
    Gravity is ignored (it is small beside relief on the lab rig).
    """
    from .kinematics import jacobian  # local: kinematics imports nothing of ours but config

    jac = jacobian(theta, machine)[:2]
    tau_per_newton = jac.T @ np.asarray(direction, dtype=float)
    best = math.inf
    for t, (pos, neg) in zip(tau_per_newton, joint_torque_limits(theta, machine)):
        if abs(t) > 1e-9:
            best = min(best, (pos if t > 0 else neg) / abs(t))
    return best
