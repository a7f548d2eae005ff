"""Cylinder geometry (triangle law), force limits, pressures and the tip force relief allows.

Pure functions over floats/arrays. The servo-valve force law itself runs inside
`Excavator.physics_step` (inlined there: it executes every physics step).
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


def pressures(force, machine: Machine) -> tuple[np.ndarray, np.ndarray]:
    """Head and rod pressures (Pa) that produce the net cylinder forces `force` (3,).

    Pushing: the rod side sits at back pressure; pulling: the head side does. Clipped at relief.
    """
    head, rod = pressure_lists(force, machine)
    return np.array(head), np.array(rod)


def pressure_lists(force, machine: Machine) -> tuple[list[float], list[float]]:
    """`pressures` as plain lists of floats (the sensors' per-tick path)."""
    pb, relief = machine.p_back, machine.relief
    head, rod = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    for i, cyl in enumerate(machine.cylinders):
        f = float(force[i])
        if f >= 0.0:
            h, r = (f + pb * cyl.area_rod) / cyl.area_head, pb
        else:
            h, r = pb, (pb * cyl.area_head - f) / cyl.area_rod
        head[i] = min(max(h, 0.0), relief)
        rod[i] = min(max(r, 0.0), relief)
    return head, rod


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
