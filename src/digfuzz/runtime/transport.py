"""Transport: the paper's virtual resistance region and impedance control of the swing
joint (eq. 3), plus the climb-over logic. Pure numpy, batched over a leading axis.

Swing law (restoring form; the paper prints the error terms with the opposite, sensor-side
sign, which would push the joint away from its target):

    tau = -K~ (theta1 - theta1d) - C~ (omega1 - omega1d) + tau_r

    K~ = Kp * sigma(d),  C~ = Cv * sigma(d),
    sigma(d) = 1 in free space (d >= d0 or no echo), (d/d0)^2 for dd < d < d0, 0 for d <= dd
    tau_r = -gamma * l^2 * omega1 inside the region (d < d0), else 0

d is the (filtered) sonar distance to the obstacle face along the swing, l the distance
from the teeth to the swing axis, dd the paper's Delta-d: the virtual high-stiffness
surface. Inside dd the paper sets the normal impedance to zero; we add the surface itself
as a one-sided stiff spring-damper that pushes the bucket back out (so a noisy overshoot
can never carry it into the obstacle). See docs/runtime.md.

The obstacle's top is *sensed*: while the bucket climbs along the surface the sonar sees
the face; when the echo disappears the tip has passed the top. Nothing reads ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from .signals import low_pass


@dataclass(frozen=True)
class TransportConfig:
    kp: float = 2.0e4  # N*m/rad, free-space swing stiffness
    cv: float = 8.0e3  # N*m*s/rad, free-space swing damping
    # m, depth of the virtual resistance region: the lab rig's sonar sees a board face from
    # about 0.6 m (docs/runtime.md)
    d0: float = 0.5
    dd: float = 0.15  # m, the high-stiffness surface's distance from the obstacle face
    gamma: float = 1.0e3  # N*s/m: f_r = -gamma * l * omega, tau_r = f_r * l
    wall_k: float = 3.0e4  # N/m, stiffness of the virtual surface (normal direction)
    wall_c: float = 1.0e4  # N*s/m, its damping
    dh: float = 0.10  # m, temporary target-height raise when the obstacle is taller
    tau_max: float = 8.0e3  # N*m, swing torque saturation (lab swing motor 8.05 kN m)
    omega_plan: float = 0.3  # rad/s, planned swing speed
    lead_max: float = 0.15  # rad, how far the planned angle may run ahead of the actual one
    climb_speed: float = 0.15  # m/s, tip climb rate along the surface
    clear_margin: float = 0.12  # m, climb this much above the sensed top before going on
    clear_ticks: int = 30  # ticks without an echo = top passed (longer than sonar dropouts)
    stop_speed: float = 0.05  # rad/s, below this the bucket counts as stopped at the surface
    sonar_alpha: float = 0.5  # low-pass weight of a new sonar sample
    sonar_max: float = 4.0  # m, readings at or beyond this are "no echo"
    sonar_lead: float = 0.0  # m, how far the bucket's leading face is ahead of the sonar
    latency: float = 0.0  # s, age of a sonar reading when it arrives
    # m, a new reading this much farther than predicted is doubted; 0: derived from the
    # sonar's noise and the swing when the controller is built (setup.outlier_gate)
    outlier_gate: float = 0.0
    gate_sigmas: float = 5.0  # the derived gate's noise part, in the sonar's σ at d0
    settle_tol: float = 0.03  # rad, dump angle reached within this
    law: str = "impedance"  # swing law: a key of SWING_LAWS ("impedance" or "apf")
    apf_eta: float = 7.5  # N*m^2, APF repulsion gain: balances kp*lead_max near dd (baseline only)
    apf_rho0: float = 0.5  # m, APF region of influence (baseline only), as deep as d0


# phases of one transport, per row
SWING, CLIMB, PASS, ARRIVED = 0, 1, 2, 3
PHASE_NAMES = ("swing", "climb", "pass", "arrived")


def impedance_scale(d, d0: float, dd: float):
    """sigma(d): 1 outside the region (or with no echo: d = inf/NaN), (d/d0)^2 inside, 0 at dd."""
    d = np.asarray(d, dtype=float)
    inside = np.isfinite(d) & (d < d0)
    s2 = np.clip(np.nan_to_num(d, nan=d0, posinf=d0) / d0, 0.0, 1.0) ** 2
    return np.where(inside, np.where(d <= dd, 0.0, s2), 1.0)


def resistance_torque(omega, lever, d, d0: float, gamma: float):
    """tau_r = f_r * l with f_r = -gamma * l * omega, only inside the resistance region."""
    d = np.asarray(d, dtype=float)
    inside = np.isfinite(d) & (d < d0)
    return np.where(inside, -gamma * lever**2 * omega, 0.0)


def surface_torque(omega, lever, d, direction, cfg: TransportConfig):
    """The virtual high-stiffness surface at dd: a one-sided spring-damper on the normal
    distance, turned into a swing torque (force times lever). Zero while d > dd."""
    d = np.asarray(d, dtype=float)
    depth = np.where(np.isfinite(d), np.maximum(cfg.dd - d, 0.0), 0.0)
    toward = np.maximum(omega * direction, 0.0) * lever  # m/s, normal speed into the surface
    force = cfg.wall_k * depth + cfg.wall_c * toward * (depth > 0)
    return -direction * force * lever


def impedance_torque(theta, omega, theta_d, omega_d, lever, d, direction, cfg: TransportConfig):
    """Eq. 3 in restoring form plus the surface; returns (tau, trace dict)."""
    sigma = impedance_scale(d, cfg.d0, cfg.dd)
    tau_imp = -cfg.kp * sigma * (theta - theta_d) - cfg.cv * sigma * (omega - omega_d)
    tau_r = resistance_torque(omega, lever, d, cfg.d0, cfg.gamma)
    tau_s = surface_torque(omega, lever, d, direction, cfg)
    tau = np.clip(tau_imp + tau_r + tau_s, -cfg.tau_max, cfg.tau_max)
    return tau, {"sigma": sigma, "tau_r": tau_r, "tau_surface": tau_s}


def _apf(*args):
    from .apf import apf_torque  # the baseline lives beside; imported on first use

    return apf_torque(*args)


# swing laws share one signature: (theta, omega, theta_d, omega_d, lever, d, direction, cfg)
SWING_LAWS = {"impedance": impedance_torque, "apf": _apf}


@dataclass(frozen=True)
class TransportState:
    theta_d: np.ndarray  # planned swing angle, advanced along the plan
    d_filt: np.ndarray  # estimated distance of the bucket's leading face (inf: nothing seen)
    d_echo: np.ndarray  # the estimate at the last new sonar sample
    theta_echo: np.ndarray  # swing angle then (to dead-reckon between samples)
    last_sample: np.ndarray  # the last raw reading (a new one differs)
    rejects: np.ndarray  # consecutive new samples rejected as outliers
    doubt_d: np.ndarray  # the last doubted (far) reading as a distance, NaN when none is pending
    doubt_theta: np.ndarray  # swing angle then (to dead-reckon it)
    phase: np.ndarray  # int, SWING/CLIMB/PASS/ARRIVED
    z_target: np.ndarray  # height floor the climbs have asked for (m); the target is max(plan, floor)
    z_top: np.ndarray  # sensed obstacle top (tip height when the echo vanished), NaN unknown
    no_echo: np.ndarray  # consecutive ticks without an echo
    raises: np.ndarray  # number of dh raises so far


def init_transport(theta_start, z_start, batch: int) -> TransportState:
    ones = np.ones(batch)
    return TransportState(
        theta_d=np.asarray(theta_start, float) * ones,
        d_filt=np.full(batch, np.inf),
        d_echo=np.full(batch, np.inf),
        theta_echo=np.asarray(theta_start, float) * ones,
        last_sample=np.full(batch, np.nan),
        rejects=np.zeros(batch, dtype=int),
        doubt_d=np.full(batch, np.nan),
        doubt_theta=np.asarray(theta_start, float) * ones,
        phase=np.zeros(batch, dtype=int),
        z_target=np.asarray(z_start, float) * ones,
        z_top=np.full(batch, np.nan),
        no_echo=np.zeros(batch, dtype=int),
        raises=np.zeros(batch, dtype=int),
    )


class Estimate(NamedTuple):
    """What ``estimate_distance`` returns: the distance and the estimator's next state."""

    d: np.ndarray  # estimated distance of the leading face now (inf: nothing seen)
    d_echo: np.ndarray
    theta_echo: np.ndarray
    echo: np.ndarray  # this tick's reading is an echo
    new: np.ndarray  # ... a new one, and believed
    rejects: np.ndarray
    doubt_d: np.ndarray
    doubt_theta: np.ndarray


