"""Each fault mode ends in the safe state within one tick; no NaN command ever leaves."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from digfuzz.runtime import safety as sf

CFG = sf.SafetyConfig(lo=(-1.0, -1.0, -50.0), hi=(1.0, 1.0, 50.0), max_step=(0.1, 0.1, 100.0),
                      zero_hold=(False, False, True), sonar_invalid_ticks=3)
GOOD = np.array([[1.0, 2.0, 3.0]])


def tick(state, cmd, *, sensors=GOOD, stamp=0.0, sonar=2.0, transport=True, now=0.0):
    return sf.safety_step(state, np.array([cmd]), sensors=sensors, stamp=np.array([stamp]),
                          sonar=np.array([sonar]), in_transport=np.array([transport]),
                          now=now, cfg=CFG)


def start():
    return sf.init_safety(np.array([[0.2, 0.3, 5.0]]))


def test_good_tick_passes_the_command():
    _, cmd, bits, faults = tick(start(), [0.25, 0.35, 10.0])
    assert np.allclose(cmd, [[0.25, 0.35, 10.0]]) and bits[0] == 0 and faults == []


def test_nan_sensor_holds_in_the_same_tick():
    _, cmd, bits, faults = tick(start(), [0.25, 0.35, 10.0], sensors=np.array([[1, np.nan, 3]]))
    assert bits[0] & sf.SENSOR_NONFINITE
    assert np.allclose(cmd, [[0.2, 0.3, 0.0]])  # positions held, torque zeroed
    assert faults == [{"row": 0, "t": 0.0, "kind": "sensor_nonfinite"}]


def test_inf_sensor_holds():
    _, cmd, bits, _ = tick(start(), [0.9, 0.9, 10.0], sensors=np.array([[np.inf, 2, 3]]))
    assert bits[0] & sf.SENSOR_NONFINITE and np.allclose(cmd, [[0.2, 0.3, 0.0]])


def test_stale_sample_holds_and_releases_when_fresh():
    state, cmd, bits, faults = tick(start(), [0.25, 0.35, 10.0], stamp=0.0, now=1.0)
    assert bits[0] & sf.SENSOR_STALE and np.allclose(cmd, [[0.2, 0.3, 0.0]])
    assert faults[0]["kind"] == "sensor_stale" and faults[0]["t"] == 1.0
    state, cmd, bits, faults = tick(state, [0.25, 0.35, 10.0], stamp=1.01, now=1.02)
    assert bits[0] == 0 and np.allclose(cmd, [[0.25, 0.35, 10.0]]) and faults == []


def test_fault_logged_once_per_onset():
    state, _, _, first = tick(start(), [0.2, 0.3, 0.0], sensors=np.array([[np.nan, 2, 3]]))
    state, _, _, second = tick(state, [0.2, 0.3, 0.0], sensors=np.array([[np.nan, 2, 3]]))
    assert len(first) == 1 and second == []


def test_sonar_below_hard_minimum_stops_for_good():
    state, cmd, bits, faults = tick(start(), [0.25, 0.35, 10.0], sonar=0.5 * CFG.sonar_min)
    assert bits[0] & sf.SONAR_TOO_CLOSE and state.stopped[0]
    assert np.allclose(cmd, [[0.2, 0.3, 0.0]])
    assert {f["kind"] for f in faults} == {"sonar_too_close", "all_stop"}
    state, cmd, _, _ = tick(state, [0.25, 0.35, 10.0], sonar=2.0, now=0.01, stamp=0.01)
    assert state.stopped[0] and np.allclose(cmd, [[0.2, 0.3, 0.0]])  # latched


def test_sonar_close_outside_transport_is_not_a_fault():
    # while digging the sonar looks at the ground or the dig face
    state, _, bits, _ = tick(start(), [0.25, 0.35, 1.0], sonar=0.01, transport=False)
    assert bits[0] == 0 and not state.stopped[0]


def test_sonar_invalid_for_n_ticks_stops():
    state = start()
    for k in range(CFG.sonar_invalid_ticks):
        state, cmd, bits, _ = tick(state, [0.2, 0.3, 1.0], sonar=np.nan, now=0.01 * k,
                                   stamp=0.01 * k)
        assert state.stopped[0] == (k == CFG.sonar_invalid_ticks - 1)
    assert bits[0] & sf.SONAR_INVALID and np.allclose(cmd, [[0.2, 0.3, 0.0]])


def test_no_echo_is_not_invalid():
    state = start()
    for k in range(2 * CFG.sonar_invalid_ticks):
        state, _, bits, _ = tick(state, [0.2, 0.3, 1.0], sonar=np.inf)
    assert not state.stopped[0] and bits[0] == 0


def test_nan_command_channel_is_held_not_passed():
    _, cmd, bits, _ = tick(start(), [np.nan, 0.35, np.nan])
    assert bits[0] & sf.COMMAND_NONFINITE and np.allclose(cmd, [[0.2, 0.35, 0.0]])


def test_rate_and_saturation_limits():
    state, cmd, bits, faults = tick(start(), [0.9, -0.9, 500.0])
    assert np.allclose(cmd, [[0.3, 0.2, 50.0]])
    assert bits[0] & sf.RATE_LIMITED and bits[0] & sf.SATURATED and faults == []


def test_rows_are_independent():
    state = sf.init_safety(np.zeros((2, 3)))
    sensors = np.array([[1.0, 2, 3], [np.nan, 2, 3]])
    _, cmd, bits, faults = sf.safety_step(
        state, np.full((2, 3), 0.05), sensors=sensors, stamp=np.zeros(2), sonar=np.ones(2),
        in_transport=np.ones(2, bool), now=0.0, cfg=CFG)
    assert bits[0] == 0 and bits[1] & sf.SENSOR_NONFINITE
    assert np.allclose(cmd, [[0.05, 0.05, 0.05], [0, 0, 0]]) and faults[0]["row"] == 1


finite_or_not = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64))


@given(st.lists(st.tuples(finite_or_not, finite_or_not, finite_or_not, finite_or_not,
                          finite_or_not), min_size=1, max_size=30))
def test_never_a_nan_command_and_always_within_limits(ticks):
    state = start()
    lo, hi, step, _ = CFG.arrays()
    for k, (a, b, c, sensor, sonar) in enumerate(ticks):
        last = state.last
        state, cmd, _, _ = tick(state, [a, b, c], sensors=np.array([[sensor, 1.0, 1.0]]),
                                sonar=sonar, now=0.01 * k, stamp=0.01 * k)
        assert np.all(np.isfinite(cmd))
        assert np.all(cmd >= lo) and np.all(cmd <= hi)
        moved = np.abs(cmd - last)[0]
        assert np.all((moved <= step + 1e-12) | CFG.arrays()[3])  # torques may drop to 0
