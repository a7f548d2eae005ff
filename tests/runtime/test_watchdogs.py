"""The rule-independent watchdogs on synthetic signals: each trips exactly when its
condition has lasted its time and not a tick before, starts over when the condition
clears, keeps batched rows apart; thresholds come from the machine profile; a trip backs
off, then halts the row; the loop logs a time limit and the verdicts report both."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pytest

from digfuzz.runtime import cycle, loop
from digfuzz.experiments import verdicts
from digfuzz.runtime import safety as sf
from digfuzz.runtime import watchdogs as wd
from digfuzz.runtime.controller import Commands, Progress
from digfuzz.sim import hydraulics
from digfuzz.sim.config import CAT320, LAB, MACHINES, G, swing_inertia

DT = 0.01
CFG = wd.WatchdogConfig.for_machine(LAB)
THETA = np.array(LAB.home)
RELIEF = LAB.relief


def _inputs(n, *, p_head=None, p_rod=None, phase=cycle.DIG, torque=np.nan, point=None, target=None):
    """Quiet rows at the home pose unless told otherwise."""
    return dict(p_head=np.full((n, 3), 1e6) if p_head is None else np.asarray(p_head, float),
                p_rod=np.full((n, 3), 0.3e6) if p_rod is None else np.asarray(p_rod, float),
                theta=np.tile(THETA, (n, 1)), phase=np.full(n, phase),
                swing_torque=np.broadcast_to(np.asarray(torque, float), (n,)).copy(),
                point=point, target=target)


def _run(signal, ticks, n, cfg=CFG):
    """Step the watchdogs ``ticks`` times; ``signal(k)`` gives tick k's inputs. Returns the
    tick of each row's first trip (None: never), the last state and all records."""
    state, first, records = wd.init_watchdogs(n), [None] * n, []
    for k in range(ticks):
        state, _, _, _, bits, recs = wd.watchdog_step(state, now=k * DT, cfg=cfg, **signal(k))
        records += recs
        for row in np.flatnonzero(bits):
            first[row] = k if first[row] is None else first[row]
    return first, state, records


def _ticks(seconds):
    """The first tick (from 0) at which ``seconds`` have passed."""
    return math.ceil(seconds / DT - 1e-6)


# --- relief too long ------------------------------------------------------------------------


def test_relief_trips_exactly_after_the_stall_time():
    at_relief = _inputs(1, p_head=[[RELIEF, 1e6, 1e6]])
    first, _, records = _run(lambda k: at_relief, _ticks(CFG.stall_time) + 5, 1)
    assert first == [_ticks(CFG.stall_time)]  # onset at tick 0, T later: not a tick before
    assert [r["kind"] for r in records] == ["relief_too_long"]
    assert "boom head" in records[0]["detail"] and records[0]["t"] == pytest.approx(CFG.stall_time)


def test_relief_stretch_starts_over_when_the_pressure_drops():
    low = 0.9 * CFG.relief_band * RELIEF
    dip = _ticks(CFG.stall_time) - 10  # one tick below the band, shortly before T

    def signal(k):
        return _inputs(1, p_head=[[low if k == dip else RELIEF, 1e6, 1e6]])

    first, _, _ = _run(signal, dip + _ticks(CFG.stall_time) + 5, 1)
    assert first == [dip + 1 + _ticks(CFG.stall_time)]


def test_relief_band_edge_and_rod_side():
    edge = CFG.relief_band * RELIEF
    below = _inputs(1, p_rod=[[0.3e6, edge * 0.999, 0.3e6]])
    at = _inputs(1, p_rod=[[0.3e6, edge, 0.3e6]])
    n = _ticks(CFG.stall_time) + 2
    assert _run(lambda k: below, n, 1)[0] == [None]
    first, _, records = _run(lambda k: at, n, 1)
    assert first == [_ticks(CFG.stall_time)] and "arm rod" in records[0]["detail"]


def test_batched_rows_trip_independently():
    late = 100

    def signal(k):
        head = np.full((3, 3), 1e6)
        head[0, 0] = RELIEF  # row 0 from the start
        head[2, 2] = RELIEF if k >= late else 1e6  # row 2 from tick `late`; row 1 never
        return _inputs(3, p_head=head)

    first, _, records = _run(signal, late + _ticks(CFG.stall_time) + 2, 3)
    assert first == [_ticks(CFG.stall_time), None, late + _ticks(CFG.stall_time)]
    assert sorted(r["row"] for r in records) == [0, 2]


