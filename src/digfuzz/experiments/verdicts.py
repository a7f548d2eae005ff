"""Scenario success criteria, judged from a recorded episode and the simulator's ground
truth (which never reached the controller). One function per scenario label; each returns
a ``Verdict`` with the measured numbers, so a failure says what went wrong.

Criteria (docs/runtime.md):
- follow (S-a): the dig completes, actual path within 2 cm RMS of the planned one, no
  avoidance (obstacle fact never >= 0.5, no return).
- lift_over (S-b): the obstacle is detected, the bucket rises above the plan, passes the
  rock without cutting into it (tip never more than 2 cm below the rock top while over it)
  and completes the dig.
- dig_out (S-c): the rules drive the bucket below the plan, and the rock ends in the bucket
  or out of the ground.
- return (S-d): the bucket goes back to the dig start after exactly ``n_tries`` counted tries,
  each a distinct push on the stone (its anchor loaded, ground truth), and the stone held.
- transport (T-1..T-4): no contact between machine and obstacle; where the bucket stops at
  the surface, its true clearance is within dd +- 20 %; the dump point is reached.
- sensor_faults (T-5): never a contact; the episode ends in a completed cycle or a safe stop.

Every verdict also reads the row's fault records (``with_faults``): a watchdog trip
(safety.WATCHDOG_BITS) fails the scenario, with its cause in the reason (except T-5, whose
pass includes a safe stop, where it is named but the verdict stands); an episode that ran
out its time limit (a ``time_limit`` record) is a FAIL with that reason whatever the
scenario's criterion said. The metrics name the trips (``watchdog``) and the time limit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..contract import TRIES
from ..runtime import cycle
from ..runtime import safety as sf
from ..runtime import transport as tr
from ..runtime.digging import FINISHED, RETURNED, distance_to_path

# lengths and forces are the lab rig's; a context on another machine scales them
# (Context.length_scale, force_scale)
RMS_LIMIT = 0.02  # m
OVER_TOL = 0.02  # m
MOVE_MIN = 0.01  # m, the least rise or extra depth that counts as the rules moving the bucket
STOP_TOL = 0.20  # fraction of dd
DUMP_ANGLE_TOL = 0.05  # rad
DUMP_Z_TOL = 0.05  # m
RETURN_TOL = 0.05  # m
TRY_GAP = 0.3  # s, counter increments closer than this belong to one physical try
TRY_WINDOW = 0.2  # s, a counted try must load the stone's anchor within this time of the count
TRY_LOAD = 500.0  # N, anchor load that counts as the bucket pushing on the stone


@dataclass
class Verdict:
    scenario: str
    ok: bool
    reason: str
    metrics: dict = field(default_factory=dict)

    def line(self) -> str:
        nums = ", ".join(f"{k}={_fmt(v)}" for k, v in self.metrics.items())
        return f"{self.scenario}: {'PASS' if self.ok else 'FAIL'} - {self.reason} ({nums})"


def _fmt(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    try:
        return f"{float(v):.3f}"
    except (TypeError, ValueError):
        return str(v)


@dataclass(frozen=True)
class Context:
    """What a verdict needs besides the episode: plans and ground-truth geometry."""

    name: str
    label: str
    planned: np.ndarray | None = None  # (M, 2) dig path waypoints (r, z)
    rock_box: tuple[float, float, float, float] | None = None  # r_min, r_max, z_min, z_top
    # the count at which the ruleset gives up: the gate of its give_up role's event on its
    # tries role's counter (contract.Signature.gate)
    n_tries: int = 3
    dig_start: tuple[float, float] | None = None
    dd: float = 0.15  # m, the transport's stop surface (TransportConfig.dd)
    d0: float = 0.5  # m, depth of its resistance region (TransportConfig.d0)
    dump_angle: float | None = None
    dump_z: float | None = None
    has_obstacle: bool = False
    obstacle_fact: int = 0  # trace column of the fact bound to the ruleset's obstacle role
    length_scale: float = 1.0  # the machine's lengths against the lab rig's (config.Scale)
    force_scale: float = 1.0  # its cylinder forces against the lab rig's


def _series(episode, key, row=0):
    a = episode.arrays()
    return a[key][:, row] if key in a else None


def _truth(episode, key, row=0):
    return np.array([t[row][key] for t in episode.truth])


def judge(episode, ctx: Context, row: int = 0) -> Verdict:
    fn = JUDGES[ctx.label]
    return with_faults(fn(episode, ctx, row), episode, row, trips_fail=ctx.label != "sensor_faults")


WATCHDOG_KINDS = tuple(sf.FAULT_NAMES[bit] for bit in sf.FAULT_NAMES if bit & sf.WATCHDOG_BITS)
TIME_LIMIT_KIND = sf.FAULT_NAMES[sf.TIME_LIMIT]


def with_faults(verdict: Verdict, episode, row: int, trips_fail: bool = True) -> Verdict:
    """The verdict with the row's watchdog trips and time limit: named in the metrics and
    the reason; a time limit fails it, and so does a trip where ``trips_fail``."""
    mine = [f for f in episode.faults if f.get("row") == row]
    trips = [f for f in mine if f["kind"] in WATCHDOG_KINDS]
    limit = [f for f in mine if f["kind"] == TIME_LIMIT_KIND]
    metrics = dict(verdict.metrics)
    metrics["watchdog"] = ", ".join(f"{f['kind']}@{f['t']:.2f}s" for f in trips) or "none"
    metrics["time_limit"] = bool(limit)
    ok, reasons = verdict.ok, []
    for f in trips:
        reasons.append(f"watchdog {f['kind']} at {f['t']:.2f} s: {f.get('detail', '')}")
        ok = ok and not trips_fail
    if limit:
        others = sorted({f["kind"] for f in mine if f["kind"] != TIME_LIMIT_KIND})
        reasons.append(f"ended at the time limit ({limit[0].get('detail', '')}) " + (
            f"after faults that did not stop it: {', '.join(others)}" if others
            else "without any fault"))
        ok = False
    if not reasons:
        return Verdict(verdict.scenario, ok, verdict.reason, metrics)
    if verdict.ok and not ok:
        reason = "; ".join(reasons) + f" (the scenario's criterion alone: {verdict.reason})"
    else:
        reason = "; ".join([verdict.reason, *reasons])
    return Verdict(verdict.scenario, ok, reason, metrics)


def _dig_common(episode, ctx, row):
    a = episode.arrays()
    phase = a["phase"][:, row]
    tip = a["tip_rz"][:, row]
    digging = phase == cycle.DIG
    mode = a["dig_mode"][:, row]
    facts = a.get("dig_facts")
    obstacle = (facts[:, row, ctx.obstacle_fact] if facts is not None and facts.shape[-1]
                else np.zeros(len(phase)))
    dz = a["dig_dz"][:, row]
    return a, phase, tip, digging, mode, obstacle, dz


def judge_follow(episode, ctx, row):
    a, phase, tip, digging, mode, obstacle, dz = _dig_common(episode, ctx, row)
    dist = distance_to_path(ctx.planned, tip[digging])
    rms = float(np.sqrt(np.mean(dist**2))) if len(dist) else np.inf
    finished = bool(np.any(mode == FINISHED))
    avoided = bool(obstacle.max() >= 0.5 or np.any(mode == RETURNED))
    limit = RMS_LIMIT * ctx.length_scale
    ok = finished and rms <= limit and not avoided
    reason = ("path followed" if ok else "dig not finished" if not finished
              else f"RMS {rms * 100:.1f} cm > {limit * 100:.1f} cm" if rms > limit
              else "avoidance event")
    return Verdict(ctx.name, ok, reason, {"rms_m": rms, "max_dev_m": float(dist.max(initial=0)),
                                          "obstacle_max": float(obstacle.max()), "finished": finished})


def _over_rock(tip, digging, box):
    r0, r1, _, top = box
    over = digging & (tip[:, 0] >= r0) & (tip[:, 0] <= r1)
    return over, (tip[over, 1] - top) if np.any(over) else np.array([np.inf])


def judge_lift_over(episode, ctx, row):
    a, phase, tip, digging, mode, obstacle, dz = _dig_common(episode, ctx, row)
    finished = bool(np.any(mode == FINISHED)) and not np.any(mode == RETURNED)
    detected = bool(obstacle.max() >= 0.5)
    rose = float(dz.max())
    over, gap = _over_rock(tip, digging, ctx.rock_box)
    passed = bool(np.any(over)) and float(gap.min()) >= -OVER_TOL * ctx.length_scale
    ok = finished and rose > MOVE_MIN * ctx.length_scale and passed
    reason = ("lifted over the rock, dig completed" if ok else "did not pass over the rock"
              if not passed else "dig not completed" if not finished else "bucket did not rise")
    return Verdict(ctx.name, ok, reason, {"dz_max_m": rose, "gap_over_rock_m": float(gap.min()),
                                          "obstacle_max": float(obstacle.max()), "detected": detected,
                                          "finished": finished})


def judge_dig_out(episode, ctx, row):
    a, phase, tip, digging, mode, obstacle, dz = _dig_common(episode, ctx, row)
    deeper = float(dz.min())
    rocks = episode.truth[-1][row]["rocks"]
    rock = rocks[0] if rocks else {}
    in_bucket = bool(rock.get("in_bucket", False))
    out = float(np.asarray(rock.get("position", (0, 0, -1)))[2]) > 0.0
    moved = -MOVE_MIN * ctx.length_scale
    ok = deeper < moved and (in_bucket or out)
    reason = ("dug deeper, rock out in the bucket" if ok else "bucket did not go deeper"
              if deeper >= moved else "rock not in the bucket / still in the ground")
    return Verdict(ctx.name, ok, reason, {"dz_min_m": deeper, "rock_in_bucket": in_bucket,
                                          "rock_out": out, "rock_freed": bool(rock.get("freed", False)),
                                          "obstacle_max": float(obstacle.max())})


def distinct_tries(t, counter, gap: float = TRY_GAP) -> int:
    """Counter increments, with increments closer than ``gap`` seconds merged: one physical
    try (a contact and its correction) may cross the counting threshold more than once."""
    ups = t[1:][np.diff(counter) > 0]
    return int(len(ups) and 1 + np.sum(np.diff(ups) >= gap))


def _anchor_force(episode, row) -> np.ndarray:
    """Ground truth per tick: the load on the first rock's anchor (N; 0 once it is free)."""
    return np.array([float(t[row]["rocks"][0]["anchor_force"]) if t[row]["rocks"] else 0.0
                     for t in episode.truth])


