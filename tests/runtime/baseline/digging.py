"""The fuzzy digging controller (arm-digging mode, paper §2).

A planned path in the dig plane (enter from the start point down to the dig depth, then
drag toward the machine) is followed by a commanded tip target. Each tick the sensors are
scaled into the ruleset's universes, the compiled kernel runs once for the whole batch,
and its outputs move the target:

- ``Δz`` / ``Δx``: increments of the tip position (x along the dig direction, z up),
  accumulated as an offset from the plan; without rule action the offset relaxes back to
  the plan with time constant ``relax_tau`` (so after lifting over a rock the bucket
  returns to its depth);
- ``Δvx`` (or ``Δv``) / ``Δvz``: increments of the tip speed along the path / upward.

Events and counters come from the ruleset: ``return_to_start`` sends the bucket back to
the dig start; the dig ends when the path is done or the bucket is full. Nothing here
knows about rocks: lifting over, digging deeper and giving up are the rules' doing.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from . import arm
from .controller import Commands, Obs
from .kernel_io import IoSpec, effect_of, kernel_inputs

# digging modes, per row
DIGGING, RETURNING, FINISHED, RETURNED = 0, 1, 2, 3
MODE_NAMES = ("digging", "returning", "finished", "returned")
RETURN_EVENT = "return_to_start"


@dataclass(frozen=True)
class DigPlan:
    """Start point (r, z) above the ground, depth below the surface, drag length, speed,
    bucket pitch. The path goes down from the start point to the dig depth, then drags
    toward the machine."""

    start: tuple[float, float]
    depth: float
    length: float
    speed: float = 0.10  # m/s along the path
    pitch: float = -2.0  # rad, bucket pitch while dragging
    entry: float = 0.0  # m, horizontal run of the entry from the start point down to depth
    surface: float = 0.0  # m, ground height

    def waypoints(self) -> np.ndarray:
        r0, z0 = self.start
        bottom = self.surface - self.depth
        return np.array([[r0, z0], [r0 - self.entry, bottom],
                         [r0 - self.entry - self.length, bottom]])


def path_point(points: np.ndarray, s: np.ndarray):
    """(N, 2) points and (N, 2) unit tangents at arc lengths s along a polyline."""
    seg = np.diff(points, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    s = np.clip(s, 0.0, cum[-1])
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    frac = (s - cum[k]) / seg_len[k]
    tangent = seg[k] / seg_len[k][:, None]
    return points[k] + frac[:, None] * seg[k], tangent


def distance_to_path(points: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Shortest distance of each (M, 2) point to the polyline."""
    best = np.full(len(xy), np.inf)
    for a, b in zip(points[:-1], points[1:]):
        ab = b - a
        t = np.clip(((xy - a) @ ab) / (ab @ ab), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(xy - (a + t[:, None] * ab), axis=1))
    return best


@dataclass(frozen=True)
class DiggingConfig:
    kernel: Any  # compiled Kernel: input_names, init_state, step_traced, named
    io: IoSpec
    plan: DigPlan
    arm: arm.ArmConfig = field(default_factory=arm.ArmConfig)
    dt: float = 0.01
    # output gains when the ruleset gives no physical scale: value at universe 1.0
    gains: dict[str, float] = field(default_factory=lambda: {
        "dx": 0.03, "dz": 0.03, "dvx": 0.002, "dv": 0.002, "dvz": 0.002})
    relax_tau: float = 1.5  # s, decay of the path correction when no rule pushes
    # m, bounds of the vertical correction: 20 cm below the plan takes the bucket's lip (which
    # stands ~4 cm above the teeth at the drag pitch) under a lab-size stone 0.2 m deep; at 15 cm
    # it caught the bottom edge of the larger ones and shoved them sideways. Deeper, the cut
    # itself loads the arm like a stone (p3 > 10 MPa)
    dz_range: tuple[float, float] = (-0.20, 0.45)
    # m, bounds of the along-path correction: a back-off of up to 10 cm frees a lip that rests on
    # a stone's edge; unbounded, faint repeated back-offs held the target behind a stalled tip
    dx_range: tuple[float, float] = (-0.10, 0.05)
    speed_range: tuple[float, float] = (0.03, 0.25)  # m/s
    lead_max: float = 0.02  # m, the target waits when the tip lags more than this
    # m, the plan also waits when the tip lags the plan point by lead_max + this: without it a
    # back-off (target behind the plan) let the plan run on and 'finish' with the bucket stuck
    run_ahead_max: float = 0.05
    fill_full: float = 0.95
    dp_window: int = 5  # ticks between the two samples of Δp (the paper leaves the period open)
    # Δp as the difference of the means of the last two dp_window windows, not of two samples:
    # with two samples a contact rattle (a bucket resting on a stone) read as a sharp rise and
    # raised the obstacle fact; False gives the paper's literal two-sample difference
    dp_mean: bool = True
    return_speed: float = 0.2  # m/s
    return_tol: float = 0.03  # m
    # m, the way back waits while the tip lags its target by more than this: run ahead, it lifted
    # a bucket whose lip was still under the stone before backing it out, and jammed it there
    return_lead: float = 0.05


