"""The robot in one pybullet client: URDF load, cylinder servo model, two ways of actuating it.

"reference": default joint motors are disabled (velocity control with zero force); every physics
step the servo force of each cylinder is computed in Python, clipped at relief x area, and
applied as joint torque force x moment arm.

"fast": once per actuation step (the control period by default) the same servo law (oil column
k, valve damper c, relief) sets each cylinder's pybullet VELOCITY_CONTROL motor: a target speed
(where the force-velocity line of the servo meets the last load) and a force limit (the force the
line gives at the present speed, at most relief), and pybullet's numSubSteps run the physics
steps in C. The motor is a velocity constraint, so it is stable however stiff the oil column and
however long the step; the cylinder force is read back from the motor torque. See
docs/simulator.md ("Fast actuation").

Moment arms are refreshed once per control step (the angle moves < 0.01 rad in that time).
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
CYLINDER_JOINTS = (1, 2, 3)
LIMIT_MARGIN = 0.005  # rad: the valve closes toward a joint limit inside this margin
REFERENCE_DT = 1e-3  # s: the reference servo's step; the fast mode uses the gains it has there
V_SLACK = 1e-3  # m/s: fast mode, the motor's force limit sits c x V_SLACK above the servo line
SATURATED = 1.0 - 1e-6  # fast mode: a motor torque at this fraction of its limit is saturated


@dataclass
class ServoState:
    err: np.ndarray = field(default_factory=lambda: np.zeros(3))  # reference - actual extension, m
    force: np.ndarray = field(default_factory=lambda: np.zeros(3))  # applied cylinder force, N
    force_sum: np.ndarray = field(default_factory=lambda: np.zeros(3))  # over the control period
    force_mean: np.ndarray = field(default_factory=lambda: np.zeros(3))  # the period's mean, N
    stalled: np.ndarray = field(default_factory=lambda: np.zeros(3, dtype=bool))
    swing_torque: float = 0.0


class Excavator:
    def __init__(self, client, machine: Machine, physics: str = "reference"):
        if physics not in ("reference", "fast"):
            raise ValueError(f"physics must be 'reference' or 'fast', not {physics!r}")
        self.client, self.machine, self.physics = client, machine, physics
        self.fast = physics == "fast"
        path = write_urdf(machine)
        try:
            self.body = client.loadURDF(path, useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
        finally:
            os.unlink(path)
        for link in (-1, *JOINTS):
            client.changeDynamics(self.body, link, linearDamping=0.0, angularDamping=0.0)
        self.limits = [hydraulics.force_limits(c, machine.relief, machine.p_back) for c in machine.cylinders]
        self._arm_terms = [(c.gamma_lo, c.ratio, lo, c.a * c.a + c.b * c.b, 2.0 * c.a * c.b, c.ratio * c.a * c.b)
                           for c, lo in zip(machine.cylinders, machine.joint_lower[1:])]
        self.servo = ServoState()
        self.gains = np.zeros((3, 2))
        # bound once: BulletClient's __getattr__ costs more than the physics at 1 kHz
        self._get_states = client.getJointStates
        self._set_torques = client.setJointMotorControlArray
        self._step = client.stepSimulation

    # --- state -------------------------------------------------------------------------------
    def reset(self, theta, dt: float = 1e-3, substeps: int = 1) -> None:
        """`dt`: the actuation step; `substeps`: pybullet physics steps per actuation step (fast)."""
        for j, angle in zip(JOINTS, theta):
            self.client.resetJointState(self.body, j, float(angle), 0.0)
        self.client.setJointMotorControlArray(self.body, JOINTS, pybullet.VELOCITY_CONTROL, forces=[0.0] * 4)
        self.servo = ServoState()
        # fast: the gains the reference servo has at its 1 kHz step (the explicit-step cap on
        # k belongs to that servo; the fast mode reproduces it, not a softer one)
        self.gains = self._servo_gains(theta, REFERENCE_DT if self.fast else dt)
        self._kp = [float(k) for k in self.gains[:, 0]]
        self._kv = [float(k) for k in self.gains[:, 1]]
        # per cylinder, for every control period: (kp, kv, push, pull) and the joint angles
        # where the valve closes toward a stop
        self._servo_terms = [(self._kp[i], self._kv[i], *self.limits[i]) for i in range(3)]
        lo, hi = self.machine.joint_lower, self.machine.joint_upper
        self._stops = [(lo[i + 1] + LIMIT_MARGIN, hi[i + 1] - LIMIT_MARGIN) for i in range(3)]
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
        self.servo.force_mean[:] = self._last
        if self.fast:
            self._fast_reset(dt, substeps)
        self.begin_control_period(np.zeros(3), ("velocity", 0.0), arms)

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        states = self._get_states(self.body, JOINTS)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def period_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles and rates at the end of the last step (fast: the read the step made)."""
        q, qd = self.period_lists()
        return np.array(q), np.array(qd)

    def period_lists(self) -> tuple[list[float], list[float]]:
        """`period_state` as lists of floats (the env's per-tick read)."""
        states = self._states if self.fast else self._get_states(self.body, JOINTS)
        return [s[0] for s in states], [s[1] for s in states]

    def moment_arms(self, theta) -> np.ndarray:
        """hydraulics.moment_arm of the three cylinders."""
        return np.array(self.moment_arm_list(theta))

    def moment_arm_list(self, theta) -> list[float]:
        """`moment_arms` as a list, on plain floats (once per control step)."""
        out = []
        for j, (g_lo, ratio, lo, a2b2, two_ab, rab) in enumerate(self._arm_terms):
            g = g_lo + ratio * (theta[j + 1] - lo)
            out.append(rab * math.sin(g) / math.sqrt(a2b2 - two_ab * math.cos(g)))
        return out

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
        v = [float(x) for x in v_cmd]
        if q is not None:
            for i, (low, high) in enumerate(self._stops):  # end of stroke: the valve cannot push further into the stop
                if (q[i + 1] <= low and v[i] < 0) or (q[i + 1] >= high and v[i] > 0):
                    v[i] = 0.0
        self._period = [(v[i], float(arms[i]), *self._servo_terms[i]) for i in range(3)]
        sw = self.machine.swing
        self._swing = (swing_cmd[0] == "velocity", float(swing_cmd[1]), sw.gain, sw.torque_max)
        self._f_sum = [0.0, 0.0, 0.0]
        self._stalled = [False, False, False]
        self._n = 0

    def physics_step(self, dt: float, world_step=None) -> None:
        """Apply cylinder + swing torques for one physics step and step the world.

        `world_step(q, qd, dt)` applies the external (soil, payload, rock) forces for this step
        from the same joint state. In the fast mode one call is one actuation step (`_fast_step`).
        """
        self.physics_steps(1, dt, world_step)

    def physics_steps(self, n: int, dt: float, world_step=None) -> None:
        """`physics_step` n times (a control period's worth): the reference servo's loop runs
        at 1 kHz, so the period's constants are read once here."""
        if self.fast:
            for _ in range(n):
                self._fast_step(dt, world_step)
            return
        body, get_states, set_torques, step = self.body, self._get_states, self._set_torques, self._step
        err, f_sum, stalled, last = self._err, self._f_sum, self._stalled, self._last
        cylinders = [(i, i + 1, v_cmd, arm, kp, kv, push, -pull)
                     for i, (v_cmd, arm, kp, kv, push, pull) in enumerate(self._period)]
        is_vel, value, gain, tau_max = self._swing
        torque_control = pybullet.TORQUE_CONTROL
        for _ in range(n):
            states = get_states(body, JOINTS)
            if world_step is not None:
                world_step(states, dt)
            torques = [0.0, 0.0, 0.0, 0.0]
            for i, j, v_cmd, arm, kp, kv, push, neg_pull in cylinders:
                dv = v_cmd - arm * states[j][1]
                e = err[i] + dv * dt
                f = kp * e + kv * dv  # valve + oil column toward the integrated flow reference
                if f > push or f < neg_pull:  # relief opens: saturate, and hold the reference there
                    f = push if f > push else neg_pull
                    e = (f - kv * dv) / kp
                    stalled[i] = True
                err[i] = e
                last[i] = f
                f_sum[i] += f
                torques[j] = f * arm
            tau = gain * (value - states[0][1]) if is_vel else value
            tau = tau_max if tau > tau_max else (-tau_max if tau < -tau_max else tau)
            torques[0] = self._tau_swing = tau
            set_torques(body, JOINTS, torque_control, forces=torques)
            step()
            self._n += 1

    def end_control_period(self) -> None:
        """Publish the period's forces to `servo` (last value, mean, stall flags)."""
        s = self.servo
        s.force[:] = self._last
        s.force_sum[:] = self._f_sum
        s.force_mean[:] = [f / max(self._n, 1) for f in self._f_sum]
        s.stalled[:] = self._stalled
        s.swing_torque = self._tau_swing

    # --- fast actuation: pybullet velocity motors set from the servo law ----------------------
    def _fast_reset(self, dt: float, substeps: int) -> None:
        """Oil deflection preloaded with the gravity load (as the reference's `err`), motors on."""
        self._sub = substeps
        self._delta = [self._err[i] for i in range(3)]  # m: flow reference - piston, = err
        self._fbar = list(self._last)  # N: cylinder force the motor held at the last read
        self._limit = [0.0, 0.0, 0.0]  # N: each motor's force limit in the last step
        self._at_relief = [False, False, False]  # that limit was the relief force
        self._q0 = [0.0, 0.0, 0.0]
        self._share = [0.0, 0.0, 0.0]  # N: the soil's part of each cylinder force, this step
        # an unblocked oil column settles on its load with the servo's time constant c / k
        self._decay = [math.exp(-k * dt / c) for k, c in self.gains]
        # the unloaded reference servo's speed response (mass on the oil column and valve
        # damper, the reference's k and c), exact over one step: the motors' speed targets
        self._resp = [_servo_response(k, c, dt) for k, c in self.gains]
        self._virt = [[0.0, 0.0] for _ in range(3)]  # (reference - virtual piston, its speed)
        self._set_motors = self.client.setJointMotorControlArray
        self._states = self._get_states(self.body, JOINTS)

    def to_reference(self) -> None:
        """Hand the cylinders to the reference servo (Python, every physics step) at a control
        step boundary, with no jump in force: the reference error that gives the force held."""
        self.fast = False
        states = self._states
        for i, (v_cmd, arm, kp, kv, _push, _pull) in enumerate(self._period):
            f = self._fbar[i]
            self._err[i] = (f - kv * (v_cmd - arm * states[i + 1][1])) / kp
            self._last[i] = f
        self.client.setJointMotorControlArray(self.body, CYLINDER_JOINTS, pybullet.VELOCITY_CONTROL,
                                              forces=[0.0] * 3)

    def to_fast(self, substeps: int, soil_torque=None) -> None:
        """Back to the fast actuation from the reference servo's state (same force, no jump)."""
        self.fast = True
        self._sub = substeps
        self._states = states = self._get_states(self.body, JOINTS)
        for i, (v_cmd, arm, k, c, _push, _pull) in enumerate(self._period):
            s = -soil_torque[i] / arm if soil_torque is not None else 0.0
            self._share[i] = s
            self._fbar[i] = self._last[i]
            self._delta[i] = self._err[i] - s / k
            self._limit[i] = 0.0
            self._virt[i] = [0.0, arm * states[i + 1][1]]

    def _fast_step(self, dt: float, world_step=None) -> None:
        """One actuation step of the fast mode: world forces and motor settings from the state
        read at the end of the last step, held over `substeps` pybullet steps run in C.

        Each cylinder's VELOCITY_CONTROL motor gets
        - target speed: the mean speed over the step of an unloaded piston on the reference
          servo (mass on the oil column k, valve damper c), driven by the command, so the
          machine answers a command as the reference does instead of jumping to it;
        - force limit: the larger of the servo line f = k d + c (v_cmd - v) at the present
          speed (with the deflection a blocked piston adds in half a step) and the last load,
          plus c x V_SLACK, at most relief x area. A free cylinder follows its command; a
          blocked one pushes with the force the reference's oil column builds (the ramp
          k v_cmd, the jump c v_cmd) and stalls at relief.
        After the step the deflection d integrates (v_cmd - v) dt like the reference's `err`;
        when the motor was below its limit d relaxes toward the load it carried
        (exp(-k dt / c)) without moving the piston (the reference would move it: see
        docs/simulator.md). The soil's share of the load is carried at the commanded speed: its
        force is a steep function of the tip speed that is evaluated once per step, and fed
        back into the piston speed it makes the step ring.
        """
        states = self._states
        n = self._sub
        delta, fbar, limit, q0, share = self._delta, self._fbar, self._limit, self._q0, self._share
        targets, forces = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        resp, virt, at_relief, period = self._resp, self._virt, self._at_relief, self._period
        for i, (v_cmd, arm, _k, _c, _push, _pull) in enumerate(period):
            # the motor's speed: the unloaded reference piston's response to the command
            (p11, p12, p21, p22, g1, g2), z = resp[i], virt[i]
            e0 = z[0]
            z[0], z[1] = p11 * e0 + p12 * z[1] + g1 * v_cmd, p21 * e0 + p22 * z[1] + g2 * v_cmd
            targets[i] = (v_cmd - (z[0] - e0) / dt) / arm  # its mean speed over the step
        soil = world_step(states, dt) if world_step is not None else None
        for i, (v_cmd, arm, k, c, push, pull) in enumerate(period):
            q0[i] = states[i + 1][0]
            v_now = arm * states[i + 1][1]
            # the soil's part of this step's cylinder force: carried at the commanded speed (its
            # force is a steep function of the tip speed, evaluated once per step, so it must
            # neither steer the piston nor stall it)
            s_now = -soil[i] / arm if soil is not None else 0.0
            load = fbar[i] - share[i] + s_now  # the last load, with this step's soil force
            share[i] = s_now
            # the oil column's force at the present speed, with the deflection a blocked piston
            # adds in half a step (the reference's ramp k v_cmd), plus the soil's part
            f_line = k * (delta[i] + 0.5 * (v_cmd - v_now) * dt) + c * (v_cmd - v_now) + s_now
            f_top = f_line if abs(f_line) >= abs(load) else load
            cap = push if f_top >= 0.0 else pull
            mag = abs(f_top) + c * V_SLACK
            at_relief[i] = mag >= cap
            limit[i] = cap if mag >= cap else mag
            forces[i] = limit[i] * arm / n  # pybullet: max impulse = force x the whole step
        self._set_motors(self.body, CYLINDER_JOINTS, pybullet.VELOCITY_CONTROL, targetVelocities=targets,
                         forces=forces)
        is_vel, value, gain, tau_max = self._swing
        tau = gain * (value - states[0][1]) if is_vel else value
        tau = tau_max if tau > tau_max else (-tau_max if tau < -tau_max else tau)
        self._tau_swing = tau
        self._set_torques(self.body, (0,), pybullet.TORQUE_CONTROL, forces=[tau])
        self._step()
        self._states = states = self._get_states(self.body, JOINTS)
        err, last, f_sum, stalled, decay = self._err, self._last, self._f_sum, self._stalled, self._decay
        for i, (v_cmd, arm, k, c, push, pull) in enumerate(period):
            dx = arm * (states[i + 1][0] - q0[i])
            f = states[i + 1][3] * n / arm  # pybullet reports the last substep's impulse / whole step
            d = delta[i] + v_cmd * dt - dx
            saturated = abs(f) >= SATURATED * limit[i]
            if not saturated:  # the oil column settles on the (non-soil) load it carries
                target = (f - share[i]) / k
                d = target + (d - target) * decay[i]
            f_ref = k * d + c * (v_cmd - dx / dt) + share[i]
            if f_ref > push:  # relief open: hold the flow reference at the boundary (anti-windup)
                d -= (f_ref - push) / k
            elif f_ref < -pull:
                d -= (f_ref + pull) / k
            f_prev = fbar[i]
            delta[i], fbar[i], err[i], last[i] = d, f, d, f
            # the pressure the period shows: the mean force over the step, by the trapezoid of
            # the motor force read at its two ends (pybullet gives only the last substep's)
            f_sum[i] += 0.5 * (f + f_prev)
            if saturated and at_relief[i]:
                stalled[i] = True
        self._n += 1


def _servo_response(k: float, c: float, dt: float) -> tuple[float, ...]:
    """Exact one-step update of an unloaded piston on the servo: e' = v_ref - v,
    v' = (k e + c (v_ref - v)) / m with m from the gains' damping ratio; returns the state matrix
    (p11, p12, p21, p22) and input vector (g1, g2) for [e, v] with v_ref held over dt."""
    m = (c / (2.0 * SERVO_ZETA)) ** 2 / k
    a = np.array([[0.0, -1.0, 1.0], [k / m, -c / m, c / m], [0.0, 0.0, 0.0]]) * dt
    # matrix exponential by scaling and squaring of a Taylor series (3 x 3, once per reset)
    j = max(0, int(math.ceil(math.log2(max(np.abs(a).sum(axis=1).max(), 1e-300)))) + 1)
    a /= 2.0**j
    out, term = np.eye(3), np.eye(3)
    for n in range(1, 20):
        term = term @ a / n
        out = out + term
    for _ in range(j):
        out = out @ out
    return (float(out[0, 0]), float(out[0, 1]), float(out[1, 0]), float(out[1, 1]), float(out[0, 2]),
            float(out[1, 2]))
