"""Transport obstacles placed around the swing circle: boards, cartons, a truck body, a dump marker.

Positions are polar around the swing axis: `angle` (rad, the theta1 at the obstacle centre),
`radius` (m from the axis). A board stands across the swing arc: its plane holds the radial line
and the vertical, so the tangential sonar sees it face-on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pybullet

KINDS = ("board", "carton", "truck", "target")


@dataclass(frozen=True)
class ObstacleSpec:
    kind: str = "board"
    name: str = ""
    angle: float = 0.8  # rad
    radius: float = 2.0  # m
    size: tuple[float, float, float] = (1.0, 0.018, 1.2)  # m: radial, tangential, height
    base_z: float = 0.0  # m, bottom of the obstacle
    wall: float = 0.02  # m, truck wall thickness
    yaw: float | None = None  # rad, world yaw of the size-x axis; None = radial (yaw = angle)

    def label(self) -> str:
        return self.name or self.kind


def _pose(spec: ObstacleSpec, dr: float = 0.0, dt: float = 0.0, z: float = 0.0):
    """World position of a point at (radial dr, tangential dt) from the centre, and its orientation."""
    ca, sa = math.cos(spec.angle), math.sin(spec.angle)
    x = (spec.radius + dr) * ca - dt * sa
    y = (spec.radius + dr) * sa + dt * ca
    yaw = spec.angle if spec.yaw is None else spec.yaw
    return [x, y, z], pybullet.getQuaternionFromEuler([0.0, 0.0, yaw])


def _box(client, half, pos, orn, rgba, collide: bool = True) -> int:
    col = client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half) if collide else -1
    vis = client.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=rgba)
    return client.createMultiBody(0.0, col, vis, basePosition=pos, baseOrientation=orn)


def build(client, spec: ObstacleSpec) -> list[int]:
    """Create the obstacle's static bodies; returns their ids."""
    sr, st, sz = spec.size
    if spec.kind in ("board", "carton"):
        pos, orn = _pose(spec, z=spec.base_z + sz / 2)
        rgba = [0.8, 0.6, 0.3, 1] if spec.kind == "board" else [0.7, 0.5, 0.3, 1]
        return [_box(client, [sr / 2, st / 2, sz / 2], pos, orn, rgba)]
    if spec.kind == "truck":
        w = spec.wall
        parts = [((0, 0, spec.base_z + w / 2), (sr / 2, st / 2, w / 2))]  # floor
        for sign in (-1, 1):
            parts.append(((sign * (sr / 2 - w / 2), 0, spec.base_z + sz / 2), (w / 2, st / 2, sz / 2)))
            parts.append(((0, sign * (st / 2 - w / 2), spec.base_z + sz / 2), (sr / 2, w / 2, sz / 2)))
        ids = []
        for (dr, dt, z), half in parts:
            pos, orn = _pose(spec, dr, dt, z)
            ids.append(_box(client, list(half), pos, orn, [0.2, 0.4, 0.8, 1]))
        return ids
    if spec.kind == "target":  # visual only: a marker, never collides
        pos, orn = _pose(spec, z=spec.base_z)
        vis = client.createVisualShape(pybullet.GEOM_SPHERE, radius=0.05, rgbaColor=[0.1, 0.9, 0.1, 0.8])
        return [client.createMultiBody(0.0, -1, vis, basePosition=pos)]
    raise ValueError(f"unknown obstacle kind {spec.kind!r}; known: {KINDS}")


def ground_visual(client, half: float) -> int:
    """A thin soil-coloured slab under z = 0 for pictures only: the soil has no collision shape."""
    vis = client.createVisualShape(pybullet.GEOM_BOX, halfExtents=[half, half, 0.01],
                                   rgbaColor=[0.55, 0.45, 0.33, 1])
    return client.createMultiBody(0.0, -1, vis, basePosition=[0.0, 0.0, -0.011])