@dataclass(frozen=True)
class DigState:
    mode: np.ndarray  # (N,) int
    s: np.ndarray  # (N,) progress along the plan (m)
    dz: np.ndarray  # (N,) vertical correction (m)
    dx: np.ndarray  # (N,) along-path correction (m)
    speed: np.ndarray  # (N,) m/s
    target: np.ndarray  # (N, 2) commanded tip (r, z)
    joints: np.ndarray  # (N, 3) joint targets th2..th4
    p_prev: np.ndarray  # (N, W, 3) the last W head pressures, oldest first (for Δp; W = 2 dp_window
    # with dp_mean, else dp_window)
    kernel: Any
    tries: np.ndarray  # (N,) the ruleset's counter (0 when it has none)
    return_tries: np.ndarray  # (N,) counter value when return_to_start was raised (-1: never)


def init_dig(cfg: DiggingConfig, obs: Obs) -> DigState:
    n = obs.batch
    start = np.asarray(cfg.plan.waypoints()[0], float)
    return DigState(
        mode=np.zeros(n, int), s=np.zeros(n), dz=np.zeros(n), dx=np.zeros(n),
        speed=np.full(n, cfg.plan.speed), target=np.tile(start, (n, 1)),
        joints=np.array(obs.theta[:, 1:], float),
        p_prev=np.repeat(np.asarray(obs.p_head, float)[:, None, :],
                         cfg.dp_window * (2 if cfg.dp_mean else 1), axis=1),
        kernel=cfg.kernel.init_state(n), tries=np.zeros(n, int), return_tries=np.full(n, -1),
    )


def _effects(cfg: DiggingConfig, outputs) -> dict[str, np.ndarray]:
    out = {}
    for name, value in outputs.items():
        eff = effect_of(name)
        spec = cfg.io.output(name)
        if eff is None or spec is None:
            continue
        out[eff] = spec.to_physical(np.asarray(value, float), cfg.gains.get(eff, 1.0))
    return out


def _names(kernel, attr: str) -> list[str]:
    """Event/counter/fact names: on the kernel itself or on its IR."""
    names = getattr(kernel, attr, None)
    if names is None:
        names = getattr(getattr(kernel, "ir", None), attr, ())
    return list(names)


def _counter(trace, kernel, name="tries") -> np.ndarray | None:
    counters = trace.get("counters")
    if counters is None:
        return None
    if isinstance(counters, dict):
        return np.asarray(counters[name]) if name in counters else None
    names = _names(kernel, "counter_names")
    return np.asarray(counters)[:, names.index(name)] if name in names else None


def _event(trace, kernel, name) -> np.ndarray | None:
    events = trace.get("events")
    names = _names(kernel, "event_names")
    if events is None or name not in names:
        return None
    return np.asarray(events)[:, names.index(name)].astype(bool)


