"""Small shared helpers for the simulator tests."""

from __future__ import annotations

import numpy as np

from digfuzz.sim.env import Command, EnvConfig, ExcavatorEnv
from digfuzz.sim.sensors import NoiseConfig
from digfuzz.sim.sonar import SonarConfig

QUIET = NoiseConfig.off()


def quiet_env(**kw) -> ExcavatorEnv:
    kw.setdefault("noise", QUIET)
    kw.setdefault("soil", None)
    return ExcavatorEnv(EnvConfig(**kw))


def hold(env, steps: int, **cmd):
    obs = env.observation
    for _ in range(steps):
        obs = env.step(Command(**cmd))
    return obs


def exact_sonar(**kw) -> SonarConfig:
    kw.setdefault("sigma0", 0.0)
    kw.setdefault("sigma_rel", 0.0)
    return SonarConfig(**kw)


def gravity_torques(env) -> np.ndarray:
    """Gravity torque about the boom, arm, bucket axes from pybullet's link COMs and masses."""
    c, body = env.client, env.robot.body
    g = np.array([0.0, 0.0, -9.81])
    out = []
    for joint in (1, 2, 3):
        info = c.getJointInfo(body, joint)
        origin = np.asarray(c.getLinkState(body, joint, computeForwardKinematics=1)[4])
        rot = np.array(c.getMatrixFromQuaternion(c.getLinkState(body, joint)[5])).reshape(3, 3)
        axis = rot @ np.asarray(info[13])
        tau = 0.0
        for link in range(joint, 4):
            mass = c.getDynamicsInfo(body, link)[0]
            com = np.asarray(c.getLinkState(body, link, computeForwardKinematics=1)[0])
            tau += float(np.dot(np.cross(com - origin, mass * g), axis))
        out.append(tau)
    return np.array(out)
