"""Rule-independent watchdogs: what the safety layer checks over time, beyond one tick.

Batched over a leading row axis, pure numpy: a frozen config whose every threshold comes
from the machine profile (``WatchdogConfig.for_machine``, sim.config.Machine), an explicit
state and one pure step function. Per row:

- ``relief_too_long``: a cylinder side (head or rod pressure) at ``relief_band`` x relief or
  above for ``stall_time`` s;
- ``transport_overload``: in a transport phase, a cylinder side above ``load_margin`` x what
  holding the loaded bucket still needs (``hold_pressures``) for ``load_time`` s, or a swing
  torque command of ``swing_torque`` or more, one way, for longer than a free swing could
  keep it up (``swing_time``);
- ``no_progress``: the tip off its current target by more than ``progress_tol`` and not
  ``progress_tol`` nearer it for ``stall_time`` s (the target comes from the controller);
- ``too_slow``: a row the controller says moves at a pace the runtime plans (``paced``:
  the way back) nearing its target so slowly that, at the best pace of its last
  ``pace_steps`` progress steps, it would not get there before the episode's time limit
  (the deadline comes from the loop; without one, or without ``paced``, no such check).

A trip is latched. From then on the row's command is a back-off: each cylinder whose
pressure is above its free-motion bound moves the way that relieves it, at
``backoff_fraction`` of its flow-limited speed, until it is below the bound (a zero velocity
command alone would keep the servo's deflection, and with it the push); the swing, if a
torque tripped, turns back at ``backoff_fraction`` of its speed limit; everything else is 0.
After ``backoff_time`` (or once nothing is left to relieve) the row halts: the safety layer
latches it like an all-stop. Every trip is a fault record with its cause.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from . import cycle
from . import safety as sf
from ..sim.config import G, Machine, swing_inertia

# kg/m^3: a granite stone filling the bucket, the heaviest payload it can carry (soils are lighter)
PAYLOAD_DENSITY = 2650.0
STRETCHED = (0.0, 0.0, 0.0, 0.0)  # rad: boom level, arm and bucket in line with it
SIDES = ("head", "rod")
CYLINDERS = ("boom", "arm", "bucket")


@dataclass(frozen=True)
class WatchdogConfig:
    relief: float  # Pa, the implement relief pressure
    # per cylinder (boom, arm, bucket): the triangle law of sim.config.Cylinder
    pin_a: tuple[float, float, float]  # m
    pin_b: tuple[float, float, float]  # m
    gamma_lo: tuple[float, float, float]  # rad, pin angle at the joint's lower limit
    ratio: tuple[float, float, float]
    theta_lo: tuple[float, float, float]  # rad, joint lower limits (theta2..theta4)
    area_head: tuple[float, float, float]  # m^2
    area_rod: tuple[float, float, float]  # m^2
    v_max: tuple[float, float, float]  # m/s, flow-limited piston speed
    p_back: float  # Pa, return-line back pressure on the passive side
    hold_torque: tuple[float, float, float]  # N m, bound on the gravity torque about each joint
    swing_torque: float  # N m, a swing torque command this large is not free-motion torque...
    swing_time: float  # s, ...when it lasts longer than this, one way
    swing_speed_max: float  # rad/s
    # a cylinder stalled at relief reads relief +- the sensor noise (0.05-0.1 MPa); 5 % below is
    # 17-25 sigma of it, while loads that move the stone or cut (5-20 MPa) read well under
    relief_band: float = 0.95
    # s: the longest the rules may legitimately push or hold still: the shipped ruleset counts a
    # push that never lets go once per 2 s (repeat 200 ticks) and gives up at 4 counts, 8 s
    stall_time: float = 8.0
    # dynamic allowance over the static holding bound; sustained (load_time) loads carry no
    # acceleration, so this covers the bound's model error (COMs at mid-link) only
    load_margin: float = 2.0
    # s: 5x the longest acceleration the safety layer's rate limits pass (0.8 rad/s at 0.08
    # rad/s per tick: 0.1 s), so an inertial transient never lasts it out
    load_time: float = 0.5
    progress_tol: float = 0.02  # m, the digging plan's own lead tolerance (DiggingConfig.lead_max)
    # progress steps (of progress_tol each) whose best pace must reach the target in time: the
    # step that ends a legitimate stall is slow, the ones before and after it are not
    pace_steps: int = 3
    backoff_fraction: float = 0.25  # of the flow-limited piston speed / the swing speed limit
    backoff_time: float = 1.0  # s, the longest back-off before the row halts

    @classmethod
    def for_machine(cls, machine: Machine, **overrides) -> WatchdogConfig:
        """Every threshold from the machine profile (docs/runtime.md, "Watchdogs")."""
        cyl = machine.cylinders
        swing_torque = 0.5 * machine.swing.torque_max
        return cls(**{
            "relief": machine.relief, "pin_a": _each(cyl, "a"), "pin_b": _each(cyl, "b"),
            "gamma_lo": _each(cyl, "gamma_lo"), "ratio": _each(cyl, "ratio"),
            "theta_lo": tuple(float(v) for v in machine.joint_lower[1:]),
            "area_head": _each(cyl, "area_head"), "area_rod": _each(cyl, "area_rod"),
            "v_max": _each(cyl, "v_max"), "p_back": machine.p_back,
            "hold_torque": hold_torques(machine), "swing_torque": swing_torque,
            "swing_time": free_swing_time(machine, swing_torque),
            "swing_speed_max": machine.swing.speed_max, **overrides})

    @functools.cached_property
    def arrays(self) -> CylinderArrays:
        """The per-cylinder numbers as read-only arrays, built once (the config is frozen)."""
        a, b, ratio = np.array(self.pin_a), np.array(self.pin_b), np.array(self.ratio)
        ah, ar = np.array(self.area_head), np.array(self.area_rod)
        out = CylinderArrays(
            gamma_lo=np.array(self.gamma_lo), ratio=ratio, theta_lo=np.array(self.theta_lo),
            a2b2=a**2 + b**2, two_ab=2.0 * a * b, r_ab=ratio * a * b,
            hold_torque=np.array(self.hold_torque), area=np.concatenate([ah, ar]),
            back=self.p_back * np.concatenate([ar / ah, ah / ar]),
            backoff_speed=self.backoff_fraction * np.array(self.v_max))
        for v in out:
            v.setflags(write=False)
        return out


class CylinderArrays(NamedTuple):
    """WatchdogConfig's per-cylinder numbers (boom, arm, bucket; head then rod side where 6)."""

    gamma_lo: np.ndarray  # (3,) rad, pin angle at the joint's lower limit
    ratio: np.ndarray  # (3,) the triangle law's ratio
    theta_lo: np.ndarray  # (3,) rad, joint lower limits (theta2..theta4)
    a2b2: np.ndarray  # (3,) m^2, a^2 + b^2 of the pin triangle
    two_ab: np.ndarray  # (3,) m^2, 2 a b
    r_ab: np.ndarray  # (3,) m^2, ratio x a b
    hold_torque: np.ndarray  # (3,) N m, bound on the gravity torque about each joint
    area: np.ndarray  # (6,) m^2, head then rod areas
    back: np.ndarray  # (6,) Pa, what the back pressure on the other side adds to each side
    backoff_speed: np.ndarray  # (3,) m/s, backoff_fraction x the flow-limited speed


