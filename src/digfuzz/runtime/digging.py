"""The fuzzy digging controller (arm-digging mode, paper §2).

A planned path in the dig plane (enter from the start point down to the dig depth, then
drag toward the machine) is followed by a commanded tip target. Each tick the sensors are
scaled into the ruleset's universes, the compiled kernel runs once for the whole batch,
and its outputs move the target:

- ``Δz`` / ``Δx``: increments of the tip position (x along the dig direction, z up),
  accumulated as an offset from the plan; without rule action the offset relaxes back to
  the plan with time constant ``relax_tau`` (so after lifting over a rock the bucket
  returns to its depth);
- ``Δvx`` (or ``Δv``) / ``Δvz``: increments of the tip speed along the path / upward;
- a ``bucket.dcurl`` output: increments of the bucket's curl (closing it about its pivot),
  an offset from the plan's pitch that relaxes like the others and that the way back opens
  first; the tip is compared with the target at the plan's pitch (``uncurled_tip``). A
  ruleset that drives no such channel digs at the plan's pitch.

Which output drives which effect, and which event gives up, come from the ruleset's
bindings and roles (kernel_io, the contract): the give-up event sends the bucket back to
the dig start; the dig ends when the path is done or the bucket is full. Nothing here
knows about rocks: lifting over, digging deeper and giving up are the rules' doing.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from . import arm
from .controller import Commands, Obs
from ..contract import TRIES, MachineProfile
from .kernel_io import KernelIo

# digging modes, per row
DIGGING, RETURNING, FINISHED, RETURNED = 0, 1, 2, 3
MODE_NAMES = ("digging", "returning", "finished", "returned")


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
        """(P, 2) points; (N, P, 2) for a plan of rows (``start`` (N, 2))."""
        start = np.asarray(self.start, float)
        r0, z0 = start[..., 0], start[..., 1]
        bottom = np.broadcast_to(np.asarray(self.surface - self.depth, float), r0.shape)
        corner = lambda r, z: np.stack([r, z], axis=-1)  # noqa: E731
        return np.stack([corner(r0, z0), corner(r0 - self.entry, bottom),
                         corner(r0 - self.entry - self.length, bottom)], axis=-2)

    @classmethod
    def of_rows(cls, plans) -> DigPlan:
        """One plan whose start is per row ((N, 2)), for a batch of episodes whose jitter
        moved the start only; every other field must agree (ValueError naming it)."""
        plans = tuple(plans)
        first = plans[0]
        for name in ("depth", "length", "speed", "pitch", "entry", "surface"):
            if any(getattr(p, name) != getattr(first, name) for p in plans):
                raise ValueError(f"the rows' dig plans differ in {name}: one batch needs one")
        return replace(first, start=np.array([p.start for p in plans], float))


@dataclass(frozen=True, eq=False)
class PathGeometry:
    """A polyline's segments, their lengths and unit tangents, and its arc-length table:
    computed once per plan (the tick only looks them up)."""

    points: np.ndarray  # (P, 2)
    seg: np.ndarray  # (P-1, 2)
    seg_len: np.ndarray  # (P-1,)
    tangent: np.ndarray  # (P-1, 2) seg / seg_len
    cum: np.ndarray  # (P,) arc length at each point
    total: float  # path length
    # per segment: start arc length, length, start point, seg, tangent (one gather per call)
    table: np.ndarray  # (P-1, 8)

    @classmethod
    def of(cls, points: np.ndarray) -> PathGeometry:
        """The geometry of one polyline (P, 2), or of one per row (N, P, 2): then every
        field gains a leading row axis and ``total`` is (N,)."""
        points = np.asarray(points, float)
        if points.ndim == 3:
            rows = [cls.of(p) for p in points]  # each row's numbers exactly as alone
            stacked = {f.name: np.stack([getattr(r, f.name) for r in rows])
                       for f in fields(cls)}
            return cls(**stacked)
        seg = np.diff(points, axis=0)
        seg_len = np.linalg.norm(seg, axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg_len)])
        tangent = seg / seg_len[:, None]
        table = np.column_stack([cum[:-1], seg_len, points[:-1], seg, tangent])
        return cls(points, seg, seg_len, tangent, cum,
                   float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1))), table)

    @property
    def start(self) -> np.ndarray:
        """The first point: (2,), or (N, 2) per row."""
        return self.points[..., 0, :]

    @property
    def last_tangent(self) -> np.ndarray:
        """The last segment's unit tangent: (2,), or (N, 2) per row."""
        return self.tangent[..., -1, :]

    def at(self, s: np.ndarray):
        """(N, 2) points and (N, 2) unit tangents at arc lengths s (s clipped onto the path;
        min/max where np.clip would give +0 for a -0 at the start: the same point)."""
        if self.table.ndim == 3:
            return self._at_rows(s)
        s = np.minimum(np.maximum(s, 0.0), self.cum[-1])
        # 0 <= s <= cum[-1] (or NaN, sorted last): the segment index is in [0, P-1]
        k = np.minimum(self.cum.searchsorted(s, "right") - 1, len(self.table) - 1)
        row = self.table.take(k, axis=0)
        frac = (s - row[:, 0]) / row[:, 1]
        return row[:, 2:4] + frac[:, None] * row[:, 4:6], row[:, 6:8]

    def _at_rows(self, s: np.ndarray):
        """``at`` where each row has its own polyline: the same segment choice and numbers
        (searchsorted "right" counts the breakpoints <= s; NaN sorts last)."""
        s = np.minimum(np.maximum(s, 0.0), self.cum[:, -1])
        last = self.table.shape[1] - 1
        k = np.count_nonzero(self.cum <= s[:, None], axis=1) - 1
        k = np.where(np.isnan(s), last, np.minimum(k, last))
        row = self.table[np.arange(len(s)), k]
        frac = (s - row[:, 0]) / row[:, 1]
        return row[:, 2:4] + frac[:, None] * row[:, 4:6], row[:, 6:8]