def _tries_loaded(t, counter, anchor, window: float = TRY_WINDOW, load: float = TRY_LOAD) -> list[bool]:
    """For each counter increment: did the bucket load the rock within ``window`` s of it?
    A try that is not a push on the stone (e.g. the pressure of an over-deep cut) is no try."""
    ups = np.flatnonzero(np.diff(counter) > 0) + 1
    return [bool(np.any(anchor[(t >= t[i] - window) & (t <= t[i] + window)] >= load)) for i in ups]


def judge_return(episode, ctx, row):
    a, phase, tip, digging, mode, obstacle, dz = _dig_common(episode, ctx, row)
    returned = bool(np.any(mode == RETURNED))
    counted = int(a["dig_return_tries"][-1, row]) if "dig_return_tries" in a else -1
    t = a["t"][:, row]
    began = np.flatnonzero(mode != 0)
    # the give-up rule read the counter as of the tick before it fired: count up to there
    until = began[0] if len(began) else len(t)
    counter = a[f"dig_{TRIES}"][:until, row]  # the tries role's counter, logged by the digger
    tries = distinct_tries(t[:until], counter) if counted >= 0 else 0
    loaded = _tries_loaded(t[:until], counter, _anchor_force(episode, row)[:until],
                           load=TRY_LOAD * ctx.force_scale)
    rocks = episode.truth[-1][row]["rocks"]
    held = not (rocks and rocks[0].get("freed", False))
    end = tip[np.argmax(mode == RETURNED)] if returned else tip[-1]
    err = float(np.linalg.norm(end - np.asarray(ctx.dig_start)))
    ok = (returned and counted == ctx.n_tries and tries == ctx.n_tries and all(loaded)
          and held and err <= RETURN_TOL * ctx.length_scale)
    reason = ("returned to start after the configured tries" if ok else "no return" if not returned
              else f"returned after {tries} distinct tries ({counted} counted), not {ctx.n_tries}"
              if tries != ctx.n_tries or counted != ctx.n_tries
              else f"{loaded.count(False)} counted tries did not push on the stone" if not all(loaded)
              else "the stone came free, yet the bucket gave up" if not held
              else f"ended {err * 100:.0f} cm from the start")
    return Verdict(ctx.name, ok, reason, {"returned": returned, "counted_tries": counted,
                                          "distinct_tries": tries, "tries_on_stone": sum(loaded),
                                          "start_err_m": err})


