"""Kernel.tick, the controller's single-call path: one packed call per tick gives the bits
of Kernel.step_traced (outputs, facts, events, counters, status, rules, and the state it carries)
over sequences of ticks with faulted rows, clamped inputs and counters that count again and
again; its readout layout; its input checks."""

from __future__ import annotations

import numpy as np
import pytest

import digfuzz
from digfuzz import rulesets
from digfuzz.compiler import kernel_core
from digfuzz.contract import State
from digfuzz.errors import KernelInputError

# a counter that counts often (re-armed below 0.2, repeat while held), a hold output, an
# event on the counter: every state field moves
TEXT = """ruleset r
input x in [0, 1] { L = right_shoulder(0, 1) }
input z in [0, 1] { H = right_shoulder(0.5, 1) }
output y in [0, 1] default 0.25 { up = right_shoulder(0, 1) }
output h in [0, 1] default hold { up = right_shoulder(0, 1) }
fact busy
event many above 0.5
counter n counts rule 1 above 0.5 rearm below 0.2 repeat 3 ticks reset when z is H
block b {
  rule 1: if x is L then y is up
  rule 2: if x is L then busy
  rule 3: if busy and not z is H then h is up
  rule 4: if n >= 3 then many
}
"""


@pytest.fixture(scope="module")
def arm_digging():
    return digfuzz.compile(digfuzz.load(rulesets.path("arm_digging")))


@pytest.fixture(scope="module")
def counting():
    return digfuzz.compile(digfuzz.parse(TEXT))


def sequence(n_inputs, rows, ticks, seed):
    """Inputs mostly inside [0, 1] with excursions (clamped), NaN and inf rows (faulted)."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-0.2, 1.2, (ticks, rows, n_inputs))
    x[:, :, 0] = 0.5 + 0.5 * np.sin(np.arange(ticks) / 3.0)[:, None]  # crosses 0.5 often
    x[5::11, 0, -1] = np.nan
    x[7::13, -1, 0] = np.inf
    x[9::17, :, 0] = -np.inf
    return x


def assert_same(kernel, tick, ks, kstate, readout, y, trace):
    cols = tick.columns
    values = np.stack([np.asarray(v) for v in kernel.named(y).values()], axis=1)
    assert np.array_equal(readout[:, cols["outputs"]], values)
    assert np.array_equal(readout[:, cols["facts"]], np.asarray(trace.facts))
    assert np.array_equal(readout[:, cols["events"]] != 0, np.asarray(trace.events))
    assert np.array_equal(tick.ints(readout, "counters"), np.asarray(trace.counters))
    assert np.array_equal(tick.ints(readout, "status"), np.asarray(trace.status))
    if tick.rules:
        assert np.array_equal(readout[:, cols["rules"]], np.asarray(trace.rules))
    else:
        assert "rules" not in cols
    state = tick.unpack_state(kstate)
    assert isinstance(state, State)
    for key, value in zip(ks._fields, ks):
        assert np.array_equal(getattr(state, key), np.asarray(value)), key
        assert getattr(state, key).dtype == np.asarray(value).dtype, key


@pytest.mark.parametrize("rows", [1, 5])
@pytest.mark.parametrize("rules", [True, False])
@pytest.mark.parametrize("name", ["arm_digging", "counting"])
def test_tick_gives_the_bits_of_step_traced(name, rules, rows, request):
    kernel = request.getfixturevalue(name)
    tick = kernel.tick(rows, rules)
    xs = sequence(len(kernel.input_names), rows, 150, seed=rows).astype(np.float32)
    ks, kstate = kernel.init_state(rows), tick.init_state()
    counted, faults = 0, 0
    faulted = kernel_core.NO_RULE_FIRED | kernel_core.SENSOR_FAULT
    for x in xs:
        ks, y, trace = kernel.step_traced(ks, x)
        kstate, readout = tick(kstate, x)
        assert readout.shape == (rows, tick.width) and readout.dtype == np.float32
        assert_same(kernel, tick, ks, kstate, readout, y, trace)
        counted = max(counted, int(np.asarray(ks.counts).max(initial=0)))
        faults += int(np.sum(tick.ints(readout, "status") == faulted))
    assert faults > 0
    if name == "counting":
        assert counted >= 3  # the counter's bits went through the packed state many times


def test_the_state_round_trips_through_the_packing(counting):
    tick = counting.tick(3)
    state = State(counts=np.array([[0], [7], [2**31 - 1]], np.int32),
                  prev=np.array([[0.0], [0.7], [-0.0]], np.float32),
                  since=np.array([[kernel_core.SINCE_NONE], [0], [5]], np.int32),
                  hold=np.array([[0.5, 0.1], [np.nan, 1e-40], [0.0, 1.0]], np.float32))
    back = tick.unpack_state(tick.pack_state(state))
    for key, value in zip(state._fields, state):
        assert getattr(back, key).dtype == value.dtype
        assert np.array_equal(getattr(back, key).view(np.uint32), value.view(np.uint32)), key
    fresh = tick.unpack_state(tick.init_state())
    for key, value in zip(State._fields, counting.init_state(3)):
        assert np.array_equal(getattr(fresh, key), np.asarray(value)), key


def test_the_same_tick_is_returned_and_the_layout_covers_the_readout(arm_digging):
    tick = arm_digging.tick(2)
    assert arm_digging.tick(2) is tick and arm_digging.tick(2, rules=False) is not tick
    ir = arm_digging.ir
    widths = {"outputs": len(ir.output_names), "facts": len(ir.fact_names),
              "events": len(ir.event_names), "counters": len(ir.counter_names),
              "status": len(ir.output_names), "rules": ir.n_rules}
    assert {k: s.stop - s.start for k, s in tick.columns.items()} == widths
    assert sum(widths.values()) == tick.width


def test_float64_inputs_are_cast_like_step_casts_them(arm_digging):
    tick = arm_digging.tick(1).warm()
    x = sequence(9, 1, 1, seed=7)[0]  # float64
    _, y, _ = arm_digging.step_traced(arm_digging.init_state(1), x)
    out = arm_digging.named(y)
    _, readout = tick(tick.init_state(), x)
    assert np.array_equal(readout[:, tick.columns["outputs"]],
                          np.stack([np.asarray(out[n]) for n in arm_digging.output_names], 1))


def test_tick_checks_its_input_shape(arm_digging):
    tick = arm_digging.tick(2)
    state = tick.init_state()
    with pytest.raises(KernelInputError) as info:
        tick(state, np.zeros((3, 9), np.float32))
    assert info.value.first.code == "tick-batch" and "tick(2)" in str(info.value)
    with pytest.raises(KernelInputError) as info:
        tick(state, np.zeros((2, 4), np.float32))
    assert info.value.first.code == "bad-input-shape" and "p2, p3" in str(info.value)
    with pytest.raises(KernelInputError):
        arm_digging.tick(-1)