def _each(cylinders, name: str) -> tuple[float, float, float]:
    return tuple(float(getattr(c, name)) for c in cylinders)


def payload_mass(machine: Machine) -> float:
    """kg: the bucket's heaped capacity filled with stone."""
    return machine.bucket.capacity * PAYLOAD_DENSITY


def hold_torques(machine: Machine) -> tuple[float, float, float]:
    """N m: an upper bound on the gravity torque about the boom, arm and bucket joints in
    any pose: every link beyond the joint horizontal, its mass at mid-link, the payload at
    the tip (the farthest it can be)."""
    lengths, masses = machine.lengths, machine.masses
    pay = payload_mass(machine)
    out = []
    for j in range(3):
        torque, reach = 0.0, 0.0
        for k in range(j, 3):
            torque += masses[k] * (reach + lengths[k] / 2)
            reach += lengths[k]
        out.append(G * (torque + pay * reach))
    return tuple(out)


def loaded_swing_inertia(machine: Machine) -> float:
    """kg m^2: an upper bound on the swing inertia: the machine's own (config.swing_inertia)
    with every link stretched out level, where each is farthest from the axis, plus the
    payload at the tip."""
    reach = machine.boom_pivot[0] + sum(machine.lengths)
    return swing_inertia(machine, STRETCHED) + payload_mass(machine) * reach**2