def path_point(points: np.ndarray, s: np.ndarray):
    """(N, 2) points and (N, 2) unit tangents at arc lengths s along a polyline."""
    return PathGeometry.of(points).at(s)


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
    kernel: Any  # contract.KernelLike: a signature bound to ``profile``, init_state, step
    profile: MachineProfile  # the machine's signals, channels (with their gains) and roles
    plan: DigPlan
    arm: arm.ArmConfig = field(default_factory=arm.ArmConfig)
    dt: float = 0.01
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
    # m, while the tip stands more than dive_gate above its target (the rules take the bucket
    # down), the target leads it along the drag by at most dive_lead: pulled forward harder, a
    # long bucket's lip drags on a stone's face and goes no deeper. None: no cap (the lab rig)
    dive_gate: float = 0.02
    dive_lead: float | None = None
    # rad, bounds of the curl offset (closing the bucket about its pivot from the drag pitch):
    # never opened past the drag pitch; 0.8 rad closed keeps a stone that broke out on the lip
    # from rolling off as the bucket rises (docs/runtime.md, "The 20 t machine's curl")
    curl_range: tuple[float, float] = (0.0, 0.8)
    # rad/s, the way back first opens a closed bucket at this rate (about its pivot, the way it
    # closed): backed out closed, its teeth hooked under an immovable stone
    return_open: float = 1.0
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
    # the rule strengths in the trace (the loop records them; off, the kernel's readout is
    # shorter and the trace's "rules" is None)
    trace_rules: bool = True
    # a compiled Kernel is called through its single-call path (Kernel.tick: one packed call
    # per tick); False, or a kernel without one, goes through kernel.step
    fast_kernel: bool = True

    @functools.cached_property
    def path(self) -> PathGeometry:
        """The plan's polyline, computed once (the plan is frozen)."""
        return PathGeometry.of(self.plan.waypoints())

    @functools.cached_property
    def kio(self) -> KernelIo:
        """The scalings and effects as arrays, and how the kernel is called."""
        return KernelIo.build(self.kernel, self.profile, fast=self.fast_kernel,
                              rules=self.trace_rules)


@dataclass(frozen=True)
class DigState:
    mode: np.ndarray  # (N,) int
    s: np.ndarray  # (N,) progress along the plan (m)
    dz: np.ndarray  # (N,) vertical correction (m)
    dx: np.ndarray  # (N,) along-path correction (m)
    curl: np.ndarray  # (N,) curl offset (rad, closing the bucket from the plan's pitch)
    speed: np.ndarray  # (N,) m/s
    target: np.ndarray  # (N, 2) commanded tip (r, z)
    joints: np.ndarray  # (N, 3) joint targets th2..th4
    p_prev: np.ndarray  # (N, W, 3) the last W head pressures, oldest first (for Δp; W = 2 dp_window
    # with dp_mean, else dp_window)
    kernel: Any
    tries: np.ndarray  # (N,) the ruleset's tries counter (its role)
    return_tries: np.ndarray  # (N,) counter value when the give-up event was raised (-1: never)


