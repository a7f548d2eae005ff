"""The work cycle as a small explicit state machine: dig -> lift -> swing -> dump ->
swing back -> done, with a safe stop reachable from every phase.

Phases are ints so that a batch of machines carries an int array; ``TRANSITIONS`` is the
whole machine, a plain table from (phase, event) to the next phase. An event that the
table does not list for a phase leaves the phase unchanged.
"""

from __future__ import annotations

import numpy as np

DIG, LIFT, SWING, DUMP, SWING_BACK, DONE, STOPPED = range(7)
PHASES = ("dig", "lift", "swing", "dump", "swing_back", "done", "stopped")

# events a controller reports to the cycle
DIG_DONE, LIFTED, AT_DUMP, DUMPED, HOME, FINISH, FAULT = (
    "dig_done", "lifted", "at_dump", "dumped", "home", "finish", "fault")
EVENTS = (DIG_DONE, LIFTED, AT_DUMP, DUMPED, HOME, FINISH, FAULT)

TRANSITIONS: dict[tuple[int, str], int] = {
    (DIG, DIG_DONE): LIFT,
    (LIFT, LIFTED): SWING,
    (SWING, AT_DUMP): DUMP,
    (DUMP, DUMPED): SWING_BACK,
    (SWING_BACK, HOME): DONE,
    (LIFT, FINISH): DONE,  # a dig-only cycle (no transport planned) ends after the lift
}
# a fault ends every phase but the terminal ones in a safe stop
TRANSITIONS.update({(p, FAULT): STOPPED for p in (DIG, LIFT, SWING, DUMP, SWING_BACK)})

TERMINAL = (DONE, STOPPED)
TRANSPORT_PHASES = (SWING, SWING_BACK)  # the sonar all-stop applies here


def next_phase(phase: int, event: str | None) -> int:
    """One machine, one event (None: no event)."""
    if event is None:
        return phase
    if event not in EVENTS:
        raise ValueError(f"unknown cycle event {event!r}")
    return TRANSITIONS.get((phase, event), phase)


def advance(phases: np.ndarray, events: dict[str, np.ndarray]) -> np.ndarray:
    """Batched: ``events`` maps event name -> (N,) bool. A fault wins over any other event;
    otherwise at most one table entry matches a phase, so the order does not matter."""
    phases = np.asarray(phases, dtype=int)
    out = phases.copy()
    for (src, event), dst in TRANSITIONS.items():
        if event == FAULT:
            continue
        fired = np.asarray(events.get(event, False), dtype=bool)
        out = np.where((phases == src) & fired, dst, out)
    fault = np.asarray(events.get(FAULT, False), dtype=bool)
    stoppable = ~np.isin(phases, TERMINAL)
    return np.where(fault & stoppable, STOPPED, out)


def in_transport(phases: np.ndarray) -> np.ndarray:
    return np.isin(np.asarray(phases), TRANSPORT_PHASES)


def names(phases) -> list[str]:
    return [PHASES[int(p)] for p in np.atleast_1d(phases)]
