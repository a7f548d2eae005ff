"""Planar forward/inverse kinematics of the boom-arm-bucket chain in the dig plane.

Pure numpy (no pybullet) so controllers can plan in tip space. Conventions (docs/sim-api.md):
absolute link angles counter-clockwise from +r are boom = th2, arm = th2 - th3,
bucket pitch = th2 - th3 - th4; th3 > 0 is the only arm branch used.
"""

from __future__ import annotations

import math

import numpy as np

from .config import LAB, Machine


_FLAT = (list, tuple)


def _planar(theta) -> tuple[float, float, float]:
    """Accept (th2, th3, th4) or the full (th1..th4)."""
    kind = type(theta)
    if (kind in _FLAT or kind is np.ndarray and theta.ndim == 1) and len(theta) in (3, 4):
        try:  # the per-step callers: no array round trip
            return float(theta[-3]), float(theta[-2]), float(theta[-1])
        except TypeError:
            pass
    t = np.asarray(theta, dtype=float).ravel()
    if t.size == 4:
        t = t[1:]
    if t.size != 3:
        raise ValueError(f"theta needs 3 or 4 angles, got {t.size}")
    return float(t[0]), float(t[1]), float(t[2])


def link_angles(theta) -> tuple[float, float, float]:
    th2, th3, th4 = _planar(theta)
    return th2, th2 - th3, th2 - th3 - th4


def fk(theta, machine: Machine = LAB) -> tuple[float, float, float]:
    """(r, z, pitch) of the bucket tip for joint angles theta."""
    r0, z0 = machine.boom_pivot
    lb, la, lk = machine.lengths
    pb, pa, pk = link_angles(theta)
    r = r0 + lb * math.cos(pb) + la * math.cos(pa) + lk * math.cos(pk)
    z = z0 + lb * math.sin(pb) + la * math.sin(pa) + lk * math.sin(pk)
    return r, z, pk


def joint_points(theta, machine: Machine = LAB) -> np.ndarray:
    """(4, 2) array of (r, z): boom pivot, arm pivot, bucket pivot, tip."""
    r0, z0 = machine.boom_pivot
    pts = [np.array([r0, z0])]
    for length, angle in zip(machine.lengths, link_angles(theta)):
        pts.append(pts[-1] + length * np.array([math.cos(angle), math.sin(angle)]))
    return np.stack(pts)


def ik_or_none(r: float, z: float, pitch: float, machine: Machine = LAB):
    """(th2, th3, th4) placing the tip at (r, z) with bucket pitch, or None if out of reach."""
    r0, z0 = machine.boom_pivot
    lb, la, lk = machine.lengths
    wr = r - lk * math.cos(pitch) - r0
    wz = z - lk * math.sin(pitch) - z0
    d2 = wr * wr + wz * wz
    c3 = (d2 - lb * lb - la * la) / (2.0 * lb * la)
    if not -1.0 <= c3 <= 1.0 or not all(map(math.isfinite, (r, z, pitch))):
        return None
    th3 = math.acos(c3)  # the folded-down arm branch, th3 >= 0
    th2 = math.atan2(wz, wr) + math.atan2(la * math.sin(th3), lb + la * math.cos(th3))
    th4 = th2 - th3 - pitch
    mid = 0.5 * (machine.joint_lower[3] + machine.joint_upper[3])
    th4 -= 2.0 * math.pi * round((th4 - mid) / (2.0 * math.pi))  # pitch is an angle: pick the turn
    return th2, th3, th4


def ik(r: float, z: float, pitch: float, machine: Machine = LAB) -> tuple[float, float, float]:
    sol = ik_or_none(r, z, pitch, machine)
    if sol is None:
        raise ValueError(f"tip target r={r:.3f} z={z:.3f} pitch={pitch:.3f} is out of reach")
    return sol


def within_limits(theta, machine: Machine = LAB) -> bool:
    t = _planar(theta)
    return all(lo <= v <= hi for v, lo, hi in zip(t, machine.joint_lower[1:], machine.joint_upper[1:]))


def jacobian(theta, machine: Machine = LAB) -> np.ndarray:
    """3x3 d(r, z, pitch)/d(th2, th3, th4)."""
    lb, la, lk = machine.lengths
    pb, pa, pk = link_angles(theta)
    # d(angle_i)/d(th_j): boom (1,0,0), arm (1,-1,0), bucket (1,-1,-1)
    dang = np.array([[1.0, 0.0, 0.0], [1.0, -1.0, 0.0], [1.0, -1.0, -1.0]])
    dr = np.array([-lb * math.sin(pb), -la * math.sin(pa), -lk * math.sin(pk)]) @ dang
    dz = np.array([lb * math.cos(pb), la * math.cos(pa), lk * math.cos(pk)]) @ dang
    return np.stack([dr, dz, dang[2]])


def tip_world(theta, machine: Machine = LAB) -> np.ndarray:
    """World (x, y, z) of the tip for the full (th1..th4)."""
    t = np.asarray(theta, dtype=float).ravel()
    r, z, _ = fk(t, machine)
    return np.array([r * math.cos(t[0]), r * math.sin(t[0]), z])


def tip_state(q, qd, machine: Machine = LAB) -> tuple[float, float, float, float, float]:
    """(r, z, pitch, dr/dt, dz/dt) of the tip from joint angles/rates (full 4), plain floats.

    Runs every physics step for the soil force, hence no numpy.
    """
    return tip_terms(q, qd, machine)[:5]


def tip_terms(q, qd, machine: Machine = LAB) -> tuple[float, ...]:
    """`tip_state` followed by the cosines and sines of the boom, arm and bucket angles
    (cb, sb, ca, sa, ck, sk), for the tip force's joint torques in the same physics step."""
    r0, z0 = machine.boom_pivot
    lb, la, lk = machine.lengths
    pb, wb = q[1], qd[1]
    pa, wa = q[1] - q[2], qd[1] - qd[2]
    pk, wk = pa - q[3], wa - qd[3]
    cb, sb, ca, sa, ck, sk = math.cos(pb), math.sin(pb), math.cos(pa), math.sin(pa), math.cos(pk), math.sin(pk)
    r = r0 + lb * cb + la * ca + lk * ck
    z = z0 + lb * sb + la * sa + lk * sk
    dr = -(lb * sb * wb + la * sa * wa + lk * sk * wk)
    dz = lb * cb * wb + la * ca * wa + lk * ck * wk
    return r, z, pk, dr, dz, cb, sb, ca, sa, ck, sk


def link_point(q, machine: Machine, link: str, offset) -> tuple[float, float, float]:
    """World position of a point given in the arm or bucket link frame (x along the link line,
    y horizontal = the joint axes, z the in-plane normal), for the full (th1..th4)."""
    pts = joint_points(q, machine)
    angles = link_angles(q)
    k = {"arm": 1, "bucket": 2}[link]
    (pr, pz), a = pts[k], angles[k]
    ox, oy, oz = offset
    r = pr + ox * math.cos(a) - oz * math.sin(a)
    z = pz + ox * math.sin(a) + oz * math.cos(a)
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    return r * c1 - oy * s1, r * s1 + oy * c1, z
