"""Closed loop: observe -> controller -> safety layer -> simulator, for a batch of envs.

``run_episode`` owns the clock: it expects each observation to be one control period newer
than the last (``now``), so a frozen sensor stream is seen as stale by the safety layer.
Ground truth (``env.info()``) is recorded for the verdicts only; nothing from it reaches a
controller.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from . import cycle
from . import safety as sf
from .controller import Commands, Controller, Obs, stack

# command channels the safety layer limits: boom, arm, bucket joint velocity (rad/s),
# swing torque (N m), swing velocity (rad/s)
N_CHANNELS = 5


@dataclass(frozen=True)
class LoopConfig:
    dt: float = 0.01
    max_time: float = 60.0  # s of simulated time
    joint_speed: float = 0.8  # rad/s saturation of boom/arm/bucket
    joint_step: float = 0.08  # rad/s change per tick
    swing_torque: float = 8.05e3  # N m
    torque_step: float = 800.0  # N m change per tick
    swing_speed: float = 0.66  # rad/s
    sonar_min: float = 0.06  # m, all-stop below this during transport
    sonar_invalid_ticks: int = 10
    max_age: float = 0.015  # s: one control period and a half

    def safety(self) -> sf.SafetyConfig:
        js, ts, vs = self.joint_speed, self.swing_torque, self.swing_speed
        return sf.SafetyConfig(
            lo=(-js, -js, -js, -ts, -vs), hi=(js, js, js, ts, vs),
            max_step=(self.joint_step,) * 3 + (self.torque_step, 0.1),
            zero_hold=(True,) * 5, max_age=self.max_age, sonar_min=self.sonar_min,
            sonar_invalid_ticks=self.sonar_invalid_ticks)


@dataclass
class Episode:
    """Per tick lists (stacked by ``arrays``), the fault records and the last ground truth."""

    ticks: list[dict[str, Any]] = field(default_factory=list)
    truth: list[list[dict]] = field(default_factory=list)  # per tick, per row: env.info()
    faults: list[dict] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        """name -> (T, N, ...) array for every numeric per-tick entry."""
        out = {}
        for key in self.ticks[0]:
            try:
                out[key] = np.stack([np.asarray(t[key]) for t in self.ticks])
            except (ValueError, TypeError):
                continue
        return out


def _channels(cmds: Commands) -> tuple[np.ndarray, np.ndarray]:
    use_torque = np.isfinite(cmds.swing_torque)
    ch = np.column_stack([cmds.joint_velocity, np.where(use_torque, cmds.swing_torque, 0.0),
                          np.where(use_torque, 0.0, np.nan_to_num(cmds.swing_velocity))])
    return ch, use_torque


def _sensors(obs: Obs) -> np.ndarray:
    return np.column_stack([obs.p_head, obs.p_rod, obs.theta, obs.theta_dot, obs.tip_rz, obs.fill])


def _sonar_reading(obs: Obs) -> np.ndarray:
    """What the safety layer checks: the range when valid, +inf for no echo, NaN when the
    reading itself is not a number."""
    r = np.asarray(obs.sonar_range, float)
    return np.where(np.isnan(r), np.nan, np.where(obs.sonar_valid, r, np.inf))


def run_episode(envs, controller: Controller, command_cls: Callable[..., Any], *,
                cfg: LoopConfig = LoopConfig(), seeds=None, observe=None,
                record_truth: bool = True) -> Episode:
    """Run the batch until every row is done or stopped, or max_time passes.

    ``command_cls``: the simulator's Command (built with keyword arguments per row);
    ``observe``: optional hook (row, Observation) -> Observation, e.g. to inject faults."""
    envs = list(envs)
    seeds = list(seeds) if seeds is not None else list(range(len(envs)))
    raw = [env.reset(seed=s) for env, s in zip(envs, seeds)]
    hook = observe or (lambda i, o: o)
    obs = stack(hook(i, o) for i, o in enumerate(raw))
    state = controller.init(obs)
    scfg = cfg.safety()
    first, _ = _channels(Commands.hold(len(envs)))
    sstate = sf.init_safety(first)
    episode = Episode()
    t0 = obs.t.copy()
    for k in range(int(round(cfg.max_time / cfg.dt))):
        now = t0 + k * cfg.dt
        state, cmds, trace = controller.step(state, obs)
        phase = trace.get("phase", np.zeros(len(envs), int))
        ch, use_torque = _channels(cmds)
        sstate, safe, bits, faults = sf.safety_step(
            sstate, ch, sensors=_sensors(obs), stamp=obs.t, sonar=_sonar_reading(obs),
            in_transport=cycle.in_transport(phase), now=float(np.max(now)), cfg=scfg)
        episode.faults.extend(faults)
        held = sstate.stopped | ((bits & sf.HOLD_BITS) != 0)
        out = Commands(safe[:, :3], np.where(use_torque & ~held, safe[:, 3], np.nan),
                       np.where(use_torque & ~held, np.nan, safe[:, 4]))
        episode.ticks.append(_record(now, obs, out, trace, bits, sstate.stopped))
        raw = [env.step(command_cls(**out.row(i))) for i, env in enumerate(envs)]
        obs = stack(hook(i, o) for i, o in enumerate(raw))
        if record_truth:
            episode.truth.append([env.info() for env in envs])
        if np.all(np.isin(phase, cycle.TERMINAL) | sstate.stopped):
            break
    return episode


def _record(now, obs: Obs, out: Commands, trace: dict, bits, stopped) -> dict[str, Any]:
    row = {"t": np.asarray(now), "p_head": obs.p_head, "p_rod": obs.p_rod, "theta": obs.theta,
           "theta_dot": obs.theta_dot, "tip_rz": obs.tip_rz, "sonar_range": obs.sonar_range,
           "sonar_valid": obs.sonar_valid, "fill": obs.fill,
           "cmd_joint_velocity": out.joint_velocity, "cmd_swing_torque": out.swing_torque,
           "cmd_swing_velocity": out.swing_velocity, "safety_bits": bits, "stopped": stopped}
    for key, value in trace.items():
        if key == "events" and isinstance(value, dict):
            row.update({f"cycle_{k}": np.asarray(v) for k, v in value.items()})
        elif isinstance(value, dict):
            row.update({f"{key}_{k}": np.asarray(v) for k, v in value.items()})
        elif value is not None:
            row[key] = np.asarray(value)
    return row
