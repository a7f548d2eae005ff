"""Everything around the robot: soil, buried rocks, obstacles. Minimal until soil lands."""

from __future__ import annotations

import numpy as np


class World:
    def __init__(self, client, robot, config, rng: np.random.Generator):
        self.client, self.robot, self.config = client, robot, config
        self.fill = 0.0

    def before_physics_step(self, dt: float) -> None:
        pass

    def after_control_step(self, t: float) -> None:
        pass

    def info(self) -> dict:
        return {"fill": self.fill, "dumped_volume": 0.0, "soil_force": np.zeros(3), "rocks": [],
                "contacts": [], "contact_count": 0, "min_clearance": float("inf"),
                "clearance": float("inf")}