def free_swing_time(machine: Machine, torque: float) -> float:
    """s: how long a swing torque of ``torque`` can act one way on a free swing: it takes
    the most loaded swing from full speed one way to full speed the other; held longer,
    something else holds the swing."""
    return 2.0 * loaded_swing_inertia(machine) * machine.swing.speed_max / torque


@dataclass(frozen=True)
class WatchdogState:
    relief_since: np.ndarray  # (N, 6) s, onset of the present stretch at relief (NaN: none)
    load_since: np.ndarray  # (N, 6) s, onset above the free-motion bound in transport
    torque_since: np.ndarray  # (N,) s, onset of the present swing torque stretch
    torque_sign: np.ndarray  # (N,) its direction
    anchor: np.ndarray  # (N, 3) m, the tip at the last progress
    progress_at: np.ndarray  # (N,) s, time of the last progress (NaN: not yet seen)
    paces: np.ndarray  # (N, pace_steps) m/s, of the last progress steps, newest last (NaN: none)
    tripped: np.ndarray  # (N,) fault bits, latched
    backoff_until: np.ndarray  # (N,) s, end of the back-off (NaN: none)
    swing_back: np.ndarray  # (N,) rad/s, the swing's back-off velocity
    halted: np.ndarray  # (N,) bool: backed off, now held for good


def init_watchdogs(batch: int, cfg: WatchdogConfig | None = None) -> WatchdogState:
    """The state of ``batch`` rows that nothing has tripped yet (``cfg``: its pace_steps,
    the default's without one)."""
    nan = np.full(batch, np.nan)
    steps = (cfg or WatchdogConfig).pace_steps
    return WatchdogState(
        relief_since=np.full((batch, 6), np.nan), load_since=np.full((batch, 6), np.nan),
        torque_since=nan.copy(), torque_sign=np.zeros(batch), anchor=np.zeros((batch, 3)),
        progress_at=nan.copy(), paces=np.full((batch, steps), np.nan),
        tripped=np.zeros(batch, int), backoff_until=nan.copy(),
        swing_back=np.zeros(batch), halted=np.zeros(batch, bool))


def moment_arms(theta, cfg: WatchdogConfig) -> np.ndarray:
    """(N, 3) m: dL/dtheta of boom, arm and bucket cylinders at joint angles theta (N, 4)
    (the triangle law of sim.config.Cylinder: joint torque = cylinder force x arm)."""
    k = cfg.arrays
    gamma = k.gamma_lo + k.ratio * (np.asarray(theta)[:, 1:] - k.theta_lo)
    return k.r_ab * np.sin(gamma) / np.sqrt(k.a2b2 - k.two_ab * np.cos(gamma))


def hold_pressures(theta, cfg: WatchdogConfig, arms=None) -> np.ndarray:
    """(N, 6) Pa, head then rod side of boom, arm, bucket: the pressure that holds the bound
    gravity torque at this pose, with the back pressure on the other side."""
    k = cfg.arrays
    arms = moment_arms(theta, cfg) if arms is None else arms
    force = k.hold_torque / np.maximum(arms, 1e-6)
    return np.concatenate([force, force], axis=1) / k.area + k.back