def init_dig(cfg: DiggingConfig, obs: Obs) -> DigState:
    n = obs.batch
    start = cfg.path.start
    return DigState(
        mode=np.zeros(n, int), s=np.zeros(n), dz=np.zeros(n), dx=np.zeros(n), curl=np.zeros(n),
        speed=np.full(n, cfg.plan.speed), target=np.array(np.broadcast_to(start, (n, 2))),
        joints=np.array(obs.theta[:, 1:], float),
        p_prev=np.repeat(np.asarray(obs.p_head, float)[:, None, :],
                         cfg.dp_window * (2 if cfg.dp_mean else 1), axis=1),
        kernel=cfg.kio.init_state(n), tries=np.zeros(n, int), return_tries=np.full(n, -1),
    )


def dig_step(cfg: DiggingConfig, state: DigState, obs: Obs):
    """One tick for the batch: returns (state, Commands, trace)."""
    p_hist, dp = pressure_change(cfg, state, np.asarray(obs.p_head, float))
    kstate, eff, tries, give_up, (rules, facts, events, outputs) = cfg.kio.run(
        state.kernel, obs, dp)
    digging = state.mode == DIGGING
    tip = uncurled_tip(cfg, obs, state.curl)
    dz, dx, curl, speed = rule_effects(cfg, state, eff, digging)
    s, dig_target = path_progress(cfg, state, tip, digging, speed, dx, dz)
    mode, start_return, return_tries = next_mode(cfg, state, obs, digging, give_up, s)
    target, mode = next_target(cfg, state, tip, mode, digging & ~start_return, start_return,
                               dig_target)
    joints, reachable, cmds = arm_command(cfg, state, obs, target, mode, curl)
    new = DigState(mode=mode, s=s, dz=dz, dx=dx, curl=curl, speed=speed, target=target,
                   joints=joints, p_prev=p_hist, kernel=kstate, tries=tries,
                   return_tries=return_tries)
    trace = {"mode": mode, "s": s, "dz": dz, "curl": curl, "target": target,
             "reachable": reachable, "return_tries": return_tries, TRIES: tries, "rules": rules,
             "facts": facts, "events": events, "outputs": outputs}
    return new, cmds, trace


def pressure_change(cfg: DiggingConfig, state: DigState, p: np.ndarray):
    """(pressure history, Δp (N, 3)). Δp over dp_window control ticks (50 ms): a per-tick
    difference of a noisy 100 Hz signal crosses "L" several times during one rise, which
    counted as many tries; with dp_mean, between the means of the last two windows (one
    rise still reads as one)."""
    p_hist = np.concatenate([state.p_prev[:, 1:], p[:, None, :]], axis=1)
    if cfg.dp_mean:
        w = cfg.dp_window  # a mean is a sum over the axis, then / w (np.mean, without its wrapper)
        dp = np.add.reduce(p_hist[:, w:], axis=1) / w - np.add.reduce(p_hist[:, :w], axis=1) / w
    else:
        dp = p - state.p_prev[:, 0]
    return p_hist, dp


def rule_effects(cfg: DiggingConfig, state: DigState, eff: np.ndarray, digging: np.ndarray):
    """(dz, dx, curl, speed): the corrections the rules move, only while digging (eff columns:
    kernel_io.EFFECTS), relaxing toward the plan and bounded; min/max bound like np.clip
    (the bounds are not 0), without its wrapper."""
    dt = cfg.dt
    # np.count_nonzero: the cheapest "how many" of a small bool array
    all_dig = np.count_nonzero(digging) == len(digging)
    dz = state.dz + _while(digging, all_dig, eff[:, 1] + eff[:, 3] * dt)
    lo, hi = cfg.dz_range
    dz = np.minimum(np.maximum(dz - dz * dt / cfg.relax_tau, lo), hi)
    dx = state.dx + _while(digging, all_dig, eff[:, 0])
    lo, hi = cfg.dx_range
    dx = np.minimum(np.maximum(dx - dx * dt / cfg.relax_tau, lo), hi)
    curl = state.curl
    if np.count_nonzero(curl) or np.count_nonzero(eff[:, 4]):  # at rest (no curl driven): 0
        curl = curl + _while(digging, all_dig, eff[:, 4])
        curl = np.where(state.mode == RETURNING, np.maximum(curl - cfg.return_open * dt, 0.0), curl)
        lo, hi = cfg.curl_range
        curl = np.minimum(np.maximum(curl - curl * dt / cfg.relax_tau, lo), hi)
    lo, hi = cfg.speed_range
    speed = np.minimum(np.maximum(state.speed + _while(digging, all_dig, eff[:, 2]), lo), hi)
    return dz, dx, curl, speed


