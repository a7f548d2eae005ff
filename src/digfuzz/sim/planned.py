"""Scripted planned paths (no fuzzy control): a tip-space path follower with IK.

A plan is a list of tip-space waypoints (t, r, z, pitch, theta1) interpolated linearly in time.
The follower commands joint velocities = IK feed-forward + a proportional correction; it never
reacts to obstacles, so a rock stalls it and a board gets hit. Used by `run-all` and the tests.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from . import kinematics
from .env import Command, ExcavatorEnv, Observation

GAIN = 4.0  # 1/s, joint-space correction of the follower
CARRY_PITCH = -3.3  # rad, curled bucket that holds its load
DUMP_PITCH = -1.3  # rad, bucket opened to dump


@dataclass(frozen=True)
class Plan:
    waypoints: tuple[tuple[float, float, float, float, float], ...]  # (t, r, z, pitch, theta1)

    @property
    def duration(self) -> float:
        return self.waypoints[-1][0]

    def at(self, t: float) -> tuple[float, float, float, float]:
        w = self.waypoints
        t = min(max(t, w[0][0]), w[-1][0])
        for a, b in zip(w, w[1:]):
            if t <= b[0]:
                s = 0.0 if b[0] == a[0] else (t - a[0]) / (b[0] - a[0])
                return tuple(a[k] + s * (b[k] - a[k]) for k in range(1, 5))  # type: ignore[return-value]
        return w[-1][1:]


def dig_plan(dig, approach_z: float = 0.25) -> Plan:
    r0, d, length, v, p = dig.start_r, dig.depth, dig.length, dig.speed, dig.pitch
    t1 = (approach_z + d) / 0.1  # penetrate at 0.1 m/s
    t2 = t1 + length / v
    t3 = t2 + 1.5  # curl the bucket to scoop
    t4 = t3 + 2.0  # lift out
    r_end = r0 - length
    return Plan(((0.0, r0, approach_z, p, 0.0), (t1, r0, -d, p, 0.0), (t2, r_end, -d, p, 0.0),
                 (t3, r_end - 0.05, -d + 0.1, CARRY_PITCH, 0.0), (t4, r_end - 0.05, 0.4, CARRY_PITCH, 0.0)))


def transport_plan(tr) -> Plan:
    t1 = abs(tr.dump_angle - tr.start_angle) / tr.swing_speed
    t2 = t1 + 1.5
    return Plan(((0.0, tr.radius, tr.carry_z, tr.carry_pitch, tr.start_angle),
                 (t1, tr.radius, tr.dump_z, tr.carry_pitch, tr.dump_angle),
                 (t2, tr.radius, tr.dump_z, DUMP_PITCH, tr.dump_angle), (t2 + 0.5, tr.radius, tr.dump_z, DUMP_PITCH, tr.dump_angle)))


def _joint_target(plan: Plan, t: float, machine, last):
    r, z, pitch, th1 = plan.at(t)
    sol = kinematics.ik_or_none(r, z, pitch, machine)
    return (th1, *sol) if sol is not None else last


def follow(env: ExcavatorEnv, plan: Plan, obs: Observation, extra: float = 1.0):
    """Run the plan to its end (+ `extra` s); returns the recorded trace (dict of arrays)."""
    dt = 1.0 / env.config.control_hz
    machine = env.machine
    rec: dict[str, list] = {k: [] for k in ("t", "tip_rz", "theta", "p_head", "p_rod", "sonar_range",
                                            "sonar_valid", "fill", "plan_rz", "soil_force", "clearance",
                                            "contacts", "rock_pos", "stalled")}
    target = tuple(obs.theta)
    n = int(round((plan.duration + extra) / dt))
    for k in range(n):
        t = k * dt
        target = _joint_target(plan, t, machine, target)
        ahead = _joint_target(plan, t + dt, machine, target)
        ff = (np.asarray(ahead) - np.asarray(target)) / dt
        u = ff + GAIN * (np.asarray(target) - obs.theta)
        obs = env.step(Command(joint_velocity=tuple(u[1:]), swing_velocity=float(u[0])))
        info = env.info()
        r, z, _, _ = plan.at(t + dt)
        for key, val in (("t", obs.t), ("tip_rz", obs.tip_rz), ("theta", obs.theta), ("p_head", obs.p_head),
                         ("p_rod", obs.p_rod), ("sonar_range", obs.sonar_range), ("sonar_valid", obs.sonar_valid),
                         ("fill", obs.fill), ("plan_rz", (r, z)), ("soil_force", info["soil_force"]),
                         ("clearance", info["clearance"]), ("contacts", len(info["contacts"])),
                         ("stalled", info["stalled"]),
                         ("rock_pos", info["rocks"][0]["position"] if info["rocks"] else (np.nan,) * 3)):
            rec[key].append(val)
    trace = {k: np.asarray(v) for k, v in rec.items()}
    trace["final_info"] = env.info()
    return trace


def run_scenario(scenario, seed: int = 0) -> dict:
    with ExcavatorEnv(scenario.env_config) as env:
        obs = env.reset(seed)
        plan = dig_plan(scenario.dig) if scenario.kind == "dig" else transport_plan(scenario.transport)
        trace = follow(env, plan, obs)
    trace["plan"] = plan
    return trace


OBS_FIELDS = ("t", "p_head", "p_rod", "theta", "theta_dot", "tip", "tip_rz", "sonar_range", "sonar_valid", "fill")


def observation_hash(observations) -> str:
    """sha256 over every observation field, bit-exact (the determinism check)."""
    h = hashlib.sha256()
    for o in observations:
        for name in OBS_FIELDS:
            h.update(np.ascontiguousarray(np.asarray(getattr(o, name), dtype=float)).tobytes())
    return h.hexdigest()
