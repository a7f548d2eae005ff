"""Everything around the robot: soil (FEE tool force, dug profile, fill, dumping), rocks, obstacles.

Tool and rock forces are applied every actuation step (every physics step in the reference mode;
pybullet clears external forces after each stepSimulation and holds them over its substeps); the
profile, fill, contacts and clearances are updated once per control step.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet

from . import rocks as rocks_mod
from . import scene
from .kinematics import fk, tip_terms
from .soil import Ground, get_soil, tool_force

BUCKET = 3
NEAR_GROUND = 0.05  # m: the soil force is evaluated when the tip is this close to the surface
LOOKAHEAD = 0.03  # m: read the uncut surface ahead of the blade, not the just-cut profile
CLEARANCE_RANGE = 3.0  # m: beyond this the clearance query reports "far" (inf)
CONTACT_QUERY = 0.2  # m: contact points are only asked for when something is this close
# m: fast physics, the reference servo takes over while the bucket is this close to a rock or
# the machine to an obstacle (contact transients are the reference's; docs/simulator.md)
NEAR_CONTACT = 0.05
DUMP_RATE = 2.0  # bucket capacities per second while the bucket is tipped out [assumption]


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
        self._soil_force = (0.0, 0.0, 0.0)  # N, world frame: the tool force of the last physics step
        lateral = rocks_mod.passive_coefficient(self.soil.phi) if self.soil else 1.0
        self.rocks = [rocks_mod.Rock(client, spec, robot.body, BUCKET, lateral) for spec in config.rocks]
        self.obstacles = [(spec, scene.build(client, spec)) for spec in config.obstacles]
        scene.ground_visual(client, 1.5 * reach)
        self.start = [r.position() for r in self.rocks]
        self.contact_count = 0
        self.contacts: list[str] = []
        self.clearance = math.inf
        self.min_clearance = math.inf
        self._soil_active = False
        self._tip_prev: tuple[float, float, float] | None = None
        self._get_link = client.getLinkState
        self._closest = client.getClosestPoints  # bound once: queried every control step
        self._contacts = client.getContactPoints
        self.machine = m
        self._edge = m.plate_thickness  # the cutting edge, for the bearing term
        self._apply = client.applyExternalForce
        # per-step constants (each the same product the force formulas had inline)
        self._body = robot.body
        self._half_chord = 0.5 * self.lk
        self._mouth = 0.4 * self.bucket.depth
        self._payload_gamma = self.soil.gamma if self.soil else 15e3
        self._blade_area = self.bucket.width * self.lk
        self._neg_lk = -self.lk
        # joint torques (boom, arm, bucket) of this step's soil force: the fast servo carries them
        # at the commanded speed (docs/simulator.md, "Fast actuation")
        self._soil_torque = [0.0, 0.0, 0.0]
        # forces held over more than one physics step (set by the env): the rocks' soil drag
        # then uses its exact decay over the step
        self._held = False
        self.last_soil_torque = None  # the soil's joint torques of the last physics step, or None
        self._watch = getattr(config, "physics", "reference") == "fast"
        self.near_contact = False  # a rock or obstacle within NEAR_CONTACT (fast physics only)
        self.after_control_step(0.0, None)

    @property
    def fill(self) -> float:
        return self.fill_volume / self.bucket.capacity

    @property
    def soil_force(self) -> np.ndarray:
        """The soil's force on the bucket tip in the last physics step (N, world frame)."""
        return np.array(self._soil_force)

    # --- per physics step --------------------------------------------------------------------
    def before_physics_step(self, states, dt: float):
        """External forces for one physics (actuation) step, from this step's pybullet joint
        states. Returns the soil's joint torques on boom, arm, bucket (N m), or None without soil."""
        soil_on, fill = self._soil_active, self.fill_volume
        if not (soil_on or fill > 0.0 or self.rocks):
            return None  # free air: nothing to apply
        torque = None
        if soil_on or fill > 0.0:
            q = [st[0] for st in states]
            r, z, pitch, dr, dz, *trig = tip_terms(q, [st[1] for st in states], self.machine)
            c1, s1 = math.cos(q[0]), math.sin(q[0])
            cp, sp = trig[4], trig[5]  # cos, sin of the bucket angle = the pitch
            if soil_on:
                torque = self._apply_soil(r, z, cp, sp, dr, dz, c1, s1, trig)
            if fill > 0.0:  # payload weight at the cavity centre
                # cavity centre: half-way along the chord, 0.4 depth toward the mouth (-z_bucket)
                half, mouth = self._half_chord, self._mouth
                cr = r - half * cp + mouth * sp
                cz = z - half * sp - mouth * cp
                weight = fill * self._payload_gamma
                self._apply(self._body, BUCKET, [0.0, 0.0, -weight], [cr * c1, cr * s1, cz], pybullet.WORLD_FRAME)
        height, held = self.ground.height, self._held
        for rock in self.rocks:
            p = rock.raw_position()
            rock.physics_step(dt, height(p[0], p[1]), held, p)
        self.last_soil_torque = torque
        return torque

    def _apply_soil(self, r, z, cp, sp, v_r, v_z, c1, s1, trig):
        x, y = r * c1, r * s1
        ahead = LOOKAHEAD if v_r >= 0 else -LOOKAHEAD
        depth = self.ground.height(x + ahead * c1, y + ahead * s1) - z
        if depth <= 0.0:
            self._soil_force = (0.0, 0.0, 0.0)
            return None
        soil = self.soil
        surcharge = soil.gamma * self.fill_volume / self._blade_area
        # blade = tip -> pivot = -lk (cos pitch, sin pitch) in the dig plane
        f_r, f_z, _ = tool_force(depth, v_r, v_z, self._neg_lk * cp, self._neg_lk * sp, self.bucket.width,
                                 self._edge, soil, surcharge)
        force = [f_r * c1, f_r * s1, f_z]
        self._soil_force = (force[0], force[1], f_z)
        self._apply(self._body, BUCKET, force, [x, y, z], pybullet.WORLD_FRAME)
        return self._trig_torques(trig, f_r, f_z)

    def _tip_torques(self, q, f_r: float, f_z: float) -> list[float]:
        """Joint torques (boom, arm, bucket) of a dig-plane force (f_r, f_z) at the tip: J^T f."""
        pb = q[1]
        pa = pb - q[2]
        pk = pa - q[3]
        trig = (math.cos(pb), math.sin(pb), math.cos(pa), math.sin(pa), math.cos(pk), math.sin(pk))
        return self._trig_torques(trig, f_r, f_z)

    def _trig_torques(self, trig, f_r: float, f_z: float) -> list[float]:
        """`_tip_torques` from (cb, sb, ca, sa, ck, sk) of the joint angles (kinematics.tip_terms)."""
        lb, la, lk = self.machine.lengths
        cb, sb, ca, sa, ck, sk = trig
        kr, kz = lk * sk, lk * ck
        ar, az = la * sa + kr, la * ca + kz
        br, bz = lb * sb + ar, lb * cb + az
        out = self._soil_torque
        out[0] = -f_r * br + f_z * bz
        out[1] = f_r * ar - f_z * az
        out[2] = f_r * kr - f_z * kz
        return out

    # --- per control step --------------------------------------------------------------------
    def bucket_pose(self):
        st = self._get_link(self.robot.body, BUCKET, computeForwardKinematics=1)
        pivot, orn = np.asarray(st[4]), st[5]
        rot = np.array(self.client.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return pivot, rot

    def after_control_step(self, t: float, q=None) -> None:
        if q is None:
            q = [s[0] for s in self.client.getJointStates(self.robot.body, (0, 1, 2, 3))]
        r, z, pitch = fk(q, self.machine)
        q0 = float(q[0])
        tip = (r * math.cos(q0), r * math.sin(q0), z)  # plain floats: once per control step
        surface = self.ground.height(tip[0], tip[1])
        self._soil_active = self.soil is not None and tip[2] < surface + NEAR_GROUND
        if not self._soil_active:
            self._soil_force = (0.0, 0.0, 0.0)
        if self.soil is not None and self._tip_prev is not None and tip[2] < surface:
            if abs(tip[1]) <= self.ground.corridor:
                cut = self.ground.cut(self._tip_prev[0], tip[0], tip[2], tip[1], self.bucket.width)
            else:  # outside the profile the ground stays flat: count the swept volume only
                step = math.hypot(tip[0] - self._tip_prev[0], tip[1] - self._tip_prev[1])
                cut = self.bucket.width * (surface - tip[2]) * step
            self.fill_volume = min(self.bucket.capacity, self.fill_volume + cut)  # excess spills aside
        elif tip[2] > surface + NEAR_GROUND and self.fill_volume > 0.0:
            self._dump(pitch, tip, 1.0 / self.config.control_hz)
        self._tip_prev = tip
        self._update_obstacles()
        if self._watch:
            near = self.clearance < NEAR_CONTACT
            for rock in self.rocks:
                if near:
                    break
                near = bool(self._closest(self.robot.body, rock.body, NEAR_CONTACT, BUCKET, -1))
            self.near_contact = near

    def _dump(self, pitch: float, tip: tuple[float, float, float], dt: float) -> None:
        chord_down = -math.sin(pitch)  # > 0: the open tip end points down
        mouth_down = math.cos(pitch)  # the mouth faces -z_bucket; > 0 means it faces down
        tilt = max(chord_down - 0.5, mouth_down + 0.2, 0.0)
        if tilt > 0.0:
            out = min(self.fill_volume, DUMP_RATE * self.bucket.capacity * min(tilt, 1.0) * dt)
            self.fill_volume -= out
            self.dumped_volume += out
            self.dump_points.append((float(tip[0]), float(tip[1]), float(tip[2])))

    def _update_obstacles(self) -> None:
        closest_points, contact_points, body = self._closest, self._contacts, self.robot.body
        touching, nearest = [], math.inf
        for spec, ids in self.obstacles:
            if spec.kind == "target":
                continue
            for oid in ids:
                closest = closest_points(body, oid, CLEARANCE_RANGE)
                # contact points sit within pybullet's contact margin (a few cm): none farther out
                if closest and min(pt[8] for pt in closest) < CONTACT_QUERY and contact_points(body, oid):
                    touching.append(spec.label())
                for pt in closest:
                    if pt[3] != -1:  # the fixed undercarriage never moves: clearance is the swinging parts'
                        nearest = min(nearest, pt[8])
        self.contacts = sorted(set(touching))
        if self.contacts:
            self.contact_count += 1
        self.clearance = max(nearest, 0.0) if nearest < math.inf else math.inf
        self.min_clearance = min(self.min_clearance, self.clearance)

    # --- ground truth ------------------------------------------------------------------------
    def rock_in_bucket(self, rock) -> bool:
        """A freed rock whose centre lies in the scoop's cavity (an anchored one is only enclosed)."""
        if rock.anchor is not None:
            return False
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
        return {"fill": self.fill, "dumped_volume": self.dumped_volume, "soil_force": self.soil_force,
                "rocks": rocks, "contacts": list(self.contacts), "contact_count": self.contact_count,
                "min_clearance": self.min_clearance, "clearance": self.clearance,
                "dump_points": list(self.dump_points[-1:])}
