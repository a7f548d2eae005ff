"""The work-cycle controller: dig -> lift -> swing -> dump -> swing back, each phase run by
its own small controller and sequenced by ``cycle.TRANSITIONS``.

The digging controller (and its kernel call) runs every tick for the whole batch, so that
one kernel call serves every machine whatever its phase; the other phases are plain numpy.
A dig-only scenario ends after the lift (``finish``); a transport-only one starts at swing.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from . import arm, cycle
from . import transport as tr
from .controller import Commands, Obs, Progress
from .digging import FINISHED, RETURNED, RETURNING, DiggingConfig, DigState, commanded_tip, dig_step, init_dig
from ..sim import kinematics as kin


@dataclass(frozen=True)
class LiftConfig:
    height: float = 0.40  # m, tip height to lift to after the dig
    pitch: float = -3.0  # rad, bucket pitch once curled: chord back, mouth up
    rate: float = 0.25  # m/s of tip, and rad/s of pitch, while lifting


@dataclass(frozen=True)
class TransportPlan:
    theta_goal: float  # rad, swing angle of the dump point
    z_goal: float  # m, tip height at the dump point
    r: float  # m, carry radius of the tip
    theta_home: float = 0.0  # rad, where the swing back ends
    rise_fraction: float = 1.0  # the planned height reaches z_goal at this fraction of the swing
    pitch: float = -3.0  # rad, carry pitch (curled, mouth up)
    dump_pitch: float = -1.3  # rad, bucket opened (mouth down)
    dump_time: float = 1.0  # s held open

    @classmethod
    def of_rows(cls, plans) -> TransportPlan:
        """One plan whose dump angle is per row ((N,)), for a batch of episodes whose jitter
        moved the dump point only; every other field must agree (ValueError naming it)."""
        plans = tuple(plans)
        first = plans[0]
        for f in fields(cls):
            if f.name != "theta_goal" and any(getattr(p, f.name) != getattr(first, f.name) for p in plans):
                raise ValueError(f"the rows' transport plans differ in {f.name}: one batch needs one")
        return replace(first, theta_goal=np.array([p.theta_goal for p in plans], float))


@dataclass(frozen=True)
class SonarMount:
    """Where the sonar sits (docs/sim-api.md): its offset in the link frame, x along the
    link from its pivot, y sideways (toward the swing), z normal (bucket mouth side is -z)."""

    link: str = "bucket"  # "arm" or "bucket"
    offset: tuple[float, float, float] = (0.2, 0.22, -0.12)
    # every transducer of an array (their echoes are combined as the nearest); () = offset alone
    offsets: tuple[tuple[float, float, float], ...] = ()


@dataclass(frozen=True)
class CycleConfig:
    arm: arm.ArmConfig = field(default_factory=arm.ArmConfig)
    dig: DiggingConfig | None = None
    lift: LiftConfig = field(default_factory=LiftConfig)
    transport: TransportPlan | None = None
    swing: tr.TransportConfig = field(default_factory=tr.TransportConfig)
    sonar: SonarMount = field(default_factory=SonarMount)
    dt: float = 0.01


@dataclass(frozen=True)
class CycleState:
    phase: np.ndarray  # (N,) cycle phase
    dig: DigState | None
    swing: tr.TransportState | None
    tip: np.ndarray  # (N, 3) commanded (r, z, pitch) outside digging
    joints: np.ndarray  # (N, 3) last joint targets
    timer: np.ndarray  # (N,) s in the current phase
    swing_dir: np.ndarray  # (N,) +1 to the dump, -1 back
    swing_z0: np.ndarray  # (N,) scoop-bottom height when the swing began


def sonar_height(theta: np.ndarray, mount: SonarMount, machine) -> np.ndarray:
    """Height of the sensor: link pivot + x along the link + z along the frame's z axis,
    which in the dig plane is (-sin a, cos a) for a link at absolute angle a. For an array,
    the lowest transducer: the combined echo is gone only once all of them are above a top."""
    out = np.empty(len(theta))
    k = 1 if mount.link == "arm" else 2
    offsets = mount.offsets or (mount.offset,)
    for i, t in enumerate(theta):
        pivot = kin.joint_points(t, machine)[k]
        a = kin.link_angles(t)[k]
        out[i] = min(pivot[1] + x * np.sin(a) + z * np.cos(a) for x, _, z in offsets)
    return out


def bucket_bottom(theta: np.ndarray, machine) -> np.ndarray:
    """Lowest point of the scoop: its pivot, its tip, or the far edge of its plates, which
    stand ``depth`` off the chord on the mouth side (bucket frame -z, docs/sim-api.md)."""
    out = np.empty(len(theta))
    for i, t in enumerate(theta):
        pts = kin.joint_points(t, machine)
        pitch = kin.link_angles(t)[2]
        mouth = machine.bucket.depth * np.array([np.sin(pitch), -np.cos(pitch)])
        out[i] = min(pts[2, 1], pts[3, 1], (pts[2] + mouth)[1], (pts[3] + mouth)[1])
    return out


def init_cycle(cfg: CycleConfig, obs: Obs) -> CycleState:
    n = obs.batch
    start = cycle.DIG if cfg.dig is not None else cycle.SWING
    tip = np.array([kin.fk(t, cfg.arm.machine) for t in obs.theta])
    return CycleState(
        phase=np.full(n, start), dig=init_dig(cfg.dig, obs) if cfg.dig else None,
        swing=tr.init_transport(obs.theta[:, 0], tip[:, 1], n) if cfg.transport else None,
        tip=tip, joints=np.array(obs.theta[:, 1:], float), timer=np.zeros(n),
        swing_dir=np.ones(n), swing_z0=bucket_bottom(obs.theta, cfg.arm.machine),
    )


def _rate(current, target, rate, dt):
    return current + np.clip(target - current, -rate * dt, rate * dt)


def _lift(cfg: CycleConfig, tip: np.ndarray, obs: Obs):
    """Curl the bucket about its pivot, then raise the tip straight up; lifted when both are
    there. Curling about the pivot (the bucket cylinder alone, as an operator closes the
    bucket) sweeps the teeth up through what lies in front of them - a stone the dig got
    under ends in the scoop; curling about the tip would swing the scoop away from it."""
    lc = cfg.lift
    pitch = _rate(tip[:, 2], lc.pitch, lc.rate, cfg.dt)
    lk = cfg.arm.machine.lengths[2]
    chord = lambda a: lk * np.column_stack([np.cos(a), np.sin(a)])  # noqa: E731 - pivot -> tip
    rz = tip[:, :2] - chord(tip[:, 2]) + chord(pitch)
    curled = np.abs(pitch - lc.pitch) < 1e-6
    z = np.where(curled, _rate(rz[:, 1], lc.height, lc.rate, cfg.dt), rz[:, 1])
    new = np.column_stack([rz[:, 0], z, pitch])
    lifted = curled & (obs.tip_rz[:, 1] >= lc.height - 0.03)
    return new, lifted


def _swing(cfg: CycleConfig, state: CycleState, obs: Obs, tip: np.ndarray, back: np.ndarray):
    plan = cfg.transport
    theta = obs.theta[:, 0]
    goal = np.where(back, plan.theta_home, plan.theta_goal)
    direction = np.where(back, -1.0, 1.0)
    machine = cfg.arm.machine
    # the planned height rises with swing progress; the controller may raise it further
    span = np.maximum(np.abs(plan.theta_goal - plan.theta_home), 1e-6)  # per row in a batch of plans
    progress = np.clip(np.abs(theta - plan.theta_home) / (span * plan.rise_fraction), 0.0, 1.0)
    # heights below are of the scoop's lowest point; the tip keeps its offset above it
    bottom = bucket_bottom(obs.theta, machine)
    offset = obs.tip_rz[:, 1] - bottom
    z_start = state.swing_z0
    z_goal = plan.z_goal - offset
    z_plan = np.where(back, np.maximum(z_goal, z_start), z_start + (z_goal - z_start) * progress)
    lever = np.maximum(obs.tip_rz[:, 0], 0.1)
    sonar = np.where(obs.sonar_valid, obs.sonar_range, np.inf)
    # a sonar facing the dump cannot see on the way back: it reports nothing there
    sonar = np.where(back, np.inf, sonar)
    st, tau, z_target, trace = tr.transport_step(
        state.swing, theta=theta, omega=obs.theta_dot[:, 0], sonar=sonar,
        tip_z=bottom, sonar_z=sonar_height(obs.theta, cfg.sonar, machine), lever=lever,
        theta_goal=goal, z_goal=z_goal, z_plan=z_plan, direction=direction, dt=cfg.dt,
        cfg=cfg.swing)
    z_cmd = _rate(tip[:, 1], z_target + offset, cfg.swing.climb_speed, cfg.dt)
    new_tip = np.column_stack([_rate(tip[:, 0], plan.r, 0.2, cfg.dt), z_cmd,
                               _rate(tip[:, 2], plan.pitch, 0.5, cfg.dt)])
    return st, tau, new_tip, trace


def cycle_step(cfg: CycleConfig, state: CycleState, obs: Obs):
    n, dt = obs.batch, cfg.dt
    phase = state.phase
    trace: dict[str, Any] = {}
    cmd_joint = np.zeros((n, 3))
    tau = np.full(n, np.nan)
    swing_vel = np.zeros(n)
    tip = state.tip
    dig_state, events = state.dig, {}
    # what no row needs is skipped (the rows' values would all be thrown away);
    # np.count_nonzero is the cheapest "any" of a small bool array

    if cfg.dig is not None:
        dig_state, dig_cmd, dig_trace = dig_step(cfg.dig, state.dig, obs)
        trace.update({f"dig_{k}": v for k, v in dig_trace.items()})
        in_dig = phase == cycle.DIG
        cmd_joint = np.where(in_dig[:, None], dig_cmd.joint_velocity, cmd_joint)
        # the dig ends when the path is done, the bucket is full, or the bucket is back
        ended = in_dig & ((dig_state.mode == FINISHED) | (dig_state.mode == RETURNED))
        events[cycle.DIG_DONE] = ended
        if np.count_nonzero(in_dig):
            here = np.array([kin.fk(t, cfg.arm.machine) for t in obs.theta.tolist()])
            tip = np.where(in_dig[:, None], here, tip)

    lifting = phase == cycle.LIFT
    if np.count_nonzero(lifting):
        lift_tip, lifted = _lift(cfg, tip, obs)
        tip = np.where(lifting[:, None], lift_tip, tip)
        lifted = lifting & lifted
    else:
        lifted = lifting
    events[cycle.LIFTED] = lifted & (cfg.transport is not None)
    events[cycle.FINISH] = lifted & (cfg.transport is None)

    swing_state = state.swing
    if cfg.transport is not None:
        moving = cycle.in_transport(phase)
        back = phase == cycle.SWING_BACK
        st, tau_s, swing_tip, sw_trace = _swing(cfg, state, obs, tip, back)
        swing_state = _select(moving, st, state.swing)
        tau = np.where(moving, tau_s, tau)
        tip = np.where(moving[:, None], swing_tip, tip)
        trace.update({f"swing_{k}": v for k, v in sw_trace.items()})
        arrived = swing_state.phase == tr.ARRIVED
        events[cycle.AT_DUMP] = (phase == cycle.SWING) & arrived
        events[cycle.HOME] = back & arrived
        dumping = phase == cycle.DUMP
        open_pitch = _rate(tip[:, 2], cfg.transport.dump_pitch, 1.0, dt)
        tip = np.where(dumping[:, None], np.column_stack([tip[:, :2], open_pitch]), tip)
        events[cycle.DUMPED] = dumping & (state.timer >= cfg.transport.dump_time)
        swing_vel = np.where(moving, np.nan, 0.0)

    # boom/arm/bucket follow the commanded tip outside the dig
    outside = phase != cycle.DIG
    if np.count_nonzero(outside):
        joints, _ = arm.joint_targets(tip, state.joints, cfg.arm)
        rate = (joints - state.joints) / dt
        omega = arm.track(obs.theta[:, 1:], joints, rate, cfg.arm)
        cmd_joint = np.where(outside[:, None], omega, cmd_joint)
        joints = np.where(outside[:, None], joints, obs.theta[:, 1:])
    else:
        joints = np.array(obs.theta[:, 1:], float)
    terminal = (phase == cycle.DONE) | (phase == cycle.STOPPED)
    if np.count_nonzero(terminal):
        cmd_joint = np.where(terminal[:, None], 0.0, cmd_joint)
        tau = np.where(terminal, np.nan, tau)
        swing_vel = np.where(terminal, 0.0, swing_vel)

    new_phase = cycle.advance(phase, events)
    changed = new_phase != phase
    if swing_state is not None and np.count_nonzero(changed):
        swing_state = _restart_swing(cfg, new_phase, phase, swing_state, obs, tip)
    starting = changed & cycle.in_transport(new_phase)
    z0 = np.where(starting, bucket_bottom(obs.theta, cfg.arm.machine), state.swing_z0) \
        if np.count_nonzero(starting) else state.swing_z0
    timer = np.where(changed, 0.0, state.timer + dt)
    new = CycleState(phase=new_phase, dig=dig_state, swing=swing_state, tip=tip, joints=joints,
                     timer=timer, swing_dir=state.swing_dir, swing_z0=z0)
    trace.update(phase=new_phase, events={k: np.asarray(v) for k, v in events.items()})
    return new, Commands(cmd_joint, tau, swing_vel), trace


def _select(mask, a: tr.TransportState, b: tr.TransportState) -> tr.TransportState:
    out = {}
    for f in a.__dataclass_fields__:
        va, vb = getattr(a, f), getattr(b, f)
        out[f] = np.where(mask, va, vb)
    return tr.TransportState(**out)


def _restart_swing(cfg, new_phase, phase, swing_state, obs, tip):
    """A fresh transport state when a swing (out or back) begins."""
    if swing_state is None:
        return None
    starting = (new_phase != phase) & cycle.in_transport(new_phase)
    if not np.any(starting):
        return swing_state
    fresh = tr.init_transport(obs.theta[:, 0], tip[:, 1], obs.batch)
    return _select(starting, fresh, swing_state)


@dataclass(frozen=True)
class WorkCycleController:
    cfg: CycleConfig

    def init(self, obs: Obs) -> CycleState:
        return init_cycle(self.cfg, obs)

    def step(self, state: CycleState, obs: Obs):
        return cycle_step(self.cfg, state, obs)

    def progress(self, state: CycleState, obs: Obs) -> Progress:
        """For the no-progress and pace watchdogs: where the tip is and where the present
        phase drives it, (N, 3) each; paced: the rows on the way back."""
        return progress_points(self.cfg, state, obs)


def progress_points(cfg: CycleConfig, state: CycleState, obs: Obs) -> Progress:
    """Tip and target in metres as (r, z, swing arc at the tip's radius): the dig (or way-back)
    target while digging, the commanded tip otherwise, the planned swing angle in transport.
    Paced: the way back, the one motion the runtime plans at its own speed from the start to
    the end (a dig's pushes are the rules', a swing slows where its law says)."""
    lever = np.maximum(obs.tip_rz[:, 0], 0.1)
    target_rz = state.tip[:, :2]
    if state.dig is not None:
        target_rz = np.where((state.phase == cycle.DIG)[:, None], commanded_tip(cfg.dig, state.dig),
                             target_rz)
    theta = obs.theta[:, 0]
    if state.swing is not None:
        theta = np.where(cycle.in_transport(state.phase), state.swing.theta_d, theta)
    tip = np.column_stack([obs.tip_rz, lever * obs.theta[:, 0]])
    paced = np.zeros(len(tip), bool)
    if state.dig is not None:
        paced = (state.phase == cycle.DIG) & (state.dig.mode == RETURNING)
    return Progress(tip, np.column_stack([target_rz, lever * theta]), paced)


