"""The controller protocol and the batched observation/command containers.

A controller is pure: ``init(obs) -> state`` and ``step(state, obs) -> (state, commands,
trace)``; its configuration is fixed when it is built. Every array has a leading batch axis
(N machines), so one kernel call serves all N per control tick.

The runtime never imports the simulator's env module: an observation is read by attribute
name (docs/sim-api.md), and commands go back as plain arrays that the loop turns into the
simulator's ``Command`` objects.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, NamedTuple, Protocol

import numpy as np


@dataclass(frozen=True)
class Obs:
    """A stacked batch of observations; field meanings as in docs/sim-api.md."""

    t: np.ndarray  # (N,) s
    p_head: np.ndarray  # (N, 3) Pa: boom, arm, bucket
    p_rod: np.ndarray  # (N, 3) Pa
    theta: np.ndarray  # (N, 4) rad
    theta_dot: np.ndarray  # (N, 4) rad/s
    tip_rz: np.ndarray  # (N, 2) m
    sonar_range: np.ndarray  # (N,) m, max range when no echo
    sonar_valid: np.ndarray  # (N,) bool
    fill: np.ndarray  # (N,) 0..1

    @property
    def batch(self) -> int:
        return len(self.t)


def stack(observations) -> Obs:
    """Stack simulator observations (anything with the documented attributes)."""
    observations = list(observations)
    return Obs(**{name: np.array([getattr(o, name) for o in observations], dtype=dtype)
                  for name, dtype in _OBS_DTYPES})


_OBS_DTYPES = tuple((f.name, bool if f.name == "sonar_valid" else float) for f in fields(Obs))


@dataclass(frozen=True)
class Commands:
    """Per row: boom/arm/bucket joint velocities and either a swing torque or a swing
    velocity (the other NaN). A held or stopped row uses swing velocity 0 (the machine's
    own speed loop brakes the swing)."""

    joint_velocity: np.ndarray  # (N, 3) rad/s
    swing_torque: np.ndarray  # (N,) N m, NaN: use swing_velocity
    swing_velocity: np.ndarray  # (N,) rad/s, NaN: use swing_torque

    @classmethod
    def hold(cls, batch: int) -> Commands:
        return cls(np.zeros((batch, 3)), np.full(batch, np.nan), np.zeros(batch))

    def row(self, i: int) -> dict[str, Any]:
        """Keyword arguments for the simulator's Command of row i."""
        kw: dict[str, Any] = {"joint_velocity": tuple(float(v) for v in self.joint_velocity[i])}
        if np.isfinite(self.swing_torque[i]):
            kw["swing_torque"] = float(self.swing_torque[i])
        else:
            sv = self.swing_velocity[i]
            kw["swing_velocity"] = float(sv) if np.isfinite(sv) else 0.0
        return kw


class Progress(NamedTuple):
    """What a controller's optional ``progress(state, obs)`` tells the watchdogs
    (watchdogs.py): where the tip is and where the present phase drives it, and which rows
    move at a pace the runtime plans (no rule may hold them: their pace is judged)."""

    point: np.ndarray  # (N, 3) m, the tip (r, z, swing arc at the tip's radius)
    target: np.ndarray  # (N, 3) m, its present target, in the same frame
    paced: np.ndarray | None = None  # (N,) bool; None: no row's pace is judged


class Controller(Protocol):
    def init(self, obs: Obs) -> Any: ...

    def step(self, state: Any, obs: Obs) -> tuple[Any, Commands, dict[str, np.ndarray]]: ...
