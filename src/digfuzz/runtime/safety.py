"""The safety layer: independent of the rules, between every controller and the machine.

Per tick and per row (batched over a leading axis):
- a non-finite or stale sensor reading -> hold, flagged in the same tick;
- a non-finite command channel -> hold that channel (never a NaN command);
- command saturation and rate limits on every channel;
- all-stop (latched) during transport when the sonar reads below a hard minimum, or is
  invalid (no finite reading) for ``sonar_invalid_ticks`` ticks in a row;
- every fault is returned as a record (row, time, kind, detail) for the log;
- rows the watchdogs (watchdogs.py) have backed off and halted are latched like an all-stop;
  their trips, and a row that ran out the episode's time limit, are kinds of this one
  taxonomy (``FAULT_NAMES``), recorded with ``fault_record``.

"Hold" depends on the channel: a position target holds its last safe value, a torque or
velocity channel goes to zero (``zero_hold``). An all-stop is a hold that never releases.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

# fault bits (per row)
SENSOR_NONFINITE = 1
SENSOR_STALE = 2
SONAR_TOO_CLOSE = 4
SONAR_INVALID = 8
COMMAND_NONFINITE = 16
RATE_LIMITED = 32
SATURATED = 64
# watchdog trips (watchdogs.py): latched, the row backs off, then halts
RELIEF_HELD = 128
TRANSPORT_LOAD = 256
NO_PROGRESS = 512
TIME_LIMIT = 1024  # the episode's time limit reached with the row still working (loop.py)
TOO_SLOW = 2048  # a watchdog trip: at its pace the tip would not reach its target in time
FAULT_NAMES = {
    SENSOR_NONFINITE: "sensor_nonfinite", SENSOR_STALE: "sensor_stale",
    SONAR_TOO_CLOSE: "sonar_too_close", SONAR_INVALID: "sonar_invalid",
    COMMAND_NONFINITE: "command_nonfinite", RATE_LIMITED: "rate_limited",
    SATURATED: "saturated", RELIEF_HELD: "relief_too_long",
    TRANSPORT_LOAD: "transport_overload", NO_PROGRESS: "no_progress", TIME_LIMIT: "time_limit",
    TOO_SLOW: "too_slow",
}
ALL_STOP = "all_stop"  # the record of a row's latched stop, whatever latched it
HOLD_BITS = SENSOR_NONFINITE | SENSOR_STALE  # released when the sensors are good again
STOP_BITS = SONAR_TOO_CLOSE | SONAR_INVALID  # latched
LOGGED_BITS = HOLD_BITS | STOP_BITS | COMMAND_NONFINITE  # limits are routine, not faults
# recorded by the watchdogs, with a cause
WATCHDOG_BITS = RELIEF_HELD | TRANSPORT_LOAD | NO_PROGRESS | TOO_SLOW


# s: a sample older than one control period and a half (at 100 Hz) is stale
MAX_AGE = 0.015
# ticks in a row without a finite sonar reading during transport before the all-stop: 0.1 s,
# two samples of the 20 Hz sonar
SONAR_INVALID_TICKS = 10


@dataclass(frozen=True)
class SafetyConfig:
    lo: tuple[float, ...]  # per command channel
    hi: tuple[float, ...]
    max_step: tuple[float, ...]  # largest change per tick, per channel
    zero_hold: tuple[bool, ...] = ()  # channels whose hold value is 0 (torques); default none
    max_age: float = MAX_AGE  # s
    sonar_min: float = 0.06  # m, hard minimum distance during transport
    sonar_invalid_ticks: int = SONAR_INVALID_TICKS

    def arrays(self):
        """(lo, hi, max_step, zero_hold) as arrays, built once (the config is frozen; the
        arrays are read-only)."""
        return self._arrays

    @functools.cached_property
    def _arrays(self):
        n = len(self.lo)
        zero = np.array(self.zero_hold or (False,) * n, dtype=bool)
        out = (np.array(self.lo, float), np.array(self.hi, float),
               np.array(self.max_step, float), zero)
        for a in out:
            a.setflags(write=False)
        return out


@dataclass(frozen=True)
class SafetyState:
    last: np.ndarray  # (N, C) last safe command
    stopped: np.ndarray  # (N,) latched all-stop
    sonar_bad: np.ndarray  # (N,) consecutive ticks without a finite sonar reading
    active: np.ndarray  # (N,) fault bits raised last tick (to log onsets only)
    watch: Any = None  # the watchdogs' state (watchdogs.WatchdogState), None without them


def init_safety(initial_command, watch=None) -> SafetyState:
    last = np.atleast_2d(np.asarray(initial_command, dtype=float))
    n = last.shape[0]
    return SafetyState(last=last.copy(), stopped=np.zeros(n, bool),
                       sonar_bad=np.zeros(n, int), active=np.zeros(n, int), watch=watch)


def sensor_faults(sensors, stamp, now, cfg: SafetyConfig):
    """(N,) bits: any non-finite sensor in the row; its sample time older than max_age."""
    sensors = np.asarray(sensors, dtype=float)
    bits = np.where(np.logical_and.reduce(np.isfinite(sensors.reshape(len(sensors), -1)), axis=1),
                    0, SENSOR_NONFINITE)
    stamp = np.asarray(stamp, dtype=float)
    stale = ~np.isfinite(stamp) | (now - stamp > cfg.max_age)
    return bits | np.where(stale, SENSOR_STALE, 0)


def sonar_faults(sonar, in_transport, sonar_bad, cfg: SafetyConfig):
    """(bits, new invalid-tick count). No echo is a *valid* reading (+inf or max range);
    NaN means the sensor itself failed. Only counts during transport."""
    sonar = np.asarray(sonar, dtype=float)
    invalid = np.isnan(sonar)
    bad = np.where(in_transport & invalid, sonar_bad + 1, 0)
    close = in_transport & ~invalid & (sonar < cfg.sonar_min)
    bits = np.where(close, SONAR_TOO_CLOSE, 0) | np.where(
        bad >= cfg.sonar_invalid_ticks, SONAR_INVALID, 0)
    return bits, bad


def limit_command(command, last, cfg: SafetyConfig):
    """Hold non-finite channels, then rate-limit and saturate. Returns (cmd, bits)."""
    lo, hi, step, zero = cfg.arrays()
    finite = np.isfinite(command)
    if np.count_nonzero(finite) == finite.size:
        cmd, bits = command, np.zeros(len(command), int)
    else:
        cmd = np.where(finite, command, np.where(zero, 0.0, last))
        bits = np.where(np.logical_and.reduce(finite, axis=1), 0, COMMAND_NONFINITE)
    limited = np.clip(cmd, last - step, last + step)
    bits |= np.where(np.logical_or.reduce(limited != cmd, axis=1), RATE_LIMITED, 0)
    clipped = np.clip(limited, lo, hi)
    bits |= np.where(np.logical_or.reduce(clipped != limited, axis=1), SATURATED, 0)
    return clipped, bits


def safety_step(state: SafetyState, command, *, sensors, stamp, sonar, in_transport, now,
                cfg: SafetyConfig, halt=None):
    """Returns (state, safe command (N, C), bits (N,), fault records).

    A held row keeps its last safe command on position channels and 0 on zero_hold
    channels; the hold takes effect in the tick the fault is seen. ``halt`` (N,): rows to
    stop for good (the watchdogs', once backed off), latched with the all-stops."""
    command = np.atleast_2d(np.asarray(command, dtype=float))
    in_transport = np.asarray(in_transport, dtype=bool)
    bits = sensor_faults(sensors, stamp, now, cfg)
    s_bits, sonar_bad = sonar_faults(sonar, in_transport, state.sonar_bad, cfg)
    bits |= s_bits
    stopped = state.stopped | ((bits & STOP_BITS) != 0)
    if halt is not None:
        stopped = stopped | halt
    cmd, c_bits = limit_command(command, state.last, cfg)
    bits |= c_bits
    zero = cfg.arrays()[3]
    hold = stopped | ((bits & HOLD_BITS) != 0)
    if np.count_nonzero(hold):
        safe = np.where(hold[:, None], np.where(zero, 0.0, state.last), cmd)
    else:
        safe = cmd
    safe = np.where(np.isfinite(safe), safe, 0.0)  # belt and braces: never a NaN out
    records = fault_records(bits, state.active, now, stopped & ~state.stopped)
    new = SafetyState(last=safe, stopped=stopped, sonar_bad=sonar_bad, active=bits & LOGGED_BITS,
                      watch=state.watch)
    return new, safe, bits, records


def fault_records(bits, previous, now, newly_stopped):
    """One record per fault onset (a bit set now that was clear last tick), plus the stop."""
    out = []
    onset = (bits & LOGGED_BITS) & ~previous
    if not (np.count_nonzero(onset) or np.count_nonzero(newly_stopped)):
        return out
    for row in np.flatnonzero(onset):
        for bit in FAULT_NAMES:
            if onset[row] & bit:
                out.append(fault_record(row, now, bit))
    for row in np.flatnonzero(newly_stopped):
        out.append({"row": int(row), "t": float(now), "kind": ALL_STOP})
    return out


def fault_record(row, now, bit: int, detail: str | None = None) -> dict:
    """The log's record of one fault: row, time, kind (FAULT_NAMES), and its cause if given."""
    out = {"row": int(row), "t": float(now), "kind": FAULT_NAMES[bit]}
    if detail is not None:
        out["detail"] = detail
    return out


def describe(bits: int) -> list[str]:
    return [name for bit, name in FAULT_NAMES.items() if bits & bit]
