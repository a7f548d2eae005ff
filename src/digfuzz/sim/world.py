"""Everything around the robot: soil (FEE tool force, dug profile, fill, dumping), rocks, obstacles.

Tool and rock forces are applied every physics step (pybullet clears external forces after each
stepSimulation); the profile, fill, contacts and clearances are updated once per control step.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet

from . import rocks as rocks_mod
from . import scene
from .soil import Ground, get_soil, tool_force

BUCKET = 3
NEAR_GROUND = 0.05  # m: the soil force is evaluated when the tip is this close to the surface
LOOKAHEAD = 0.03  # m: read the uncut surface ahead of the blade, not the just-cut profile
CLEARANCE_RANGE = 3.0  # m: beyond this the clearance query reports "far" (inf)
DUMP_RATE = 2.0  # bucket capacities per second while the bucket is tipped out [assumption]


def _x_axis(q) -> tuple[float, float, float]:
    x, y, z, w = q
    return 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + z * w), 2.0 * (x * z - y * w)


def _z_axis(q) -> tuple[float, float, float]:
    x, y, z, w = q
    return 2.0 * (x * z + y * w), 2.0 * (y * z - x * w), 1.0 - 2.0 * (x * x + y * y)


class World:
    def __init__(self, client, robot, config, rng: np.random.Generator):
        self.client, self.robot, self.config = client, robot, config
        m = robot.machine
        self.lk = m.lengths[2]
        self.bucket = m.bucket
        self.soil = get_soil(config.soil, config.soil_overrides) if config.soil else None
        reach = sum(m.lengths) + m.boom_pivot[0]
        self.ground = Ground(1.5 * reach, self.lk / 45.0, config.dig_corridor)
        self.fill_volume = 0.0
        self.dumped_volume = 0.0
        self.dump_points: list[tuple[float, float, float]] = []
        self.soil_force = np.zeros(3)
        self.rocks = [rocks_mod.Rock(client, spec, robot.body, BUCKET) for spec in config.rocks]
        self.obstacles = [(spec, scene.build(client, spec)) for spec in config.obstacles]
        self.start = [r.position() for r in self.rocks]
        self.contact_count = 0
        self.contacts: list[str] = []
        self.clearance = math.inf
        self.min_clearance = math.inf
        self._soil_active = False
        self._tip_prev: tuple[float, float, float] | None = None
        self._get_link = client.getLinkState
        self._apply = client.applyExternalForce
        self.after_control_step(0.0)

    @property
    def fill(self) -> float:
        return self.fill_volume / self.bucket.capacity

    # --- per physics step --------------------------------------------------------------------
    def before_physics_step(self, dt: float) -> None:
        if self._soil_active or self.fill_volume > 0.0:
            st = self._get_link(self.robot.body, BUCKET, computeLinkVelocity=1, computeForwardKinematics=1)
            com, pivot, orn, v, w = st[0], st[4], st[5], st[6], st[7]
            if self._soil_active:
                self._apply_soil(com, pivot, orn, v, w)
            if self.fill_volume > 0.0:  # payload weight at the cavity centre
                zb = _z_axis(orn)
                xb = _x_axis(orn)
                c = [pivot[k] + 0.5 * self.lk * xb[k] - 0.4 * self.bucket.depth * zb[k] for k in range(3)]
                weight = self.fill_volume * (self.soil.gamma if self.soil else 15e3)
                self._apply(self.robot.body, BUCKET, [0.0, 0.0, -weight], c, pybullet.WORLD_FRAME)
        for rock in self.rocks:
            p = rock.position()
            rock.physics_step(dt, self.ground.height(p[0], p[1]))

    def _apply_soil(self, com, pivot, orn, v, w) -> None:
        xb = _x_axis(orn)
        tip = [pivot[k] + self.lk * xb[k] for k in range(3)]
        rel = [tip[k] - com[k] for k in range(3)]
        vt = [v[0] + w[1] * rel[2] - w[2] * rel[1], v[1] + w[2] * rel[0] - w[0] * rel[2],
              v[2] + w[0] * rel[1] - w[1] * rel[0]]
        rho = math.hypot(tip[0], tip[1]) or 1.0
        er = (tip[0] / rho, tip[1] / rho)
        v_r = vt[0] * er[0] + vt[1] * er[1]
        ahead = LOOKAHEAD if v_r >= 0 else -LOOKAHEAD
        depth = self.ground.height(tip[0] + ahead * er[0], tip[1] + ahead * er[1]) - tip[2]
        if depth <= 0.0:
            self.soil_force[:] = 0.0
            return
        b_r = -self.lk * (xb[0] * er[0] + xb[1] * er[1])
        b_z = -self.lk * xb[2]
        surcharge = self.soil.gamma * self.fill_volume / (self.bucket.width * self.lk)
        edge = max(0.01, 0.03 * self.lk)
        f_r, f_z, _ = tool_force(depth, v_r, vt[2], b_r, b_z, self.bucket.width, edge, self.soil, surcharge)
        self.soil_force[:] = (f_r * er[0], f_r * er[1], f_z)
        self._apply(self.robot.body, BUCKET, self.soil_force.tolist(), tip, pybullet.WORLD_FRAME)

    # --- per control step --------------------------------------------------------------------
    def bucket_pose(self):
        st = self._get_link(self.robot.body, BUCKET, computeForwardKinematics=1)
        pivot, orn = np.asarray(st[4]), st[5]
        rot = np.array(self.client.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return pivot, rot

    def after_control_step(self, t: float) -> None:
        pivot, rot = self.bucket_pose()
        tip = pivot + self.lk * rot[:, 0]
        surface = self.ground.height(tip[0], tip[1])
        self._soil_active = self.soil is not None and tip[2] < surface + NEAR_GROUND
        if not self._soil_active:
            self.soil_force[:] = 0.0
        if self.soil is not None and self._tip_prev is not None and tip[2] < surface:
            cut = self.ground.cut(self._tip_prev[0], tip[0], tip[2], tip[1], self.bucket.width)
            self.fill_volume = min(self.bucket.capacity, self.fill_volume + cut)  # excess spills aside
        elif tip[2] > surface + NEAR_GROUND and self.fill_volume > 0.0:
            self._dump(rot, tip, 1.0 / self.config.control_hz)
        self._tip_prev = (float(tip[0]), float(tip[1]), float(tip[2]))
        self._update_obstacles()

    def _dump(self, rot: np.ndarray, tip: np.ndarray, dt: float) -> None:
        chord_down = -rot[2, 0]  # > 0: the open tip end points down
        mouth_down = rot[2, 2]  # the mouth faces -z_bucket; > 0 means it faces down
        tilt = max(chord_down - 0.5, mouth_down + 0.2, 0.0)
        if tilt > 0.0:
            out = min(self.fill_volume, DUMP_RATE * self.bucket.capacity * min(tilt, 1.0) * dt)
            self.fill_volume -= out
            self.dumped_volume += out
            self.dump_points.append((float(tip[0]), float(tip[1]), float(tip[2])))

    def _update_obstacles(self) -> None:
        c, body = self.client, self.robot.body
        touching, nearest = [], math.inf
        for spec, ids in self.obstacles:
            if spec.kind == "target":
                continue
            for oid in ids:
                if c.getContactPoints(body, oid):
                    touching.append(spec.label())
                for pt in c.getClosestPoints(body, oid, CLEARANCE_RANGE):
                    nearest = min(nearest, pt[8])
        self.contacts = sorted(set(touching))
        if self.contacts:
            self.contact_count += 1
        self.clearance = max(nearest, 0.0) if nearest < math.inf else math.inf
        self.min_clearance = min(self.min_clearance, self.clearance)

    # --- ground truth ------------------------------------------------------------------------
    def rock_in_bucket(self, rock) -> bool:
        pivot, rot = self.bucket_pose()
        local = rot.T @ (rock.position() - pivot)
        return bool(0.0 < local[0] < self.lk and abs(local[1]) < self.bucket.width / 2
                    and -self.bucket.depth - rock.spec.half_height < local[2] < rock.spec.half_height)

    def info(self) -> dict:
        rocks = []
        for rock, start in zip(self.rocks, self.start):
            pos = rock.position()
            rocks.append({"name": rock.spec.name, "freed": rock.freed, "in_bucket": self.rock_in_bucket(rock),
                          "position": pos, "displacement": float(np.linalg.norm(pos - start)),
                          "anchor_force": rock.pull, "peak_anchor_force": rock.peak_pull,
                          "breakout": rock.spec.breakout})
        return {"fill": self.fill, "dumped_volume": self.dumped_volume, "soil_force": self.soil_force.copy(),
                "rocks": rocks, "contacts": list(self.contacts), "contact_count": self.contact_count,
                "min_clearance": self.min_clearance, "clearance": self.clearance,
                "dump_points": list(self.dump_points[-1:])}