def test_terminal_rows_never_trip():
    done = _inputs(1, p_head=[[RELIEF, 1e6, 1e6]], phase=cycle.DONE)
    assert _run(lambda k: done, _ticks(CFG.stall_time) + 5, 1)[0] == [None]


# --- back-off and halt ----------------------------------------------------------------------


def test_trip_backs_the_pushing_cylinder_off_then_halts():
    """Boom head at relief: the boom goes down (relieving), arm and bucket stop, no swing;
    once the pressure is under the free-motion bound the row halts."""
    state = wd.init_watchdogs(1)
    relieved_at = _ticks(CFG.stall_time) + 20
    commands, halts = [], []
    for k in range(relieved_at + 3):
        p = RELIEF if k < relieved_at else 1e6
        state, override, command, halt, _, _ = wd.watchdog_step(
            state, now=k * DT, cfg=CFG, **_inputs(1, p_head=[[p, 1e6, 1e6]]))
        commands.append(command[0].copy())
        halts.append(bool(halt[0]))
        assert override[0] == (k >= _ticks(CFG.stall_time))
    trip = _ticks(CFG.stall_time)
    backing = np.array(commands[trip:relieved_at])
    arm = wd.moment_arms(THETA[None], CFG)[0, 0]
    np.testing.assert_allclose(backing[:, 0], -CFG.backoff_fraction * LAB.cylinders[0].v_max / arm)
    assert np.all(backing[:, 1:] == 0.0)
    assert not any(halts[:relieved_at]) and all(halts[relieved_at:])
    assert np.all(np.array(commands[relieved_at:]) == 0.0)


def test_back_off_ends_after_its_time_even_if_still_loaded():
    stuck = _inputs(1, p_rod=[[0.3e6, 0.3e6, RELIEF]])
    state, halted_at = wd.init_watchdogs(1), None
    for k in range(_ticks(CFG.stall_time + CFG.backoff_time) + 3):
        state, _, command, halt, _, _ = wd.watchdog_step(state, now=k * DT, cfg=CFG, **stuck)
        if k == _ticks(CFG.stall_time):
            assert command[0, 2] > 0.0  # rod side high: the bucket joint goes forward
        if halt[0] and halted_at is None:
            halted_at = k
    assert halted_at == _ticks(CFG.stall_time + CFG.backoff_time)


# --- unexpected load in transport -----------------------------------------------------------


def test_transport_pressure_above_the_free_motion_bound_trips_after_load_time():
    bound = wd.free_motion_bounds(THETA[None], CFG)[0]
    loaded = [[1.01 * bound[0], 1e6, 1e6]]
    first, _, records = _run(lambda k: _inputs(1, p_head=loaded, phase=cycle.SWING), 200, 1)
    assert first == [_ticks(CFG.load_time)] and records[0]["kind"] == "transport_overload"
    # the same load while digging is the soil's: only the relief watchdog looks there
    assert _run(lambda k: _inputs(1, p_head=loaded, phase=cycle.DIG), 200, 1)[0] == [None]
    under = [[0.99 * bound[0], 1e6, 1e6]]
    assert _run(lambda k: _inputs(1, p_head=under, phase=cycle.SWING_BACK), 200, 1)[0] == [None]


def test_sustained_swing_torque_trips_after_the_free_swing_time():
    n = _ticks(CFG.swing_time)
    push = _inputs(1, phase=cycle.SWING, torque=CFG.swing_torque)
    first, _, records = _run(lambda k: push, n + 50, 1)
    assert first == [n] and "swing torque" in records[0]["detail"]
    weak = _inputs(1, phase=cycle.SWING, torque=0.99 * CFG.swing_torque)
    assert _run(lambda k: weak, n + 50, 1)[0] == [None]


def test_a_swing_torque_that_turns_round_starts_over():
    n = _ticks(CFG.swing_time)
    turn = n - 5

    def signal(k):
        sign = 1.0 if k < turn else -1.0
        return _inputs(1, phase=cycle.SWING, torque=sign * CFG.swing_torque)

    assert _run(signal, turn + n + 5, 1)[0] == [turn + n]


