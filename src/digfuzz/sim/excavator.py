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

from . import hydraulics
from .config import Machine
from .urdf import write_urdf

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

    # --- state -------------------------------------------------------------------------------
    def reset(self, theta) -> None:
        for j, angle in zip(JOINTS, theta):
            self.client.resetJointState(self.body, j, float(angle), 0.0)
        self.client.setJointMotorControlArray(self.body, JOINTS, pybullet.VELOCITY_CONTROL, forces=[0.0] * 4)
        self.servo = ServoState()
        self.gains = self._servo_gains(theta)

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        states = self.client.getJointStates(self.body, JOINTS)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def moment_arms(self, theta) -> np.ndarray:
        lo = self.machine.joint_lower
        return np.array([hydraulics.moment_arm(c, theta[j + 1], lo[j + 1])
                         for j, c in enumerate(self.machine.cylinders)])

    def _servo_gains(self, theta) -> np.ndarray:
        """Oil-column stiffness k = beta A^2 / V and a damper for SERVO_ZETA at this pose's inertia."""
        mass = np.array(self.client.calculateMassMatrix(self.body, [float(t) for t in theta]))
        arms = self.moment_arms(theta)
        gains = np.zeros((3, 2))
        lo = self.machine.joint_lower
        for i, cyl in enumerate(self.machine.cylinders):
            volume = cyl.area_head * hydraulics.cylinder_length(cyl, theta[i + 1], lo[i + 1])
            k = BULK_MODULUS * cyl.area_head**2 / volume
            m_eff = mass[i + 1, i + 1] / arms[i] ** 2
            gains[i] = (k, 2.0 * SERVO_ZETA * math.sqrt(k * m_eff))
        return gains

    # --- actuation ---------------------------------------------------------------------------
    def begin_control_period(self) -> None:
        self.servo.force_sum[:] = 0.0
        self.servo.stalled[:] = False

    def physics_step(self, v_cmd, swing_cmd: tuple[str, float], arms, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Apply cylinder + swing torques for one physics step and step the world."""
        q, qd = self.joint_state()
        s = self.servo
        torques = [0.0, 0.0, 0.0, 0.0]
        lo, hi = self.machine.joint_lower, self.machine.joint_upper
        for i in range(3):
            j = i + 1
            v_i = v_cmd[i]
            if (q[j] <= lo[j] + LIMIT_MARGIN and v_i < 0) or (q[j] >= hi[j] - LIMIT_MARGIN and v_i > 0):
                v_i = 0.0  # end of stroke
            v = arms[i] * qd[j]
            s.err[i] += (v_i - v) * dt
            f, s.err[i], stalled = hydraulics.servo_force(v_i, v, s.err[i], self.gains[i, 0],
                                                          self.gains[i, 1], self.limits[i])
            s.force[i] = f
            s.stalled[i] |= stalled
            torques[j] = f * arms[i]
        sw = self.machine.swing
        kind, value = swing_cmd
        tau = sw.gain * (value - qd[0]) if kind == "velocity" else value
        s.swing_torque = min(max(tau, -sw.torque_max), sw.torque_max)
        torques[0] = s.swing_torque
        self.client.setJointMotorControlArray(self.body, JOINTS, pybullet.TORQUE_CONTROL, forces=torques)
        self.client.stepSimulation()
        s.force_sum += s.force
        return q, qd