def estimate_distance(state: TransportState, sample, theta, omega, lever, direction,
                      cfg: TransportConfig) -> Estimate:
    """Distance of the bucket's leading face to the obstacle, from a slow, late sonar.

    Between samples (20 Hz) and through dropouts the estimate is dead-reckoned from the
    swing angle; a new sample is advanced by the sensor latency and blended in with
    weight sonar_alpha. Without an echo for clear_ticks the obstacle is forgotten.
    A new sample more than outlier_gate farther than predicted is doubted: it is believed
    only when the next sample is far too and agrees with it (within the gate, dead-reckoned;
    a dropout between them ends the doubt), so phantoms around dropouts never make an
    obstacle recede; a *nearer* surprise is taken at once."""
    echo = np.isfinite(sample) & (sample < cfg.sonar_max)
    new = echo & (sample != state.last_sample)
    ahead = direction * lever
    d_pred = state.d_echo - ahead * (theta - state.theta_echo)  # inf stays inf
    meas = sample - cfg.sonar_lead - ahead * omega * cfg.latency
    doubt_pred = state.doubt_d - ahead * (theta - state.doubt_theta)  # NaN: none pending
    with np.errstate(invalid="ignore"):
        far = new & np.isfinite(d_pred) & (meas - d_pred > cfg.outlier_gate)
        confirmed = far & (np.abs(meas - doubt_pred) <= cfg.outlier_gate)
    outlier = far & ~confirmed
    rejects = np.where(new, np.where(outlier, state.rejects + 1, 0), state.rejects)
    # a believed sample or a dropout ends the doubt: two far readings must follow each other
    doubt_d = np.where(outlier, meas, np.where(new | ~echo, np.nan, state.doubt_d))
    doubt_theta = np.where(outlier, theta, state.doubt_theta)
    new &= ~outlier
    with np.errstate(invalid="ignore"):  # inf - inf where nothing is seen; masked below
        blended = np.where(np.isfinite(d_pred), d_pred + cfg.sonar_alpha * (meas - d_pred), meas)
    d_echo = np.where(new, blended, state.d_echo)
    theta_echo = np.where(new, theta, state.theta_echo)
    d = np.where(new, blended, d_pred)
    return Estimate(d, d_echo, theta_echo, echo, new, rejects, doubt_d, doubt_theta)