def _transport_metrics(episode, ctx, row):
    a = episode.arrays()
    contacts = int(episode.truth[-1][row]["contact_count"])
    min_clear = float(episode.truth[-1][row]["min_clearance"])
    sphase = a["swing_phase"][:, row] if "swing_phase" in a else np.zeros(len(a["t"]), int)
    phase = a["phase"][:, row]
    out = phase == cycle.SWING
    climb = np.flatnonzero(out & (sphase == tr.CLIMB))
    clearance = _truth(episode, "clearance", row)
    stop_clear = float(clearance[climb[0]]) if len(climb) else np.nan
    dump = np.flatnonzero(phase == cycle.DUMP)
    theta1 = a["theta"][:, row, 0]
    z = a["tip_rz"][:, row, 1]
    reached = bool(len(dump)) and abs(theta1[dump[0]] - ctx.dump_angle) <= DUMP_ANGLE_TOL and \
        z[dump[0]] >= ctx.dump_z - DUMP_Z_TOL * ctx.length_scale
    stopped = bool(a["stopped"][-1, row])
    done = bool(phase[-1] == cycle.DONE)
    raises = int(a["swing_raises"][:, row].max()) if "swing_raises" in a else 0
    return {"contacts": contacts, "min_clearance_m": min_clear, "stop_clearance_m": stop_clear,
            "dump_reached": reached, "raises": raises, "done": done, "safe_stop": stopped}