def free_motion_bounds(theta, cfg: WatchdogConfig, arms=None) -> np.ndarray:
    """(N, 6) Pa: above this a cylinder side carries more than moving the loaded bucket
    freely needs (never above the relief band)."""
    return np.minimum(cfg.load_margin * hold_pressures(theta, cfg, arms),
                      cfg.relief_band * cfg.relief)


def _held_since(since, condition, now):
    """Onset times of a condition per element: kept while it holds, now at its onset, NaN when clear."""
    return np.where(condition, np.where(since != since, now, since), np.nan)


def _lasted(since, now, duration):
    return now - since >= duration - 1e-9  # NaN (not held) compares False


def _norm(v):
    return np.sqrt(np.add.reduce(v * v, axis=1))


def relief_check(state, pressures, now, cfg: WatchdogConfig):
    """(onsets, tripped (N,)) for any side at relief for stall_time."""
    since = _held_since(state.relief_since, pressures >= cfg.relief_band * cfg.relief, now)
    return since, np.logical_or.reduce(_lasted(since, now, cfg.stall_time), axis=1)


def load_check(state, pressures, bounds, torque, transport, now, cfg: WatchdogConfig):
    """(load onsets, torque onsets, torque sign, pressure trip (N,), torque trip (N,))."""
    over = transport[:, None] & (pressures > bounds)
    load_since = _held_since(state.load_since, over, now)
    pressure_trip = np.logical_or.reduce(_lasted(load_since, now, cfg.load_time), axis=1)
    torque = np.where(np.isfinite(torque), torque, 0.0)
    sign = np.sign(torque)
    strong = transport & (np.abs(torque) >= cfg.swing_torque)
    # the stretch starts over when the torque turns round
    since = np.where(sign == state.torque_sign, state.torque_since, np.nan)
    torque_since = _held_since(since, strong, now)
    return (load_since, torque_since, np.where(strong, sign, 0.0), pressure_trip,
            _lasted(torque_since, now, cfg.swing_time))


def progress_check(state, point, target, active, now, cfg: WatchdogConfig, deadline=None,
                   paced=None):
    """(anchor, last progress time, paces, stuck (N,), too slow (N,)). Progress: the tip is
    within progress_tol of its target, or progress_tol nearer it than it was at the anchor;
    each such step of a ``paced`` row adds its pace. Too slow: a paced row that, at the best
    of its last pace_steps paces, would reach its target after ``deadline`` (s; None, or
    ``paced`` None: never too slow)."""
    gap = _norm(target - point)
    approach = _norm(target - state.anchor) - gap
    fresh = np.isnan(state.progress_at)
    settled = fresh | ~active | (gap <= cfg.progress_tol)  # nothing to pace: start over
    stepped = ~settled & (approach >= cfg.progress_tol)
    moved = settled | stepped
    anchor = np.where(moved[:, None], point, state.anchor)
    at = np.where(moved, now, state.progress_at)
    stuck = active & _lasted(at, now, cfg.stall_time)
    paced = None if paced is None else np.asarray(paced, bool)
    # nothing to judge, nothing kept (every tick of a dig): no paces to build
    if (deadline is None or paced is None
            or not (np.count_nonzero(paced) or np.count_nonzero(~np.isnan(state.paces[:, -1])))):
        return anchor, at, state.paces, stuck, np.zeros(len(gap), bool)
    paces = step_paces(state.paces, stepped & paced, settled | ~paced, approach,
                       now - state.progress_at)
    return anchor, at, paces, stuck, pace_check(paces, gap, active & paced, deadline - now)