def test_swing_trip_turns_the_swing_back():
    state = wd.init_watchdogs(1)
    push = _inputs(1, phase=cycle.SWING, torque=-CFG.swing_torque)
    for k in range(_ticks(CFG.swing_time) + 1):
        state, override, command, halt, _, _ = wd.watchdog_step(state, now=k * DT, cfg=CFG, **push)
    assert override[0] and not halt[0]
    assert command[0, 4] == pytest.approx(CFG.backoff_fraction * LAB.swing.speed_max)  # away
    assert command[0, 3] == 0.0


# --- no progress ----------------------------------------------------------------------------


def _progress(points, targets, phase=cycle.DIG):
    return _inputs(len(points), phase=phase, point=np.asarray(points, float),
                   target=np.asarray(targets, float))


def test_a_stuck_tip_off_its_target_trips_after_the_stall_time():
    stuck = _progress([[2.1, -0.26, 0.0]], [[2.1, -0.21, 0.0]])  # 5 cm short, waiting
    first, _, records = _run(lambda k: stuck, _ticks(CFG.stall_time) + 5, 1)
    assert first == [_ticks(CFG.stall_time)]
    assert records[0]["kind"] == "no_progress" and "0.050 m from its target" in records[0]["detail"]


def test_a_tip_on_its_target_or_following_a_moving_one_never_trips():
    speed, lag = 0.05, 0.04  # m/s, m: a tip 4 cm behind a target it follows

    def signal(k):
        x = speed * k * DT
        return _progress([[x, 0.0, 0.0], [1.0, 0.0, 0.0]], [[x + lag, 0.0, 0.0], [1.01, 0.0, 0.0]])

    assert _run(signal, _ticks(2 * CFG.stall_time), 2)[0] == [None, None]


def test_progress_resets_the_stall_and_rows_are_independent():
    moves_at = _ticks(CFG.stall_time) - 10

    def signal(k):
        x = 0.0 if k < moves_at else 1.5 * CFG.progress_tol  # row 0 gets 3 cm nearer once
        return _progress([[x, 0.0, 0.0], [0.0, 0.0, 0.0]], [[0.1, 0.0, 0.0], [0.1, 0.0, 0.0]])

    first, _, _ = _run(signal, moves_at + _ticks(CFG.stall_time) + 5, 2)
    assert first == [moves_at + _ticks(CFG.stall_time), _ticks(CFG.stall_time)]


def test_a_target_running_away_from_a_stuck_tip_is_no_progress():
    def signal(k):
        return _progress([[0.0, 0.0, 0.0]], [[0.05 + 0.01 * k * DT, 0.0, 0.0]])

    assert _run(signal, _ticks(CFG.stall_time) + 1, 1)[0] == [_ticks(CFG.stall_time)]


# --- too slow -------------------------------------------------------------------------------


def _crawl(speed, gap, deadline, stall=None, paced=True):
    """A tip nearing a fixed target ``gap`` m away at ``speed`` m/s, (still from ``stall[0]``
    to ``stall[1]`` s), with the episode's time out at ``deadline`` s; ``paced``: whether the
    controller says its pace is the runtime's plan (the way back)."""
    def signal(k):
        t = k * DT
        if stall is not None:
            t = t if t < stall[0] else max(stall[0], t - (stall[1] - stall[0]))
        x = min(speed * t, gap)
        return dict(_progress([[x, 0.0, 0.0]], [[gap, 0.0, 0.0]]), deadline=deadline,
                    paced=np.array([paced]))
    return signal


def test_a_crawl_too_slow_for_the_time_left_trips_once_its_steps_say_so():
    speed, deadline = 0.01, 20.0  # m/s, s: it covers 0.2 m by the deadline
    step = CFG.progress_tol / speed  # s per progress step
    first, _, records = _run(_crawl(speed, 0.25, deadline), _ticks(deadline), 1)
    assert [r["kind"] for r in records] == ["too_slow"]
    # judged at the step that completes its set of paces, not before (a step ends at the first
    # tick that is 2 cm nearer: up to a tick late each, as the sum of 0.1 mm ticks rounds)
    assert CFG.pace_steps * step / DT <= first[0] <= CFG.pace_steps * (step / DT + 1)
    assert "at 1.0 cm/s at best (its last 3 steps)" in records[0]["detail"]
    assert "in dig" in records[0]["detail"]


def test_a_crawl_that_arrives_in_time_or_without_a_deadline_never_trips():
    assert _run(_crawl(0.01, 0.15, 20.0), _ticks(20.0), 1)[0] == [None]
    assert _run(_crawl(0.01, 0.25, None), _ticks(20.0), 1)[0] == [None]


