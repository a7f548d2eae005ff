"""Small stand-ins for the simulator: a rigid swing with a board across its arc."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from digfuzz.runtime import transport as tr


@dataclass
class FakeSwing:
    """J * theta'' = tau - b * omega. A board face at angle ``theta_wall`` stands across the
    arc, ``height`` tall; the sonar sees it (arc distance) while the tip is below its top.
    The tip height follows its target at a limited rate (a stand-in for boom and arm)."""

    inertia: float = 900.0  # kg m^2
    friction: float = 50.0
    lever: float = 2.0  # m, tip to swing axis
    theta_wall: float = 1.0  # rad (np.inf: no board)
    height: float = 0.8  # m, board top
    tip_z: float = 0.5
    climb_rate: float = 0.3  # m/s
    noise: float = 0.0
    theta: float = 0.0
    omega: float = 0.0

    def sonar(self, rng) -> float:
        if not np.isfinite(self.theta_wall) or self.tip_z >= self.height:
            return np.inf
        return (self.theta_wall - self.theta) * self.lever + self.noise * rng.standard_normal()

    def gap(self) -> float:
        """Arc distance between the tip and the face when the tip is below the top."""
        if not np.isfinite(self.theta_wall) or self.tip_z >= self.height:
            return np.inf
        return (self.theta_wall - self.theta) * self.lever

    def step(self, tau: float, z_target: float, dt: float) -> None:
        acc = (tau - self.friction * self.omega) / self.inertia
        self.omega += acc * dt
        self.theta += self.omega * dt
        self.tip_z += np.clip(z_target - self.tip_z, -self.climb_rate * dt, self.climb_rate * dt)


def run_transport(plant: FakeSwing, cfg: tr.TransportConfig, *, goal=2.0, z_goal=0.6,
                  dt=0.01, seconds=30.0, seed=0):
    """Closed loop on the fake plant; returns a dict of arrays. The planned height stays at
    the start height (the bucket meets the board low); z_goal is the target height."""
    z_plan = plant.tip_z
    rng = np.random.default_rng(seed)
    state = tr.init_transport(plant.theta, plant.tip_z, 1)
    rows = []
    for k in range(int(seconds / dt)):
        sonar = plant.sonar(rng)
        state, tau, z_t, trace = tr.transport_step(
            state, theta=np.array([plant.theta]), omega=np.array([plant.omega]),
            sonar=np.array([sonar]), tip_z=np.array([plant.tip_z]),
            lever=np.array([plant.lever]), theta_goal=goal, z_goal=z_goal, z_plan=z_plan,
            direction=1.0,
            dt=dt, cfg=cfg)
        rows.append((k * dt, plant.theta, plant.omega, plant.tip_z, plant.gap(), tau[0],
                     int(trace["phase"][0]), int(trace["raises"][0])))
        plant.step(float(tau[0]), float(z_t[0]), dt)
        if trace["phase"][0] == tr.ARRIVED:
            break
    cols = ("t", "theta", "omega", "z", "gap", "tau", "phase", "raises")
    return {c: np.array([r[i] for r in rows]) for i, c in enumerate(cols)}