def path_progress(cfg: DiggingConfig, state: DigState, tip, digging, speed, dx, dz):
    """(s, dig target): the plan point moves on unless the tip (``uncurled_tip``) lags
    *along* the path (held back by a stall), behind the target or too far behind the plan
    point; a vertical lag (resting on something) must not stop it, or the dig could never
    go on."""
    path = cfg.path
    base_now, tangent_now = path.at(state.s)
    lag = np.add.reduce((state.target - tip) * tangent_now, axis=1)
    ahead = np.add.reduce((base_now - tip) * tangent_now, axis=1)
    moving = (lag < cfg.lead_max) & (ahead < cfg.lead_max + cfg.run_ahead_max)
    s = state.s + np.where(digging & moving, speed * cfg.dt, 0.0)
    base, _ = path.at(s)
    # Δx is the paper's tooth increment in x, the horizontal dig direction (the drag's), not the
    # local path tangent: on the vertical entry a back-off along the tangent went up, cancelled
    # rule 4's push down, and left a lip that had landed on a stone's top resting there
    dig_target = base + path.last_tangent * dx[:, None]
    dig_target[:, 1] += dz  # (r + 0.0 before: the same number, r is never -0)
    if cfg.dive_lead is not None:
        dig_target = _dive_cap(cfg, tip, dig_target)
    return s, dig_target