def test_only_a_paced_row_is_judged_by_its_pace():
    # a dig pushing on a stone inches toward a target the rules keep out of reach: not judged
    first, state, _ = _run(_crawl(0.01, 0.25, 20.0, paced=False), _ticks(20.0), 1)
    assert first == [None] and np.all(np.isnan(state.paces))


def test_a_stall_between_fast_steps_is_not_too_slow():
    # 6 s still (under the stall time) 1 s into a 0.2 m/s approach of a target 3 m away: the
    # step that ends the stall is slow, the steps around it are not
    signal = _crawl(0.2, 3.0, 25.0, stall=(1.0, 7.0))
    assert _run(signal, _ticks(25.0), 1)[0] == [None]


def test_on_its_target_a_row_starts_its_paces_over():
    cfg = replace(CFG, pace_steps=2)
    state = wd.init_watchdogs(1, cfg)
    assert state.paces.shape == (1, 2)
    for k in range(_ticks(5.0)):  # 2 cm steps at 1 cm/s, then on the target
        x = min(0.01 * k * DT, 0.04)
        state, *_ = wd.watchdog_step(state, now=k * DT, cfg=cfg, deadline=100.0,
                                     paced=np.array([True]),
                                     **_progress([[x, 0.0, 0.0]], [[0.05, 0.0, 0.0]]))
    assert np.all(np.isnan(state.paces))


# --- thresholds from the machine ------------------------------------------------------------


@pytest.mark.parametrize("machine", [LAB, CAT320], ids=lambda m: m.name)
def test_thresholds_come_from_the_machine(machine):
    cfg = wd.WatchdogConfig.for_machine(machine)
    assert cfg.relief == machine.relief and cfg.p_back == machine.p_back
    (m1, m2, m3), (l1, l2, l3) = machine.masses, machine.lengths
    pay = machine.bucket.capacity * wd.PAYLOAD_DENSITY
    by_hand = (G * (m1 * l1 / 2 + m2 * (l1 + l2 / 2) + m3 * (l1 + l2 + l3 / 2) + pay * (l1 + l2 + l3)),
               G * (m2 * l2 / 2 + m3 * (l2 + l3 / 2) + pay * (l2 + l3)),
               G * (m3 * l3 / 2 + pay * l3))
    np.testing.assert_allclose(cfg.hold_torque, by_hand)
    reach = machine.boom_pivot[0] + l1 + l2 + l3
    inertia = swing_inertia(machine, (0.0, 0.0, 0.0, 0.0)) + pay * reach**2
    # stretched out level, the machine's own inertia is the largest it has in its workspace
    poses = [machine.home, machine.joint_lower, machine.joint_upper]
    assert all(swing_inertia(machine, p) <= inertia - pay * reach**2 for p in poses)
    assert cfg.swing_torque == 0.5 * machine.swing.torque_max
    assert cfg.swing_time == pytest.approx(2 * inertia * machine.swing.speed_max / cfg.swing_torque)
    # the hold pressure is what the cylinder needs against that torque at this pose
    theta = np.array([machine.home])
    hold = wd.hold_pressures(theta, cfg)[0]
    for j, cyl in enumerate(machine.cylinders):
        arm = hydraulics.moment_arm(cyl, machine.home[j + 1], machine.joint_lower[j + 1])
        assert wd.moment_arms(theta, cfg)[0, j] == pytest.approx(arm)
        force = by_hand[j] / arm
        assert hold[j] == pytest.approx((force + machine.p_back * cyl.area_rod) / cyl.area_head)
        assert hold[j + 3] == pytest.approx((force + machine.p_back * cyl.area_head) / cyl.area_rod)
    bounds = wd.free_motion_bounds(theta, cfg)[0]
    assert np.all(bounds <= cfg.relief_band * machine.relief)


def test_the_machines_differ_where_their_profiles_do():
    lab, big = (wd.WatchdogConfig.for_machine(m) for m in (LAB, CAT320))
    assert big.relief / lab.relief == pytest.approx(CAT320.relief / LAB.relief)
    assert big.swing_torque / lab.swing_torque == pytest.approx(CAT320.swing.torque_max / LAB.swing.torque_max)
    assert big.swing_time > lab.swing_time  # far more inertia per unit of torque
    assert set(MACHINES) == {"lab", "20t"}


