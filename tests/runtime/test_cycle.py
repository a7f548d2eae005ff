"""The work-cycle state machine."""

from __future__ import annotations

import numpy as np
import pytest

from digfuzz.runtime import cycle as cy

HAPPY = [(cy.DIG, cy.DIG_DONE, cy.LIFT), (cy.LIFT, cy.LIFTED, cy.SWING),
         (cy.SWING, cy.AT_DUMP, cy.DUMP), (cy.DUMP, cy.DUMPED, cy.SWING_BACK),
         (cy.SWING_BACK, cy.HOME, cy.DONE)]


@pytest.mark.parametrize("src,event,dst", HAPPY)
def test_happy_path(src, event, dst):
    assert cy.next_phase(src, event) == dst


def test_full_cycle_in_order():
    phase = cy.DIG
    for event in (cy.DIG_DONE, cy.LIFTED, cy.AT_DUMP, cy.DUMPED, cy.HOME):
        phase = cy.next_phase(phase, event)
    assert phase == cy.DONE


def test_out_of_order_event_is_ignored():
    assert cy.next_phase(cy.DIG, cy.AT_DUMP) == cy.DIG
    assert cy.next_phase(cy.SWING, cy.DIG_DONE) == cy.SWING
    assert cy.next_phase(cy.DIG, None) == cy.DIG


@pytest.mark.parametrize("phase", [cy.DIG, cy.LIFT, cy.SWING, cy.DUMP, cy.SWING_BACK])
def test_fault_stops_every_working_phase(phase):
    assert cy.next_phase(phase, cy.FAULT) == cy.STOPPED


@pytest.mark.parametrize("phase", cy.TERMINAL)
def test_terminal_phases_stay(phase):
    for event in cy.EVENTS:
        assert cy.next_phase(phase, event) == phase


def test_unknown_event_is_an_error():
    with pytest.raises(ValueError):
        cy.next_phase(cy.DIG, "teleport")


def test_batched_advance_matches_scalar_and_fault_wins():
    phases = np.array([cy.DIG, cy.SWING, cy.DUMP, cy.DONE])
    events = {cy.DIG_DONE: np.array([True, True, False, False]),
              cy.AT_DUMP: np.array([False, True, True, False]),
              cy.FAULT: np.array([False, False, True, True])}
    out = cy.advance(phases, events)
    assert list(out) == [cy.LIFT, cy.DUMP, cy.STOPPED, cy.DONE]
    assert list(cy.in_transport(np.array([cy.SWING, cy.DIG, cy.SWING_BACK]))) == [True, False, True]
