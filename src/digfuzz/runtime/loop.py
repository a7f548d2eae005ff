"""Closed loop: observe -> controller -> safety layer -> simulator, for a batch of envs.

``run_episode`` owns the clock: it expects each observation to be one control period newer
than the last (``now``), so a frozen sensor stream is seen as stale by the safety layer.
Ground truth (``env.info()``) is recorded for the verdicts only; nothing from it reaches a
controller. With ``LoopConfig.watchdog`` set (setup.build sets it from the machine), the
watchdogs (watchdogs.py) run between the controller and the safety layer; a row still
working when ``max_time`` runs out gets a ``time_limit`` fault record.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from collections.abc import Sequence
from typing import Any, Callable

import numpy as np

from . import cycle
from . import safety as sf
from . import watchdogs as wd
from .controller import Commands, Controller, Obs, Progress, stack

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
    sonar_invalid_ticks: int = sf.SONAR_INVALID_TICKS
    max_age: float = sf.MAX_AGE  # s
    watchdog: wd.WatchdogConfig | None = None  # None: no watchdogs (setup.build arms them)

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

    ticks: Sequence[dict[str, Any]] = field(default_factory=list)  # a batch's row: RowTicks
    truth: list[list[dict]] = field(default_factory=list)  # per tick, per row: env.info()
    faults: list[dict] = field(default_factory=list)
    # the stacked ticks when they are known already (a batch's row: sliced from the batch's)
    stacked: dict[str, np.ndarray] | None = field(default=None, repr=False, compare=False)

    def arrays(self) -> dict[str, np.ndarray]:
        """name -> (T, N, ...) array for every numeric per-tick entry."""
        if self.stacked is not None and all(len(v) == len(self.ticks) for v in self.stacked.values()):
            return dict(self.stacked)
        out = {}
        for key in self.ticks[0]:
            try:
                out[key] = np.stack([np.asarray(t[key]) for t in self.ticks])
            except (ValueError, TypeError):
                continue
        return out


def _channels(cmds: Commands) -> tuple[np.ndarray, np.ndarray]:
    use_torque = np.isfinite(cmds.swing_torque)
    velocity = cmds.swing_velocity
    if not np.isfinite(velocity).all():
        velocity = np.nan_to_num(velocity)
    ch = np.empty((len(use_torque), N_CHANNELS))
    ch[:, :3] = cmds.joint_velocity
    ch[:, 3] = np.where(use_torque, cmds.swing_torque, 0.0)
    ch[:, 4] = np.where(use_torque, 0.0, velocity)
    return ch, use_torque


def _sensors(obs: Obs) -> np.ndarray:
    return np.column_stack([obs.p_head, obs.p_rod, obs.theta, obs.theta_dot, obs.tip_rz, obs.fill])


def control_tick(controller: Controller, state, sstate: sf.SafetyState, obs: Obs, now: float,
                 scfg: sf.SafetyConfig, wcfg: wd.WatchdogConfig | None = None,
                 deadline: float | None = None):
    """The controller, the watchdogs (with ``wcfg`` and ``sstate.watch``; ``deadline``: when
    the episode's time runs out) and the safety layer for one tick: (controller state, safety
    state, the safe Commands, the controller's trace, safety bits, fault records)."""
    state, cmds, trace = controller.step(state, obs)
    phase = trace.get("phase")
    in_transport = (cycle.in_transport(phase) if phase is not None
                    else np.zeros(obs.batch, bool))
    ch, use_torque = _channels(cmds)
    halt, wbits, wfaults = None, 0, []
    if wcfg is not None and sstate.watch is not None:
        watch, ch, use_torque, halt, wbits, wfaults = _watch(
            controller, state, sstate.watch, obs, phase, ch, use_torque, now, wcfg, deadline)
        sstate = replace(sstate, watch=watch)
    sstate, safe, bits, faults = sf.safety_step(
        sstate, ch, sensors=_sensors(obs), stamp=obs.t, sonar=_sonar_reading(obs),
        in_transport=in_transport, now=now, cfg=scfg, halt=halt)
    held = sstate.stopped | ((bits & sf.HOLD_BITS) != 0)
    torque = use_torque & ~held
    out = Commands(safe[:, :3], np.where(torque, safe[:, 3], np.nan),
                   np.where(torque, np.nan, safe[:, 4]))
    return state, sstate, out, trace, bits | wbits, wfaults + faults


def _watch(controller, state, watch, obs: Obs, phase, ch, use_torque, now, wcfg, deadline):
    """The watchdogs' tick: a tripped row's channels become its back-off (swing in velocity
    mode). Returns (watchdog state, channels, use_torque, halt, bits, fault records)."""
    if phase is None:
        phase = np.zeros(obs.batch, int)
    progress = getattr(controller, "progress", None)
    where = Progress(*progress(state, obs)) if progress is not None else Progress(None, None)
    torque = np.where(use_torque, ch[:, 3], np.nan)
    watch, override, backoff, halt, bits, faults = wd.watchdog_step(
        watch, p_head=obs.p_head, p_rod=obs.p_rod, theta=obs.theta, phase=phase,
        swing_torque=torque, now=now, cfg=wcfg, point=where.point, target=where.target,
        paced=where.paced, deadline=deadline)
    if np.count_nonzero(override):
        ch = np.where(override[:, None], backoff, ch)
        use_torque = use_torque & ~override
    return watch, ch, use_torque, halt, bits, faults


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
    return _run(envs, controller, command_cls, cfg, seeds, observe, record_truth, rows=False)[0]


def run_rows(envs, controller: Controller, command_cls: Callable[..., Any], *,
             cfg: LoopConfig = LoopConfig(), seeds=None, observe=None,
             record_truth: bool = True) -> list[Episode]:
    """One episode per row, each what ``run_episode`` gives for that row alone (one env,
    its seed, the row's plan: setup.build_rows): a row leaves the batch at the tick it is
    done or stopped (its env is not stepped again, its record ends there), and the batch
    runs until every row has left. Every controller step is per row, and the kernel gives
    a row the same bits in any batch (docs/runtime.md, "Batches of episodes")."""
    episode, ends, fault_ticks = _run(envs, controller, command_cls, cfg, seeds, observe,
                                      record_truth, rows=True)
    stacked = episode.arrays()  # once for the batch; each row's arrays are slices of it
    return [_row_episode(episode, stacked, fault_ticks, i, end) for i, end in enumerate(ends)]


def _run(envs, controller, command_cls, cfg: LoopConfig, seeds, observe, record_truth: bool,
         rows: bool):
    """The loop of ``run_episode`` (rows False: every row runs to the batch's end) and of
    ``run_rows`` (rows True: a row that is done or stopped is no longer stepped). Returns
    (episode, the tick each row ended at, the tick of each fault record)."""
    envs = list(envs)
    n = len(envs)
    seeds = list(seeds) if seeds is not None else list(range(n))
    hook = observe or (lambda i, o: o)
    seen = [hook(i, env.reset(seed=s)) for i, (env, s) in enumerate(zip(envs, seeds))]
    obs = stack(seen)
    state = controller.init(obs)
    scfg, wcfg = cfg.safety(), cfg.watchdog
    first, _ = _channels(Commands.hold(n))
    sstate = sf.init_safety(first, watch=wd.init_watchdogs(n, wcfg) if wcfg else None)
    episode = Episode()
    fault_ticks: list[int] = []
    active = np.ones(n, bool)  # rows still stepped (all of them unless ``rows``)
    ends = np.full(n, -1)
    truth = [None] * n
    t0 = obs.t.copy()
    deadline = float(np.max(t0)) + cfg.max_time
    for k in range(int(round(cfg.max_time / cfg.dt))):
        now = t0 + k * cfg.dt
        state, sstate, out, trace, bits, faults = control_tick(
            controller, state, sstate, obs, float(np.max(now)), scfg, wcfg, deadline)
        phase = trace.get("phase", np.zeros(n, int))
        episode.faults.extend(faults)
        fault_ticks.extend([k] * len(faults))
        episode.ticks.append(_record(now, obs, out, trace, bits, sstate.stopped))
        for i in np.flatnonzero(active):
            seen[i] = hook(i, envs[i].step(command_cls(**out.row(i))))
            if record_truth:
                truth[i] = envs[i].info()
        obs = stack(seen)
        if record_truth:
            episode.truth.append(list(truth))
        ended = cycle.among(phase, cycle.TERMINAL) | sstate.stopped
        if rows:
            ends[ended & active] = k
            active &= ~ended
        if np.all(ended) or not active.any():
            break
    else:
        if episode.ticks:
            ends[active] = k
            episode.faults.extend(time_limit_records(
                phase, sstate.stopped | ~active, float(np.max(now)) + cfg.dt, cfg.max_time))
            fault_ticks.extend([k] * (len(episode.faults) - len(fault_ticks)))
    ends[ends < 0] = len(episode.ticks) - 1
    return episode, ends, fault_ticks


class RowTicks(Sequence):
    """Row ``row`` of a batch's per-tick records up to and with tick ``end``, each tick's
    dict cut to the row when it is read: the campaign reads a row's ticks only through its
    stacked arrays, so the batch does not copy every tick for every row."""

    def __init__(self, ticks: list[dict[str, Any]], row: int, end: int):
        self._ticks, self._row, self._len = ticks, row, end + 1

    def __len__(self) -> int:
        return self._len

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(self._len))]
        if not -self._len <= k < self._len:
            raise IndexError(k)
        r = self._row
        return {key: (v[r:r + 1] if isinstance(v, np.ndarray) and v.ndim else v)
                for key, v in self._ticks[k % self._len].items()}


def _row_episode(episode: Episode, stacked, fault_ticks, row: int, end: int) -> Episode:
    """Row ``row`` of a batch's record, up to and with tick ``end``, as a one-row Episode
    (its fault records renumbered to row 0); ``stacked``: the batch's ``arrays()``."""
    ticks = RowTicks(episode.ticks, row, end)
    truth = [[per_row[row]] for per_row in episode.truth[:end + 1]]
    faults = [dict(f, row=0) for f, k in zip(episode.faults, fault_ticks)
              if f.get("row") == row and k <= end]
    mine = {key: v[:end + 1, row:row + 1] for key, v in stacked.items()}
    return Episode(ticks=ticks, truth=truth, faults=faults, stacked=mine)


def time_limit_records(phase, stopped, now: float, max_time: float) -> list[dict]:
    """A ``time_limit`` fault record for each row neither done nor stopped when the time ran out."""
    working = ~(cycle.among(np.asarray(phase), cycle.TERMINAL) | stopped)
    return [sf.fault_record(row, now, sf.TIME_LIMIT,
                            f"{max_time:g} s ran out in {cycle.PHASES[int(phase[row])]}")
            for row in np.flatnonzero(working)]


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
