"""The robot in one pybullet client: URDF load, torque control through the cylinder servo model.

Default joint motors are disabled (velocity control with zero force); every physics step the
servo force of each cylinder is computed, clipped at relief x area, and applied as joint torque
force x moment arm. Moment arms are refreshed once per control step (the angle moves < 0.01 rad
in that time), the rest runs every physics step.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
import pybullet

from . import hydraulics, kinematics
from .config import G, Machine
from .urdf import box_inertia, write_urdf

BULK_MODULUS = 1.0e9  # Pa, effective oil + hose bulk modulus [assumption; mineral oil 1.4-1.8 GPa]
SERVO_ZETA = 0.8  # damping ratio of the valve/oil loop [assumption]
SERVO_OMEGA_DT = 0.15  # cap on (loop natural frequency x actuation step): explicit-step stability
JOINTS = (0, 1, 2, 3)  # swing, boom, arm, bucket
LIMIT_MARGIN = 0.005  # rad: the valve closes toward a joint limit inside this margin


@dataclass
class ServoState:
    err: np.ndarray = field(default_factory=lambda: np.zeros(3))  # reference - actual extension, m
    force: np.ndarray = field(default_factory=lambda: np.zeros(3))  # applied cylinder force, N
    force_sum: np.ndarray = field(default_factory=lambda: np.zeros(3))  # over the control period
    stalled: np.ndarray = field(default_factory=lambda: np.zeros(3, dtype=bool))
    swing_torque: float = 0.0


class Excavator:
    def __init__(self, client, machine: Machine):
        self.client, self.machine = client, machine
        path = write_urdf(machine)
        try:
            self.body = client.loadURDF(path, useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
        finally:
            os.unlink(path)
        for link in (-1, *JOINTS):
            client.changeDynamics(self.body, link, linearDamping=0.0, angularDamping=0.0)
        self.limits = [hydraulics.force_limits(c, machine.relief, machine.p_back) for c in machine.cylinders]
        self.servo = ServoState()
        self.gains = np.zeros((3, 2))
        # bound once: BulletClient's __getattr__ costs more than the physics at 1 kHz
        self._get_states = client.getJointStates
        self._set_torques = client.setJointMotorControlArray
        self._step = client.stepSimulation

    # --- state -------------------------------------------------------------------------------
    def reset(self, theta, dt: float = 1e-3) -> None:
        for j, angle in zip(JOINTS, theta):
            self.client.resetJointState(self.body, j, float(angle), 0.0)
        self.client.setJointMotorControlArray(self.body, JOINTS, pybullet.VELOCITY_CONTROL, forces=[0.0] * 4)
        self.servo = ServoState()
        self.gains = self._servo_gains(theta, dt)
        self._kp = [float(k) for k in self.gains[:, 0]]
        self._kv = [float(k) for k in self.gains[:, 1]]
        self._err = [0.0, 0.0, 0.0]
        self._last = [0.0, 0.0, 0.0]
        self._tau_swing = 0.0
        arms = self.moment_arms(theta)
        # pre-load the oil columns with the gravity load: no sag or pressure jump after reset
        for i, f in enumerate(self._gravity_torques(theta) / arms):
            push, pull = self.limits[i]
            f = min(max(float(f), -pull), push)
            self._err[i] = self._last[i] = f
            self._err[i] /= self._kp[i]
        self.servo.force[:] = self._last
        self.begin_control_period(np.zeros(3), ("velocity", 0.0), arms)

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        states = self.client.getJointStates(self.body, JOINTS)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def moment_arms(self, theta) -> np.ndarray:
        lo = self.machine.joint_lower
        return np.array([hydraulics.moment_arm(c, theta[j + 1], lo[j + 1])
                         for j, c in enumerate(self.machine.cylinders)])

    def _links(self, theta):
        """(mass, COM (r, z), own inertia about y) of boom, arm, bucket, and the joint points."""
        m = self.machine
        lb, la, lk = m.lengths
        pts = kinematics.joint_points(theta, m)  # boom pivot, arm pivot, bucket pivot, tip
        angles = kinematics.link_angles(theta)
        depth = m.bucket.depth
        sections = m.link_section
        bucket_com = pts[2] + 0.5 * lk * np.array([math.cos(angles[2]), math.sin(angles[2])]) \
            + depth / 3 * np.array([-math.sin(angles[2] + math.pi), math.cos(angles[2] + math.pi)])
        links = [  # (mass, com (r, z), own inertia about the y axis)
            (m.masses[0], 0.5 * (pts[0] + pts[1]), box_inertia(m.masses[0], lb, sections[0], sections[0])[1]),
            (m.masses[1], 0.5 * (pts[1] + pts[2]), box_inertia(m.masses[1], la, sections[1], sections[1])[1]),
            (m.masses[2], bucket_com, box_inertia(m.masses[2], lk, m.bucket.width, depth)[1]),
        ]
        return links, pts

    def _joint_inertias(self, theta) -> np.ndarray:
        """Inertia (kg m^2) about the boom, arm and bucket axes of everything distal, at theta."""
        links, pts = self._links(theta)
        out = np.zeros(3)
        for j in range(3):
            for mass, com, own in links[j:]:
                out[j] += own + mass * float(np.sum((com - pts[j]) ** 2))
        return out

    def _gravity_torques(self, theta) -> np.ndarray:
        """Joint torques (N m, our sign convention) that hold the links against gravity:
        d(potential energy)/d(theta_j), by central differences of the link COM heights."""
        out = np.zeros(3)
        base = np.asarray(theta, dtype=float)
        for j in range(3):
            d = np.zeros(4)
            d[j + 1] = 1e-6
            hi, _ = self._links(base + d)
            lo, _ = self._links(base - d)
            out[j] = sum(G * mass * (a[1][1] - b[1][1]) for (mass, *_), a, b in zip(hi, hi, lo)) / 2e-6
        return out

    def _servo_gains(self, theta, dt: float) -> np.ndarray:
        """Oil-column stiffness k = beta A^2 / V and a damper for SERVO_ZETA at this pose's inertia.

        k is capped so the loop's natural frequency stays below SERVO_OMEGA_DT / dt: the force is
        an explicit function of the last state, and a stiffer loop would ring at the step rate.
        """
        inertia = self._joint_inertias(theta)
        arms = self.moment_arms(theta)
        gains = np.zeros((3, 2))
        lo = self.machine.joint_lower
        for i, cyl in enumerate(self.machine.cylinders):
            volume = cyl.area_head * hydraulics.cylinder_length(cyl, theta[i + 1], lo[i + 1])
            k = BULK_MODULUS * cyl.area_head**2 / volume
            m_eff = inertia[i] / arms[i] ** 2
            k = min(k, m_eff * (SERVO_OMEGA_DT / dt) ** 2)
            gains[i] = (k, 2.0 * SERVO_ZETA * math.sqrt(k * m_eff))
        return gains

    # --- actuation ---------------------------------------------------------------------------
    def begin_control_period(self, v_cmd, swing_cmd: tuple[str, float], arms, q=None) -> None:
        """Latch this period's commands. The per-step loop below runs at 1 kHz, so it works on
        plain floats and tuples prepared here."""
        lo, hi = self.machine.joint_lower, self.machine.joint_upper
        v = [float(x) for x in v_cmd]
        if q is not None:
            for i in range(3):  # end of stroke: the valve cannot push further into the stop
                if (q[i + 1] <= lo[i + 1] + LIMIT_MARGIN and v[i] < 0) or (q[i + 1] >= hi[i + 1] - LIMIT_MARGIN and v[i] > 0):
                    v[i] = 0.0
        self._period = [(v[i], float(arms[i]), self._kp[i], self._kv[i], self.limits[i][0], self.limits[i][1])
                        for i in range(3)]
        sw = self.machine.swing
        self._swing = (swing_cmd[0] == "velocity", float(swing_cmd[1]), sw.gain, sw.torque_max)
        self._f_sum = [0.0, 0.0, 0.0]
        self._stalled = [False, False, False]
        self._n = 0

    def physics_step(self, dt: float, world_step=None) -> None:
        """Apply cylinder + swing torques for one physics step and step the world.

        `world_step(q, qd, dt)` applies the external (soil, payload, rock) forces for this step
        from the same joint state.
        """
        states = self._get_states(self.body, JOINTS)
        if world_step is not None:
            world_step(states, dt)
        torques = [0.0, 0.0, 0.0, 0.0]
        err, f_sum, stalled, last = self._err, self._f_sum, self._stalled, self._last
        for i, (v_cmd, arm, kp, kv, push, pull) in enumerate(self._period):
            dv = v_cmd - arm * states[i + 1][1]
            e = err[i] + dv * dt
            f = kp * e + kv * dv  # valve + oil column toward the integrated flow reference
            if f > push or f < -pull:  # relief opens: saturate, and hold the reference there
                f = push if f > push else -pull
                e = (f - kv * dv) / kp
                stalled[i] = True
            err[i] = e
            last[i] = f
            f_sum[i] += f
            torques[i + 1] = f * arm
        is_vel, value, gain, tau_max = self._swing
        tau = gain * (value - states[0][1]) if is_vel else value
        torques[0] = tau_max if tau > tau_max else (-tau_max if tau < -tau_max else tau)
        self._tau_swing = torques[0]
        self._set_torques(self.body, JOINTS, pybullet.TORQUE_CONTROL, forces=torques)
        self._step()
        self._n += 1

    def end_control_period(self) -> None:
        """Publish the period's forces to `servo` (last value, mean, stall flags)."""
        s = self.servo
        s.force[:] = self._last
        s.force_sum[:] = self._f_sum
        s.stalled[:] = self._stalled
        s.swing_torque = self._tau_swing