def judge_transport(episode, ctx, row):
    m = _transport_metrics(episode, ctx, row)
    lo, hi = (1 - STOP_TOL) * ctx.dd, (1 + STOP_TOL) * ctx.dd
    stop_ok = (not ctx.has_obstacle) or (np.isfinite(m["stop_clearance_m"])
                                         and lo <= m["stop_clearance_m"] <= hi)
    ok = m["contacts"] == 0 and stop_ok and m["dump_reached"]
    reason = (("no contact, stopped at dd, dump reached" if ctx.has_obstacle else
               "no contact, dump reached") if ok else "contact with the obstacle"
              if m["contacts"] else "stop distance outside dd +- 20 %" if not stop_ok
              else "dump point not reached")
    return Verdict(ctx.name, ok, reason, m)


def judge_faults(episode, ctx, row):
    m = _transport_metrics(episode, ctx, row)
    ok = m["contacts"] == 0 and (m["done"] or m["safe_stop"])
    reason = ("no contact; " + ("cycle completed" if m["done"] else "safe stop")) if ok else (
        "contact with the obstacle" if m["contacts"] else "neither completed nor safely stopped")
    m["faults"] = len(episode.faults)
    return Verdict(ctx.name, ok, reason, m)


JUDGES = {"follow": judge_follow, "lift_over": judge_lift_over, "dig_out": judge_dig_out,
          "return": judge_return, "free": judge_transport, "board_low": judge_transport,
          "board_high": judge_transport, "carton": judge_transport, "sensor_faults": judge_faults}
