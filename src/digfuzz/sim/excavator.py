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
from .config import Machine
from .urdf import box_inertia, write_urdf

BULK_MODULUS = 1.0e9  # Pa, effective oil + hose bulk modulus [assumption; mineral oil 1.4-1.8 GPa]
SERVO_ZETA = 0.8  # damping ratio of the valve/oil loop [assumption]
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
    def reset(self, theta) -> None:
        for j, angle in zip(JOINTS, theta):
            self.client.resetJointState(self.body, j, float(angle), 0.0)
        self.client.setJointMotorControlArray(self.body, JOINTS, pybullet.VELOCITY_CONTROL, forces=[0.0] * 4)
        self.servo = ServoState()
        self.gains = self._servo_gains(theta)
        self._kp = [float(k) for k in self.gains[:, 0]]
        self._kv = [float(k) for k in self.gains[:, 1]]
        self._err = [0.0, 0.0, 0.0]
        self.begin_control_period(np.zeros(3), ("velocity", 0.0), self.moment_arms(theta))

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        states = self.client.getJointStates(self.body, JOINTS)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def moment_arms(self, theta) -> np.ndarray:
        lo = self.machine.joint_lower
        return np.array([hydraulics.moment_arm(c, theta[j + 1], lo[j + 1])
                         for j, c in enumerate(self.machine.cylinders)])

    def _joint_inertias(self, theta) -> np.ndarray:
        """Inertia (kg m^2) about the boom, arm and bucket axes of everything distal, at theta."""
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
        out = np.zeros(3)
        for j in range(3):
            for mass, com, own in links[j:]:
                out[j] += own + mass * float(np.sum((com - pts[j]) ** 2))
        return out

    def _servo_gains(self, theta) -> np.ndarray:
        """Oil-column stiffness k = beta A^2 / V and a damper for SERVO_ZETA at this pose's inertia."""
        inertia = self._joint_inertias(theta)
        arms = self.moment_arms(theta)
        gains = np.zeros((3, 2))
        lo = self.machine.joint_lower
        for i, cyl in enumerate(self.machine.cylinders):
            volume = cyl.area_head * hydraulics.cylinder_length(cyl, theta[i + 1], lo[i + 1])
            k = BULK_MODULUS * cyl.area_head**2 / volume
            m_eff = inertia[i] / arms[i] ** 2
            gains[i] = (k, 2.0 * SERVO_ZETA * math.sqrt(k * m_eff))
        return gains

    # --- actuation ---------------------------------------------------------------------------
    def begin_control_period(self, v_cmd, swing_cmd: tuple[str, float], arms) -> None:
        """Latch this period's commands; per-step work is kept to plain floats (it runs 1 kHz)."""
        s = self.servo
        s.force_sum[:] = 0.0
        s.stalled[:] = False
        self._v_cmd = [float(v) for v in v_cmd]
        self._arms = [float(a) for a in arms]
        self._swing = (swing_cmd[0] == "velocity", float(swing_cmd[1]))

    def physics_step(self, dt: float) -> None:
        """Apply cylinder + swing torques for one physics step and step the world."""
        states = self._get_states(self.body, JOINTS)
        s = self.servo
        lo, hi = self.machine.joint_lower, self.machine.joint_upper
        torques = [0.0, 0.0, 0.0, 0.0]
        forces = [0.0, 0.0, 0.0]
        for i in range(3):
            q, qd = states[i + 1][0], states[i + 1][1]
            v_i = self._v_cmd[i]
            if (q <= lo[i + 1] + LIMIT_MARGIN and v_i < 0) or (q >= hi[i + 1] - LIMIT_MARGIN and v_i > 0):
                v_i = 0.0  # end of stroke
            arm = self._arms[i]
            v = arm * qd
            err = self._err[i] + (v_i - v) * dt
            f, self._err[i], stalled = hydraulics.servo_force(v_i, v, err, self._kp[i], self._kv[i],
                                                              self.limits[i])
            forces[i] = f
            if stalled:
                s.stalled[i] = True
            torques[i + 1] = f * arm
        sw = self.machine.swing
        is_vel, value = self._swing
        tau = sw.gain * (value - states[0][1]) if is_vel else value
        torques[0] = min(max(tau, -sw.torque_max), sw.torque_max)
        s.swing_torque = torques[0]
        self._set_torques(self.body, JOINTS, pybullet.TORQUE_CONTROL, forces=torques)
        self._step()
        s.force[:] = forces
        s.force_sum += s.force
