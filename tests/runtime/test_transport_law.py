"""Eq. 3: the stiffness profile, the sign convention, the resistance torque, the surface,
and the closed loop on a rigid-swing stand-in."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from digfuzz.runtime import apf
from digfuzz.runtime import transport as tr

from .fakes import FakeSwing, run_transport

# the gate the lab rig's controller derives (runtime.setup.outlier_gate: T-2..T-5's sonar,
# 0.4 rad/s at 1.9 m)
CFG = tr.TransportConfig(outlier_gate=0.1005)


def test_scale_is_one_in_free_space_and_without_echo():
    d = np.array([CFG.d0, 2 * CFG.d0, np.inf, np.nan])
    assert np.all(tr.impedance_scale(d, CFG.d0, CFG.dd) == 1.0)


def test_scale_is_square_law_inside_and_zero_at_the_surface():
    d = np.array([0.9, 0.5, 0.35]) * CFG.d0  # inside (dd, d0)
    assert np.allclose(tr.impedance_scale(d, CFG.d0, CFG.dd), (d / CFG.d0) ** 2)
    assert tr.impedance_scale(np.array([CFG.dd]), CFG.d0, CFG.dd)[0] == 0.0
    assert tr.impedance_scale(np.array([0.5 * CFG.dd]), CFG.d0, CFG.dd)[0] == 0.0


@given(st.floats(0.0, 3.0), st.floats(0.0, 3.0))
def test_scale_never_grows_toward_the_obstacle(a, b):
    near, far = sorted((a, b))
    s = tr.impedance_scale(np.array([near, far]), CFG.d0, CFG.dd)
    assert s[0] <= s[1]


def test_restoring_sign_convention():
    # ahead of the target -> negative torque; moving faster than planned -> braking
    far = np.array([np.inf])
    args = dict(lever=np.array([2.0]), d=far, direction=1.0, cfg=CFG)
    tau, _ = tr.impedance_torque(np.array([0.1]), np.array([0.0]), 0.0, 0.0, **args)
    assert tau[0] == pytest.approx(-CFG.kp * 0.1)
    tau, _ = tr.impedance_torque(np.array([0.0]), np.array([0.2]), 0.0, 0.0, **args)
    assert tau[0] == pytest.approx(-CFG.cv * 0.2)


def test_no_stiffness_or_damping_at_the_surface():
    # at d = dd the error terms vanish: only the resistance torque is left
    lever, omega = np.array([2.0]), np.array([0.1])
    tau, trace = tr.impedance_torque(np.array([-0.5]), omega, 0.0, 0.3, lever,
                                     np.array([CFG.dd]), 1.0, CFG)
    assert trace["sigma"][0] == 0.0
    assert tau[0] == pytest.approx(-CFG.gamma * 4.0 * 0.1)


def test_resistance_torque_only_inside_the_region():
    lever = np.array([2.0, 2.0])
    d = np.array([0.5 * CFG.d0, 1.5 * CFG.d0])
    tau_r = tr.resistance_torque(np.array([0.3, 0.3]), lever, d, CFG.d0, CFG.gamma)
    assert tau_r[0] == pytest.approx(-CFG.gamma * 4.0 * 0.3)
    assert tau_r[1] == 0.0


def test_surface_pushes_back_only_inside_dd():
    lever = np.array([2.0, 2.0])
    d = np.array([0.5 * CFG.dd, 1.5 * CFG.dd])
    tau = tr.surface_torque(np.zeros(2), lever, d, 1.0, CFG)
    assert tau[0] < 0 and tau[1] == 0.0
    assert tr.surface_torque(np.zeros(1), lever[:1], d[:1], -1.0, CFG)[0] > 0


def test_apf_repulsion_grows_toward_the_obstacle_and_vanishes_outside():
    d = np.array([0.1, 0.3, 0.9, 1.5])
    f = apf.repulsive_force(d, 6.0, 1.0)
    assert np.all(np.diff(f[:3]) < 0) and f[3] == 0.0


@pytest.mark.parametrize("law", ["impedance", "apf"])
def test_free_swing_reaches_the_goal(law):
    cfg = tr.replace(CFG, law=law)
    run = run_transport(FakeSwing(theta_wall=np.inf), cfg, goal=1.5)
    assert run["phase"][-1] == tr.ARRIVED
    assert abs(run["theta"][-1] - 1.5) < cfg.settle_tol


@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_stops_at_the_surface_climbs_over_and_arrives(noise):
    plant = FakeSwing(height=0.8, noise=noise)
    run = run_transport(plant, CFG, z_goal=0.9, seed=3)
    gap = run["gap"][np.isfinite(run["gap"])]
    first_climb = np.argmax(run["phase"] == tr.CLIMB)
    assert run["phase"][first_climb] == tr.CLIMB
    assert 0.8 * CFG.dd <= run["gap"][first_climb] <= 1.2 * CFG.dd
    assert gap.min() >= 0.8 * CFG.dd  # never near the face, let alone touching it
    assert run["raises"][-1] == 0  # the board is below the target height
    assert run["phase"][-1] == tr.ARRIVED


def test_taller_obstacle_raises_the_target_by_dh():
    run = run_transport(FakeSwing(height=0.85), CFG, z_goal=0.6)
    # 0.6 -> 0.7 -> 0.8 -> 0.9: three raises of dh until the face disappears
    assert run["raises"][-1] == 3
    assert run["phase"][-1] == tr.ARRIVED
    assert run["z"][-1] >= 0.85


def _seen_at(d):
    return tr.replace(tr.init_transport(0.0, 0.5, 1), d_echo=np.array([d]),
                      theta_echo=np.array([0.0]), last_sample=np.array([d]))


def _after(state, est, sample):
    return tr.replace(state, rejects=est.rejects, doubt_d=est.doubt_d, doubt_theta=est.doubt_theta,
                      last_sample=np.array([sample]))


ESTIMATE_ARGS = (np.array([0.0]), np.array([0.0]), np.array([2.0]), 1.0, CFG)


def test_a_phantom_far_echo_is_doubted_until_a_second_one_agrees():
    state = _seen_at(0.3)
    est = tr.estimate_distance(state, np.array([2.5]), *ESTIMATE_ARGS)
    assert est.echo[0] and not est.new[0] and est.d[0] == pytest.approx(0.3) and est.rejects[0] == 1
    state = _after(state, est, 2.5)
    est = tr.estimate_distance(state, np.array([2.4]), *ESTIMATE_ARGS)
    assert est.d[0] > 1.0  # two far readings that agree are believed: the obstacle has gone
    assert np.isnan(est.doubt_d[0])


def test_two_far_echoes_that_disagree_are_both_doubted():
    """T-5 seed 1072: a phantom at 1.1 m, a dropout, a phantom at 3.5 m; the second was
    believed as 'two in a row' and the bucket swung on into the board."""
    state = _seen_at(0.3)
    est = tr.estimate_distance(state, np.array([1.1]), *ESTIMATE_ARGS)
    state = _after(state, est, 1.1)
    est = tr.estimate_distance(state, np.array([np.inf]), *ESTIMATE_ARGS)  # a dropout
    assert not est.new[0] and np.isnan(est.doubt_d[0])  # ends the doubt
    state = _after(state, est, np.nan)
    est = tr.estimate_distance(state, np.array([3.5]), *ESTIMATE_ARGS)
    assert not est.new[0] and est.d[0] == pytest.approx(0.3) and est.rejects[0] == 2
    state = _after(state, est, 3.5)
    est = tr.estimate_distance(state, np.array([0.29]), *ESTIMATE_ARGS)
    assert est.new[0] and est.d[0] < 0.31 and np.isnan(est.doubt_d[0])


def test_two_agreeing_phantoms_with_a_dropout_between_are_not_believed():
    """T-5 seed 2162: dropout, phantom 2.35 m, dropout, phantom 2.40 m."""
    state = _seen_at(0.3)
    for sample in (2.35, np.inf, 2.40):
        est = tr.estimate_distance(state, np.array([sample]), *ESTIMATE_ARGS)
        assert not est.new[0] and est.d[0] == pytest.approx(0.3)
        state = _after(state, est, sample if np.isfinite(sample) else np.nan)


def test_a_nearer_surprise_is_taken_at_once():
    est = tr.estimate_distance(_seen_at(0.8), np.array([0.2]), *ESTIMATE_ARGS)
    assert est.d[0] < 0.8


def test_the_outlier_gate_is_the_sonars_noise_at_d0_and_one_samples_swing():
    """runtime.setup.outlier_gate: 5 sigma of the sensor at d0 plus the arc swept between two
    samples; a far phantom the old 0.25 m gate blended in (T-5 seed 11032: 0.23 m beyond the
    estimate, 2 cm from the board) is beyond it."""
    from digfuzz.runtime.setup import outlier_gate
    from digfuzz.sim.sonar import SonarConfig

    sonar = SonarConfig()
    gate = outlier_gate(sonar, tr.TransportConfig(), omega=0.4, radius=1.9)
    noise = sonar.sigma0 + sonar.sigma_rel * 0.5
    assert gate == pytest.approx(5 * noise + 0.4 * 1.9 / sonar.rate_hz)
    assert gate == pytest.approx(CFG.outlier_gate)
    assert gate < 0.2
    noisier = outlier_gate(tr.replace(sonar, sigma0=2 * sonar.sigma0), tr.TransportConfig(), 0.4, 1.9)
    assert noisier == pytest.approx(gate + 5 * sonar.sigma0)


def test_a_far_reading_inside_the_old_gate_is_doubted_now():
    state = _seen_at(0.2)
    est = tr.estimate_distance(state, np.array([0.43]), *ESTIMATE_ARGS)  # 0.23 m farther
    assert not est.new[0] and est.d[0] == pytest.approx(0.2) and est.rejects[0] == 1
    state = _after(state, est, 0.43)
    est = tr.estimate_distance(state, np.array([0.19]), *ESTIMATE_ARGS)  # the board again
    assert est.new[0] and est.d[0] < 0.2 and np.isnan(est.doubt_d[0])
