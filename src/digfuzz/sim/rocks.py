"""Buried rocks: rigid bodies colliding with the bucket only, held by a breakable fixed anchor.

The anchor's reaction is read every physics step (`getConstraintState`, N). The load the bucket
puts on the anchor is weighed by direction: lifting it out counts in full, pushing it sideways or
down into the soil counts 1/K_p (Rankine passive earth pressure K_p = tan^2(45 deg + phi/2), 3.7 in
sandy loam) [assumption: ground resists a lateral shove far more than an uplift]. When that
low-passed effective pull exceeds the breakout force the constraint is removed and the rock is free. The soil
carries an anchored rock's weight (so the anchor feels only the bucket); a freed rock is borne in
proportion to how deep it sits (it rests half-buried) and dragged viscously by the soil it moves
through [assumption; ref 3.4 breakable anchor].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet

ANCHOR_TAU = 0.005  # s, low-pass on the anchor force so one contact spike cannot break it
# N s/m per m^2 of rock section in soil [assumption]: a freed rock still has to push soil aside,
# so it moves only while something pushes it (relaxation ~ 5 ms for the lab stones); at 2e3 a
# rock the bucket had just broken loose shot out of the scoop on the released contact force
SOIL_DRAG = 1.0e5


@dataclass(frozen=True)
class RockSpec:
    name: str = "rock"
    shape: str = "box"  # "box" or "sphere"
    size: tuple[float, float, float] = (0.2, 0.2, 0.15)  # m: box edges, or (diameter, -, -)
    density: float = 2650.0  # kg/m^3, granite (ref 3.2)
    position: tuple[float, float, float] = (1.6, 0.0, -0.15)  # m, world centre
    breakout: float = math.inf  # N of uplift; inf = never lets go; 0 = loose (no anchor)
    lateral_factor: float | None = None  # sideways/downward resistance / uplift; None = soil's K_p

    @property
    def volume(self) -> float:
        if self.shape == "sphere":
            return math.pi * self.size[0] ** 3 / 6.0
        return self.size[0] * self.size[1] * self.size[2]

    @property
    def mass(self) -> float:
        return self.density * self.volume

    @property
    def half_height(self) -> float:
        return self.size[0] / 2 if self.shape == "sphere" else self.size[2] / 2


class Rock:
    def __init__(self, client, spec: RockSpec, robot_body: int, bucket_link: int, lateral: float = 1.0):
        self.client, self.spec = client, spec
        self.lateral = spec.lateral_factor if spec.lateral_factor is not None else lateral
        if spec.shape == "sphere":
            col = client.createCollisionShape(pybullet.GEOM_SPHERE, radius=spec.size[0] / 2)
            vis = client.createVisualShape(pybullet.GEOM_SPHERE, radius=spec.size[0] / 2,
                                           rgbaColor=[0.5, 0.45, 0.4, 1])
        elif spec.shape == "box":
            half = [s / 2 for s in spec.size]
            col = client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
            vis = client.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=[0.5, 0.45, 0.4, 1])
        else:
            raise ValueError(f"rock shape must be box or sphere, not {spec.shape!r}")
        self.body = client.createMultiBody(spec.mass, col, vis, basePosition=list(spec.position))
        client.changeDynamics(self.body, -1, lateralFriction=0.6, linearDamping=0.0, angularDamping=0.0)
        for link in range(-1, client.getNumJoints(robot_body)):
            if link != bucket_link:  # rocks touch the bucket only
                client.setCollisionFilterPair(robot_body, self.body, link, -1, 0)
        self.anchor = None
        if spec.breakout > 0.0:  # breakout 0 = a loose rock lying in the soil
            self.anchor = client.createConstraint(self.body, -1, -1, -1, pybullet.JOINT_FIXED, [0, 0, 0],
                                                  [0, 0, 0], list(spec.position))
            client.changeConstraint(self.anchor, maxForce=1e12)
        self.pull = 0.0  # low-passed anchor force, N
        self.peak_pull = 0.0
        self.freed = False
        # bound once: BulletClient's __getattr__ costs as much as the call, every physics step
        self._get_pose = client.getBasePositionAndOrientation
        self._apply = client.applyExternalForce
        self._constraint_state = client.getConstraintState
        self._weight = [0.0, 0.0, spec.mass * 9.81]  # what the soil bears of an anchored rock

    def position(self) -> np.ndarray:
        return np.asarray(self._get_pose(self.body)[0])

    def raw_position(self) -> tuple[float, float, float]:
        """`position` as pybullet's tuple of floats (the per-physics-step read)."""
        return self._get_pose(self.body)[0]

    def physics_step(self, dt: float, surface_z: float, held: bool = False, pos=None) -> None:
        """Soil support/drag and the anchor check for one step of `dt`. `held`: the forces are
        held over several physics steps (fast mode); the drag then takes the decay it would have
        over dt, m (1 - exp(-k dt / m)) / dt, so a long step cannot overshoot. `pos`: the rock's
        `raw_position` when the caller has just read it."""
        spec = self.spec
        if pos is None:
            pos = self._get_pose(self.body)[0]
        h = 2.0 * spec.half_height
        embedded = min(max((surface_z - (pos[2] - spec.half_height)) / h, 0.0), 1.0)  # fraction in soil
        if self.anchor is not None:  # the soil bears the weight: the anchor feels only the bucket
            self._apply(self.body, -1, self._weight, pos, pybullet.WORLD_FRAME)
        elif embedded > 0.0:
            # a freed rock rests half-buried and is dragged by the soil it moves through
            vel = self.client.getBaseVelocity(self.body)[0]
            k = SOIL_DRAG * spec.size[0] * spec.size[0] * embedded
            if held:
                k = spec.mass * -math.expm1(-k * dt / spec.mass) / dt
            up = spec.mass * 9.81 * min(1.0, 2.0 * embedded)
            self._apply(self.body, -1, [-k * vel[0], -k * vel[1], up - k * vel[2]], pos, pybullet.WORLD_FRAME)
        if self.anchor is not None:
            f = self._constraint_state(self.anchor)  # on the rock; the bucket's load is its opposite
            mag = effective_pull(-f[0], -f[1], -f[2], self.lateral)
            a = dt / (ANCHOR_TAU + dt)
            self.pull += a * (mag - self.pull)
            self.peak_pull = max(self.peak_pull, self.pull)
            if self.pull > spec.breakout:
                self.client.removeConstraint(self.anchor)
                self.anchor = None
                self.freed = True


def effective_pull(fx: float, fy: float, fz: float, lateral: float) -> float:
    """Load on the anchor (N) as uplift-equivalent: sideways and downward parts count 1/lateral."""
    up = fz if fz > 0.0 else 0.0
    down = -fz if fz < 0.0 else 0.0
    side2 = (fx * fx + fy * fy + down * down) / (lateral * lateral)
    return math.sqrt(up * up + side2)


def passive_coefficient(phi: float) -> float:
    """Rankine passive earth-pressure coefficient K_p = tan^2(45 deg + phi / 2)."""
    return math.tan(math.pi / 4 + phi / 2) ** 2