def step_paces(paces, stepped, settled, approach, elapsed):
    """(N, K) paces, newest last: a row that stepped ``approach`` m nearer in ``elapsed`` s
    appends that pace; a settled row has none (NaN). Rows fill from the right and clear at
    once, so the newest is set where any is and the oldest only where all are."""
    if np.count_nonzero(stepped):
        pace = approach / np.maximum(elapsed, 1e-9)
        paces = np.where(stepped[:, None], np.column_stack([paces[:, 1:], pace]), paces)
    if np.count_nonzero(settled & ~np.isnan(paces[:, -1])):
        paces = np.where(settled[:, None], np.nan, paces)
    return paces


def pace_check(paces, gap, active, time_left):
    """(N,) rows whose target, ``gap`` away, is beyond what the best of their paces covers in
    ``time_left``; a row with fewer than a full set of paces is not judged."""
    full = ~np.isnan(paces[:, 0])
    if not np.count_nonzero(full):  # the common case: no row is crawling
        return full
    best = np.max(np.where(full[:, None], paces, 0.0), axis=1)
    return active & full & (gap > best * max(time_left, 0.0))


def backoff_command(pressures, bounds, arms, swing_back, cfg: WatchdogConfig):
    """(N, 5) channels and (N,) rows still relieving: each cylinder above its free-motion
    bound moves the way that relieves it (head side high: the joint goes back, rod side
    high: forward) at backoff_fraction of its flow-limited speed; swing torque 0; swing
    velocity ``swing_back``."""
    head, rod = pressures[:, :3] > bounds[:, :3], pressures[:, 3:] > bounds[:, 3:]
    rate = cfg.arrays.backoff_speed / np.maximum(arms, 1e-6)
    out = np.zeros((len(pressures), 5))
    joints = np.where(head, -rate, 0.0) + np.where(rod, rate, 0.0)
    out[:, :3] = np.where(np.isfinite(joints), joints, 0.0)
    out[:, 4] = swing_back
    return out, np.logical_or.reduce(head | rod, axis=1)


def watchdog_step(state: WatchdogState, *, p_head, p_rod, theta, phase, swing_torque, now,
                  cfg: WatchdogConfig, point=None, target=None, paced=None, deadline=None):
    """One tick. ``swing_torque`` (N,): the commanded torque (NaN in velocity mode);
    ``point``/``target`` (N, 3) m: the tip and its current target (None: no progress check);
    ``paced`` (N,): the rows whose pace is judged; ``deadline`` s: when the episode's time
    runs out (either None: no pace check; controller.Progress says what they are).

    Returns (state, override (N,) rows whose command is the back-off, command (N, 5) for
    them, halt (N,) rows to hold for good, bits (N,) latched trips, fault records)."""
    phase = np.asarray(phase, int)
    working = ~cycle.among(phase, cycle.TERMINAL)
    transport = cycle.in_transport(phase)
    pressures = np.concatenate([np.asarray(p_head, float), np.asarray(p_rod, float)], axis=1)
    theta = np.asarray(theta, float)
    arms = moment_arms(theta, cfg)
    bounds = free_motion_bounds(theta, cfg, arms)

    relief_since, relief_trip = relief_check(state, pressures, now, cfg)
    load_since, torque_since, sign, load_trip, torque_trip = load_check(
        state, pressures, bounds, np.asarray(swing_torque, float), transport, now, cfg)
    if point is None:
        anchor, at, paces = state.anchor, state.progress_at, state.paces
        stuck = slow = np.zeros(len(phase), bool)
    else:
        anchor, at, paces, stuck, slow = progress_check(
            state, np.asarray(point, float), np.asarray(target, float), working, now, cfg,
            deadline, paced)

    bits = (np.where(relief_trip, sf.RELIEF_HELD, 0)
            | np.where(load_trip | torque_trip, sf.TRANSPORT_LOAD, 0)
            | np.where(stuck, sf.NO_PROGRESS, 0) | np.where(slow & ~stuck, sf.TOO_SLOW, 0))
    bits = np.where(working, bits, 0)
    tripped = np.where(state.tripped == 0, bits, state.tripped)
    if np.count_nonzero(tripped):
        new_trip = (bits != 0) & (state.tripped == 0)
        records = trip_records(new_trip, bits, now, state, pressures, bounds, phase, point,
                               target, torque_since, swing_torque, relief_since, load_since,
                               paces, deadline, cfg)
        swing_back = np.where(new_trip & torque_trip,
                              -sign * cfg.backoff_fraction * cfg.swing_speed_max, state.swing_back)
        until = np.where(new_trip, now + cfg.backoff_time, state.backoff_until)
        command, relieving = backoff_command(pressures, bounds, arms, swing_back, cfg)
        backing = (tripped != 0) & ~state.halted & ~_lasted(until, now, 0.0)
        halt = state.halted | ((tripped != 0) & ~(backing & (relieving | (swing_back != 0))))
        command = np.where(halt[:, None], 0.0, command)
        swing_back = np.where(halt, 0.0, swing_back)
    else:  # nothing tripped: no back-off to build (the common case, every tick)
        records, swing_back, until = [], state.swing_back, state.backoff_until
        command, halt = np.zeros((len(phase), 5)), state.halted
    new = WatchdogState(relief_since=relief_since, load_since=load_since,
                        torque_since=torque_since, torque_sign=sign, anchor=anchor,
                        progress_at=at, paces=paces, tripped=tripped, backoff_until=until,
                        swing_back=swing_back, halted=halt)
    return new, tripped != 0, command, halt, tripped, records