def dig_step(cfg: DiggingConfig, state: DigState, obs: Obs):
    """One tick for the batch: returns (state, Commands, trace)."""
    dt = cfg.dt
    p = np.asarray(obs.p_head, float)
    # Δp over dp_window control ticks (50 ms): a per-tick difference of a noisy 100 Hz signal
    # crosses the "L" threshold several times during one rise, which counted as many tries;
    # with dp_mean, between the means of the last two windows (one rise still reads as one)
    p_hist = np.concatenate([state.p_prev[:, 1:], p[:, None, :]], axis=1)
    if cfg.dp_mean:
        w = cfg.dp_window
        dp = p_hist[:, w:].mean(axis=1) - p_hist[:, :w].mean(axis=1)
    else:
        dp = p - state.p_prev[:, 0]
    x = kernel_inputs(cfg.io, obs, dp)
    kstate, y, ktrace = cfg.kernel.step_traced(state.kernel, x)
    outputs, ktrace = cfg.kernel.named(y), ktrace._asdict()
    eff = _effects(cfg, outputs)
    digging = state.mode == DIGGING

    # rule effects, only while digging
    zero = np.zeros(obs.batch)
    dz = state.dz + np.where(digging, eff.get("dz", zero) + eff.get("dvz", zero) * dt, 0.0)
    dz = np.clip(dz - dz * dt / cfg.relax_tau, *cfg.dz_range)
    dx = state.dx + np.where(digging, eff.get("dx", zero), 0.0)
    dx = np.clip(dx - dx * dt / cfg.relax_tau, *cfg.dx_range)
    dv = eff.get("dvx", eff.get("dv", zero))
    speed = np.clip(state.speed + np.where(digging, dv, 0.0), *cfg.speed_range)

    points = cfg.plan.waypoints()
    total = float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
    # the plan waits while the tip lags *along* the path (held back by a stall), behind the
    # target or too far behind the plan point; a vertical lag (resting on something) must not
    # stop it, or the dig could never go on
    base_now, tangent_now = path_point(points, state.s)
    lag = np.sum((state.target - obs.tip_rz) * tangent_now, axis=1)
    ahead = np.sum((base_now - obs.tip_rz) * tangent_now, axis=1)
    moving = (lag < cfg.lead_max) & (ahead < cfg.lead_max + cfg.run_ahead_max)
    s = state.s + np.where(digging & moving, speed * dt, 0.0)
    base, _ = path_point(points, s)
    # Δx along the drag direction (the last segment's), as the runtime moves it
    seg = np.diff(points, axis=0)
    drag = seg[-1] / np.linalg.norm(seg, axis=1)[-1]
    dig_target = base + drag * dx[:, None] + np.stack([zero, dz], axis=1)

    mode = state.mode.copy()
    tries = _counter(ktrace, cfg.kernel)
    tries = state.tries if tries is None else np.asarray(tries, int)
    give_up = _event(ktrace, cfg.kernel, RETURN_EVENT)
    give_up = np.zeros(obs.batch, bool) if give_up is None else give_up
    start_return = digging & give_up
    # the give-up rule read the counter as of the previous tick (docs/semantics.md §6)
    return_tries = np.where(start_return, state.tries, state.return_tries)
    done = digging & ~give_up & ((s >= total) | (obs.fill >= cfg.fill_full))
    mode = np.where(start_return, RETURNING, np.where(done, FINISHED, mode))

    # returning: back out along the drag at the current depth (straight up could be under
    # the stone), then up to the dig start, at return_speed
    start = points[0]
    # the way back starts from the tip, not from a dig target the stalled tip never reached
    # (from there the wait below could hold it for good)
    origin = np.where(start_return[:, None], obs.tip_rz, state.target)
    back_out = np.abs(start[0] - origin[:, 0]) > 1e-3
    via = np.where(back_out[:, None], np.column_stack([np.full(obs.batch, start[0]),
                                                       origin[:, 1]]), start)
    to_via = via - origin
    dist = np.linalg.norm(to_via, axis=1)
    keeping_up = np.linalg.norm(origin - obs.tip_rz, axis=1) < cfg.return_lead
    reach = np.where(keeping_up, np.minimum(dist, cfg.return_speed * dt), 0.0)
    step = reach[:, None] * to_via / np.maximum(dist, 1e-9)[:, None]
    ret_target = origin + step
    returning = mode == RETURNING
    arrived = returning & (np.linalg.norm(obs.tip_rz - start, axis=1) < cfg.return_tol)
    mode = np.where(arrived, RETURNED, mode)

    dig_on = digging & ~start_return  # a row that starts back this tick already heads back
    target = np.where(dig_on[:, None], dig_target, np.where(returning[:, None], ret_target, state.target))
    rzp = np.column_stack([target, np.full(obs.batch, cfg.plan.pitch)])
    joints, reachable = arm.joint_targets(rzp, state.joints, cfg.arm)
    rate = (joints - state.joints) / dt
    omega = arm.track(obs.theta[:, 1:], joints, rate, cfg.arm)
    held = (mode == FINISHED) | (mode == RETURNED)
    omega = np.where(held[:, None], 0.0, omega)
    cmds = Commands(omega, np.full(obs.batch, np.nan), np.zeros(obs.batch))

    new = replace(state, mode=mode, s=s, dz=dz, dx=dx, speed=speed, target=target, joints=joints,
                  p_prev=p_hist, kernel=kstate, tries=tries, return_tries=return_tries)
    trace = {"mode": mode, "s": s, "dz": dz, "target": target, "reachable": reachable,
             "return_tries": return_tries,
             "tries": tries, "rules": ktrace.get("rules"), "facts": ktrace.get("facts"),
             "events": ktrace.get("events"), "outputs": outputs}
    return new, cmds, trace


@dataclass(frozen=True)
class DiggingController:
    cfg: DiggingConfig

    def init(self, obs: Obs) -> DigState:
        return init_dig(self.cfg, obs)

    def step(self, state: DigState, obs: Obs):
        return dig_step(self.cfg, state, obs)