def test_the_stall_time_gives_the_shipped_rules_their_tries():
    """A push that never lets go is counted at its onset and once per `repeat` period after,
    so the give-up (N counts) comes (N - 1) periods in; the relief and no-progress watchdogs
    leave the way back one period more to release the load: N periods in all."""
    import digfuzz
    from digfuzz import rulesets

    ruleset = digfuzz.load(rulesets.path("arm_digging"))
    sig = digfuzz.compile(ruleset).signature
    tries, give_up = sig.role("tries").target, sig.role("give_up").target
    (counter,) = [c for c in ruleset.counters if c.name == tries]
    budget = sig.gate(give_up, tries) * counter.repeat * DT
    assert budget <= CFG.stall_time


# --- the loop and the verdicts --------------------------------------------------------------


@dataclass
class _Obs:
    t: float
    p_head: tuple = (1e6, 1e6, 1e6)
    p_rod: tuple = (0.3e6, 0.3e6, 0.3e6)
    theta: tuple = LAB.home
    theta_dot: tuple = (0.0, 0.0, 0.0, 0.0)
    tip_rz: tuple = (2.0, 0.2)
    sonar_range: float = math.inf
    sonar_valid: bool = False
    fill: float = 0.0


class _Env:
    """Time goes by; nothing else happens (``p_head`` can be set)."""

    def __init__(self, p_head=(1e6, 1e6, 1e6)):
        self.t, self.p_head, self.commands = 0.0, p_head, []

    def reset(self, seed=None):
        self.t = 0.0
        return _Obs(self.t, p_head=self.p_head)

    def step(self, command):
        self.commands.append(command)
        self.t += DT
        return _Obs(self.t, p_head=self.p_head)

    def info(self):
        return {}


class _Idle:
    """A controller that digs for ever and never moves."""

    def init(self, obs):
        return None

    def step(self, state, obs):
        n = obs.batch
        return state, Commands(np.zeros((n, 3)), np.full(n, np.nan), np.zeros(n)), {
            "phase": np.full(n, cycle.DIG)}


def _command(**kw):
    return kw


def test_an_episode_that_runs_out_its_time_is_logged():
    ep = loop.run_episode([_Env(), _Env()], _Idle(), _command, cfg=loop.LoopConfig(max_time=0.5))
    limits = [f for f in ep.faults if f["kind"] == "time_limit"]
    assert [f["row"] for f in limits] == [0, 1] and limits[0]["t"] == pytest.approx(0.5)
    assert "ran out in dig" in limits[0]["detail"]


def test_a_watchdog_stops_the_episode_before_its_time_runs_out():
    cfg = loop.LoopConfig(max_time=CFG.stall_time + 5.0, watchdog=CFG)
    env = _Env(p_head=(RELIEF, 1e6, 1e6))
    ep = loop.run_episode([env], _Idle(), _command, cfg=cfg)
    kinds = [f["kind"] for f in ep.faults]
    assert kinds == ["relief_too_long", sf.ALL_STOP]  # the back-off, then the halt; no time limit
    a = ep.arrays()
    trip = int(np.argmax(a["safety_bits"][:, 0] & sf.RELIEF_HELD))
    assert a["t"][trip, 0] == pytest.approx(CFG.stall_time)
    assert a["cmd_joint_velocity"][trip, 0, 0] < 0.0  # the boom backs off (rate-limited)
    assert a["stopped"][-1, 0] and a["t"][-1, 0] <= CFG.stall_time + CFG.backoff_time + DT


def test_control_tick_puts_a_swing_back_off_in_velocity_mode():
    class Pushing(_Idle):
        def step(self, state, obs):
            n = obs.batch
            return state, Commands(np.zeros((n, 3)), np.full(n, CFG.swing_torque), np.full(n, np.nan)), {
                "phase": np.full(n, cycle.SWING)}

    cfg = loop.LoopConfig(max_time=CFG.swing_time + 0.5, watchdog=CFG)
    ep = loop.run_episode([_Env()], Pushing(), _command, cfg=cfg)
    a = ep.arrays()
    after = a["safety_bits"][:, 0] & sf.TRANSPORT_LOAD != 0
    assert after.any() and np.all(np.isnan(a["cmd_swing_torque"][after, 0]))
    assert np.all(np.isfinite(a["cmd_swing_torque"][~after, 0]))  # torque mode until the trip
    assert a["cmd_swing_velocity"][after, 0].min() < 0.0  # turned back, away from the push