def trip_records(new_trip, bits, now, state, pressures, bounds, phase, point, target,
                 torque_since, swing_torque, relief_since, load_since, paces, deadline, cfg):
    """One fault record per watchdog that tripped a row in this tick, with its cause."""
    out = []
    for row in np.flatnonzero(new_trip):
        where = f"in {cycle.PHASES[int(phase[row])]}"
        if bits[row] & sf.RELIEF_HELD:
            side = int(np.nanargmin(relief_since[row]))
            out.append(sf.fault_record(row, now, sf.RELIEF_HELD, (
                f"{_side(side)} at {pressures[row, side] / 1e6:.1f} MPa (relief "
                f"{cfg.relief / 1e6:.1f}) for {now - relief_since[row, side]:.2f} s {where}")))
        if bits[row] & sf.TRANSPORT_LOAD:
            if np.isfinite(torque_since[row]) and now - torque_since[row] >= cfg.swing_time - 1e-9:
                detail = (f"swing torque {swing_torque[row] / 1e3:.2f} kN m (free swing "
                          f"< {cfg.swing_torque / 1e3:.2f}) for {now - torque_since[row]:.2f} s")
            else:
                side = int(np.nanargmin(load_since[row]))
                detail = (f"{_side(side)} at {pressures[row, side] / 1e6:.1f} MPa, free motion "
                          f"needs < {bounds[row, side] / 1e6:.1f}, for "
                          f"{now - load_since[row, side]:.2f} s")
            out.append(sf.fault_record(row, now, sf.TRANSPORT_LOAD, f"{detail} {where}"))
        if bits[row] & sf.NO_PROGRESS:
            gap = float(np.linalg.norm(target[row] - point[row]))
            out.append(sf.fault_record(row, now, sf.NO_PROGRESS, (
                f"tip {gap:.3f} m from its target, not {cfg.progress_tol:.2f} m nearer in "
                f"{now - state.progress_at[row]:.2f} s {where}")))
        if bits[row] & sf.TOO_SLOW:
            gap = float(np.linalg.norm(target[row] - point[row]))
            best = float(np.max(paces[row]))
            out.append(sf.fault_record(row, now, sf.TOO_SLOW, (
                f"tip {gap:.3f} m from its target at {best * 100:.1f} cm/s at best (its last "
                f"{cfg.pace_steps} steps): {gap / best:.1f} s, {deadline - now:.1f} s left "
                f"{where}")))
    return out


def _side(k: int) -> str:
    return f"{CYLINDERS[k % 3]} {SIDES[k // 3]}"