def _dive_cap(cfg: DiggingConfig, tip: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The target, moved back along the drag so that it leads a diving tip by at most
    dive_lead (DiggingConfig)."""
    tangent = cfg.path.last_tangent
    lead = np.add.reduce((target - tip) * tangent, axis=1)
    diving = tip[:, 1] - target[:, 1] > cfg.dive_gate
    excess = np.where(diving & (lead > cfg.dive_lead), lead - cfg.dive_lead, 0.0)
    return target - tangent * excess[:, None]


def next_mode(cfg: DiggingConfig, state: DigState, obs: Obs, digging, give_up, s):
    """(mode, rows that start back this tick, tries counted at the give-up): the give-up
    event sends a digging row back; the path's end or a full bucket finishes it. The
    give-up rule read the counter as of the previous tick (docs/semantics.md §6)."""
    start_return = digging & give_up
    return_tries = np.where(start_return, state.tries, state.return_tries)
    done = digging & ~give_up & ((s >= cfg.path.total) | (obs.fill >= cfg.fill_full))
    mode = np.where(start_return, RETURNING, np.where(done, FINISHED, state.mode))
    return mode, start_return, return_tries


def next_target(cfg: DiggingConfig, state: DigState, tip, mode, dig_on, start_return,
                dig_target):
    """(commanded tip, mode): the dig target while digging (a row that starts back this
    tick already heads back), the way back while returning, else where it was; a row back
    at the start is RETURNED."""
    returning = mode == RETURNING
    if not np.count_nonzero(returning):
        return np.where(dig_on[:, None], dig_target, state.target), mode
    ret_target, arrived = _way_back(cfg, state, tip, start_return, returning)
    target = np.where(dig_on[:, None], dig_target,
                      np.where(returning[:, None], ret_target, state.target))
    return target, np.where(arrived, RETURNED, mode)


def arm_command(cfg: DiggingConfig, state: DigState, obs: Obs, target, mode, curl):
    """(joint targets, reachable, Commands): the tip target through the arm's IK at the
    plan's pitch, closed by the curl offset about the bucket's pivot, and its tracking law;
    finished and returned rows hold still."""
    n = len(target)
    rzp = np.empty((n, 3))
    rzp[:, :2] = target
    rzp[:, 2] = cfg.plan.pitch
    if np.count_nonzero(curl):
        # an uncurled row keeps its pose to the bit, whatever the other rows do
        rzp = np.where((curl != 0.0)[:, None], curled(cfg, rzp, curl), rzp)
    joints, reachable = arm.joint_targets(rzp, state.joints, cfg.arm)
    rate = (joints - state.joints) / cfg.dt
    omega = arm.track(obs.theta[:, 1:], joints, rate, cfg.arm)
    held = (mode == FINISHED) | (mode == RETURNED)
    if np.count_nonzero(held):
        omega = np.where(held[:, None], 0.0, omega)
    return joints, reachable, Commands(omega, np.full(n, np.nan), np.zeros(n))


def uncurled_tip(cfg: DiggingConfig, obs: Obs, curl: np.ndarray) -> np.ndarray:
    """(N, 2) where the teeth would be at the plan's pitch about the bucket's present pivot,
    for the rows the curl has turned (by as much of it as the bucket did turn, read from its
    joint angles: a bucket pressed against a stone may not): the frame of the dig target,
    which ``arm_command`` turns by the curl. The tip itself where no row is curled."""
    if not np.count_nonzero(curl):
        return obs.tip_rz
    theta = np.asarray(obs.theta, float)
    pitch = theta[:, 1] - theta[:, 2] - theta[:, 3]  # the bucket's, as kinematics.link_angles
    turned = np.minimum(np.maximum(cfg.plan.pitch - pitch, 0.0), curl)
    back = curled(cfg, np.column_stack([obs.tip_rz, cfg.plan.pitch - turned]), -turned)[:, :2]
    return np.where((turned > 0.0)[:, None], back, obs.tip_rz)


def commanded_tip(cfg: DiggingConfig, state: DigState) -> np.ndarray:
    """(N, 2) where the arm is sent: the target turned by the curl (the target itself where
    no row is curled)."""
    if not np.count_nonzero(state.curl):
        return state.target
    pitch = np.full(len(state.curl), cfg.plan.pitch)
    turned = curled(cfg, np.column_stack([state.target, pitch]), state.curl)[:, :2]
    return np.where((state.curl != 0.0)[:, None], turned, state.target)


def curled(cfg: DiggingConfig, rzp: np.ndarray, curl: np.ndarray) -> np.ndarray:
    """(N, 3) tip poses (r, z, pitch) turned by ``curl`` rad toward the closed bucket about
    the bucket's pivot, which stays where the uncurled pose puts it: the teeth sweep up
    through what lies on the lip, as when an operator closes the bucket."""
    chord = cfg.arm.machine.lengths[2] * np.column_stack([np.cos(rzp[:, 2]), np.sin(rzp[:, 2])])
    pitch = rzp[:, 2] - curl
    turned = cfg.arm.machine.lengths[2] * np.column_stack([np.cos(pitch), np.sin(pitch)])
    return np.column_stack([rzp[:, :2] - chord + turned, pitch])


def _while(mask, everyone: bool, v):
    """np.where(mask, v, 0.0); v itself when every row is in (the same numbers)."""
    return v if everyone else np.where(mask, v, 0.0)


def _way_back(cfg: DiggingConfig, state: DigState, tip, start_return, returning):
    """(target, arrived) of the returning rows: back out along the drag at the current
    depth (straight up could be under the stone), then up to the dig start, at
    return_speed. Computed for every row (the others' values are not used)."""
    dt = cfg.dt
    start = cfg.path.start
    # the way back starts from the tip, not from a dig target the stalled tip never reached
    # (from there the wait below could hold it for good)
    origin = np.where(start_return[:, None], tip, state.target)
    back_out = np.abs(start[..., 0] - origin[:, 0]) > 1e-3
    to_via = np.empty_like(origin)  # to (start r, own z) when backing out, else to the start
    to_via[:, 0] = start[..., 0] - origin[:, 0]
    to_via[:, 1] = np.where(back_out, origin[:, 1], start[..., 1]) - origin[:, 1]
    dist = _norm(to_via)
    keeping_up = _norm(origin - tip) < cfg.return_lead
    reach = np.where(keeping_up, np.minimum(dist, cfg.return_speed * dt), 0.0)
    step = reach[:, None] * to_via / np.maximum(dist, 1e-9)[:, None]
    arrived = returning & (_norm(tip - start) < cfg.return_tol)
    return origin + step, arrived


def _norm(v: np.ndarray) -> np.ndarray:
    """np.linalg.norm(v, axis=1) for real (N, k) v: the same sum of squares and root."""
    return np.sqrt(np.add.reduce(v * v, axis=1))


@dataclass(frozen=True)
class DiggingController:
    cfg: DiggingConfig

    def init(self, obs: Obs) -> DigState:
        return init_dig(self.cfg, obs)

    def step(self, state: DigState, obs: Obs):
        return dig_step(self.cfg, state, obs)