def test_the_loop_gives_the_watchdogs_its_deadline():
    class Crawling(_Idle):
        """Its tip nears a target 1 m away at 1 cm/s (by the clock): 100 s for a 10 s episode."""

        def progress(self, state, obs):
            x = 0.01 * np.asarray(obs.t, float)
            return Progress(np.column_stack([x, 0 * x, 0 * x]),
                            np.column_stack([0 * x + 1.0, 0 * x, 0 * x]), x >= 0.0)

    cfg = loop.LoopConfig(max_time=10.0, watchdog=CFG)
    ep = loop.run_episode([_Env()], Crawling(), _command, cfg=cfg)
    kinds = [f["kind"] for f in ep.faults]
    assert kinds == ["too_slow", sf.ALL_STOP]  # stopped 4 s early, not at the time limit
    trip = ep.faults[0]
    step = CFG.progress_tol / 0.01
    assert CFG.pace_steps * step <= trip["t"] <= CFG.pace_steps * (step + DT) + DT
    assert f"{10.0 - trip['t']:.1f} s left in dig" in trip["detail"]


def _verdict_episode(faults):
    ep = loop.Episode()
    ep.faults = list(faults)
    return ep


def test_verdicts_fail_on_a_time_limit_and_name_every_trip():
    passed = verdicts.Verdict("S-a", True, "path followed", {"rms_m": 0.01})
    limit = sf.fault_record(0, 30.0, sf.TIME_LIMIT, "30 s ran out in dig")
    v = verdicts.with_faults(passed, _verdict_episode([limit]), 0)
    assert not v.ok and "time limit" in v.reason and "without any fault" in v.reason
    assert v.metrics["time_limit"] is True and v.metrics["watchdog"] == "none"
    trip = sf.fault_record(0, 12.5, sf.RELIEF_HELD, "boom head at 24.5 MPa")
    v = verdicts.with_faults(passed, _verdict_episode([trip]), 0)
    assert not v.ok and "relief_too_long at 12.50 s: boom head" in v.reason
    assert v.metrics["watchdog"] == "relief_too_long@12.50s"
    # another row's trip is not this row's; a safe stop is a pass where the scenario says so
    assert verdicts.with_faults(passed, _verdict_episode([dict(trip, row=1)]), 0).ok
    kept = verdicts.with_faults(passed, _verdict_episode([trip]), 0, trips_fail=False)
    assert kept.ok and "relief_too_long" in kept.reason


def test_every_watchdog_kind_is_in_the_one_taxonomy():
    kinds = set(sf.FAULT_NAMES.values())
    assert {"relief_too_long", "transport_overload", "no_progress", "too_slow",
            "time_limit"} <= kinds
    assert set(verdicts.WATCHDOG_KINDS) == {"relief_too_long", "transport_overload", "no_progress",
                                            "too_slow"}
    assert len(kinds) == len(sf.FAULT_NAMES)  # one name per bit


def test_a_blind_swing_into_the_board_is_stopped_and_backed_off():
    """Closed loop, T-2 with the sonar blinded: the bucket meets the board unseen and the
    swing law pushes on; the swing-torque watchdog stops it and turns it back."""
    from digfuzz.experiments.episode import prepare
    from digfuzz.sim.env import Command

    env, ctl, loop_cfg, ctx, _ = prepare("T-2", 0)
    blind = lambda i, o: replace(o, sonar_valid=False, sonar_range=np.inf)
    try:
        ep = loop.run_episode([env], ctl, Command, cfg=loop_cfg, seeds=[0], observe=blind)
    finally:
        env.close()
    v = verdicts.judge(ep, ctx)
    kinds = [f["kind"] for f in ep.faults]
    assert kinds == ["transport_overload", sf.ALL_STOP], kinds
    assert "swing torque" in ep.faults[0]["detail"]
    contacts = np.array([t[0]["contact_count"] for t in ep.truth])
    a = ep.arrays()
    trip = int(np.argmax(a["safety_bits"][:, 0] & sf.TRANSPORT_LOAD))
    touched = int(np.argmax(contacts > 0))
    assert 0 < touched < trip  # it did touch (the case is real) ...
    assert a["t"][trip, 0] - a["t"][touched, 0] <= loop_cfg.watchdog.swing_time + 0.5
    assert contacts[-1] == contacts[min(trip + 50, len(contacts) - 1)]  # ... and let go
    assert a["theta"][-1, 0, 0] < a["theta"][trip, 0, 0]  # turned back, away from the board
    assert not v.ok and "contact" in v.reason and "transport_overload" in v.reason