def advance_plan(theta_d, theta, theta_goal, direction, dt, cfg: TransportConfig):
    """The planned angle moves toward the goal at omega_plan but never more than lead_max
    ahead of the actual angle: the plan waits while the bucket is held back."""
    step = cfg.omega_plan * dt
    ahead = direction * (theta_d + direction * step - theta)
    nxt = np.where(ahead > cfg.lead_max, theta + direction * cfg.lead_max, theta_d + direction * step)
    past_goal = direction * (nxt - theta_goal) > 0
    return np.where(past_goal, theta_goal, nxt)


def transport_step(state: TransportState, *, theta, omega, sonar, tip_z, lever, theta_goal,
                   z_goal, direction, dt, cfg: TransportConfig, z_plan=None, sonar_z=None):
    """One tick: returns (state, tau_swing, z_target, trace).

    ``direction`` is +1 or -1 (sign of theta_goal - theta_start); the sonar looks that way.
    Heights are of the part that must clear the obstacle (the scoop's lowest point):
    ``tip_z`` now, ``z_plan`` the planned height now (default: z_goal), ``z_goal`` the
    target height. ``sonar_z`` is the sensor's own height (default: tip_z): when the echo
    disappears the obstacle's top is at most there."""
    z_plan = z_goal if z_plan is None else z_plan
    sonar_z = tip_z if sonar_z is None else sonar_z
    sample = np.asarray(sonar, float)
    est = estimate_distance(state, sample, theta, omega, lever, direction, cfg)
    d_filt, d_echo, theta_echo, echo = est.d, est.d_echo, est.theta_echo, est.echo
    no_echo = np.where(echo, 0, state.no_echo + 1)
    # a dropout is not "no obstacle": the estimate lives on for clear_ticks, then is dropped
    lost = no_echo >= cfg.clear_ticks
    d_filt = np.where(lost, np.inf, d_filt)
    d_echo = np.where(lost, np.inf, d_echo)
    seen = np.isfinite(d_filt)
    phase = state.phase.copy()
    floor = state.z_target.copy()  # the height the climbs have asked for so far
    z_top = state.z_top.copy()
    raises = state.raises.copy()

    # SWING -> CLIMB: held at the surface (slow, near dd, obstacle seen)
    at_surface = seen & (d_filt <= 1.1 * cfg.dd) & (np.abs(omega) < cfg.stop_speed)
    phase = np.where((phase == SWING) & at_surface, CLIMB, phase)

    climbing = phase == CLIMB
    # climb along the surface to the target height; raise it by dh when the bucket is
    # there and the face is still seen (the obstacle is taller than the target height)
    floor = np.where(climbing, np.maximum(floor, z_goal), floor)
    raise_now = climbing & (tip_z >= floor - 0.02) & echo
    floor = np.where(raise_now, floor + cfg.dh, floor)
    raises = raises + raise_now
    # echo gone for clear_ticks while climbing: the sonar has passed the top
    top_seen = climbing & (no_echo >= cfg.clear_ticks)
    z_top = np.where(top_seen, np.where(np.isnan(z_top), sonar_z, z_top), z_top)
    floor = np.where(top_seen, np.maximum(floor, z_top + cfg.clear_margin), floor)
    phase = np.where(top_seen, PASS, phase)
    # PASS: hold the swing (zero impedance) until the scoop is clear_margin above the top
    cleared = (phase == PASS) & (tip_z >= z_top + cfg.clear_margin - 0.02)
    phase = np.where(cleared, SWING, phase)
    z_target = np.maximum(z_plan, floor)
    d_filt = np.where(phase == PASS, np.inf, d_filt)
    d_echo = np.where(phase == PASS, np.inf, d_echo)

    theta_d = advance_plan(state.theta_d, theta, theta_goal, direction, dt, cfg)
    hold = (phase == CLIMB) | (phase == PASS)
    # while held the plan waits at the actual angle
    theta_d = np.where(hold, theta, theta_d)
    omega_d = np.where(hold | (theta_d == theta_goal), 0.0, direction * cfg.omega_plan)
    law = SWING_LAWS[cfg.law]
    tau, trace = law(theta, omega, theta_d, omega_d, lever, d_filt, direction, cfg)
    # held at the surface: zero normal impedance (no pull toward the goal); only the
    # virtual resistance brakes the swing, and the surface keeps the bucket off the face
    tau_hold = (-cfg.gamma * lever**2 * omega
                + surface_torque(omega, lever, d_filt, direction, cfg))
    tau = np.clip(np.where(hold, tau_hold, tau), -cfg.tau_max, cfg.tau_max)

    arrived = (phase == SWING) & (np.abs(theta - theta_goal) < cfg.settle_tol) & (
        np.abs(omega) < 2 * cfg.stop_speed)
    phase = np.where(arrived, ARRIVED, phase)
    new = replace(state, theta_d=theta_d, d_filt=d_filt, d_echo=d_echo, theta_echo=theta_echo,
                  last_sample=np.where(echo, sample, np.nan), rejects=est.rejects,
                  doubt_d=est.doubt_d, doubt_theta=est.doubt_theta, phase=phase,
                  z_target=floor, z_top=z_top, no_echo=no_echo, raises=raises)
    trace = dict(trace, d=d_filt, phase=phase, raises=raises, z_target=z_target)
    return new, tau, z_target, trace
