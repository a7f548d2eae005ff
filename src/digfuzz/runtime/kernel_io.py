"""Between sensors and a compiled kernel: which signal feeds which rule input, how it is
scaled into the universe, and how outputs come back in physical units.

The ruleset declares the scalings (``input p3 in [0, 1] from [0, 24.5e6] Pa``); the runtime
receives them as plain numbers (``IoSpec``), never as AST objects, so this module imports
nothing of the language. A ruleset's scales are written for one machine (the reference, the
lab rig); on another, the signals are brought into its units before the scales apply
(``KernelIo.build(signal_gain=...)``: the head pressures and their changes times the relief
ratio, docs/sim-api.md "Machines"), so one ruleset text serves every machine. ``signal_value`` knows the paper's signal names (and ASCII
spellings of them).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .controller import Obs


@dataclass(frozen=True)
class VarSpec:
    """One kernel variable: its universe and, if declared, the physical range mapped onto it."""

    name: str
    lo: float
    hi: float
    s0: float | None = None
    s1: float | None = None
    unit: str | None = None  # the unit of s0..s1; sensors deliver SI, see UNIT_SI

    def to_universe(self, x):
        """A physical value in SI units onto the universe (clamping is the kernel's job)."""
        x = np.asarray(x, dtype=float) / unit_factor(self.unit)
        if self.s0 is None or self.s1 is None:
            return x
        return self.lo + (x - self.s0) * (self.hi - self.lo) / (self.s1 - self.s0)

    def to_physical(self, u, gain: float = 1.0):
        """An output back in physical units: its own scale if declared, else universe x gain."""
        u = np.asarray(u, dtype=float)
        if self.s0 is None or self.s1 is None:
            return u * gain
        phys = self.s0 + (u - self.lo) * (self.s1 - self.s0) / (self.hi - self.lo)
        return phys * unit_factor(self.unit)


# SI value of one declared unit; sensors report SI (Pa, rad, m, s)
UNIT_SI = {None: 1.0, "": 1.0, "Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "bar": 1e5, "rad": 1.0,
           "deg": np.pi / 180.0, "m": 1.0, "mm": 1e-3, "cm": 1e-2, "s": 1.0, "m/s": 1.0,
           "rad/s": 1.0, "N": 1.0, "kN": 1e3}


def unit_factor(unit: str | None) -> float:
    try:
        return UNIT_SI[unit]
    except KeyError:
        raise ValueError(f"unknown unit {unit!r}; known: {sorted(k for k in UNIT_SI if k)}") from None


@dataclass(frozen=True)
class IoSpec:
    inputs: tuple[VarSpec, ...]
    outputs: tuple[VarSpec, ...]

    def output(self, name: str) -> VarSpec | None:
        return next((v for v in self.outputs if v.name == name), None)


def io_from_ir(ir) -> IoSpec:
    """Read the declared universes, scales and units off a compiled kernel's IR
    (``input_names``, ``params['in_lo'/'in_hi'/'out_lo'/'out_hi']``, ``input_scale`` rows
    (s0, s1) with NaN for none, ``input_units``; the same for outputs)."""
    def side(names, lo, hi, scale, units):
        out = []
        for i, name in enumerate(names):
            s = np.asarray(scale[i], float) if len(scale) > i else np.array([np.nan, np.nan])
            unit = units[i] if len(units) > i else None
            if np.all(np.isfinite(s)):
                out.append(VarSpec(name, float(lo[i]), float(hi[i]), float(s[0]), float(s[1]), unit))
            else:
                out.append(VarSpec(name, float(lo[i]), float(hi[i]), unit=unit))
        return tuple(out)

    p = ir.params
    return IoSpec(side(ir.input_names, p["in_lo"], p["in_hi"], ir.input_scale, ir.input_units),
                  side(ir.output_names, p["out_lo"], p["out_hi"], ir.output_scale, ir.output_units))


def io_from_ruleset(ruleset) -> IoSpec:
    """The same from a RuleSet value (used by callers that may import the language)."""
    return IoSpec(tuple(_var(v) for v in ruleset.inputs), tuple(_var(v) for v in ruleset.outputs))


def _var(v) -> VarSpec:
    uni = getattr(v, "universe", None)
    lo, hi = (uni.lo, uni.hi) if uni is not None and hasattr(uni, "lo") else (
        tuple(uni) if uni is not None else (v.lo, v.hi))
    scale = getattr(v, "scale", None)
    unit = getattr(v, "unit", None)
    if scale is None:
        return VarSpec(v.name, float(lo), float(hi), unit=unit)
    s0, s1 = (scale.lo, scale.hi) if hasattr(scale, "lo") else tuple(scale)
    return VarSpec(v.name, float(lo), float(hi), float(s0), float(s1), unit)


# --- the paper's signals ------------------------------------------------------------------

def _canonical(name: str) -> str:
    """'Δp3', 'dp3', 'delta_p3' -> 'dp3'; 'θ3', 'theta3', 'th3' -> 'th3'; 'p3' -> 'p3'."""
    n = name.replace("Δ", "d").lower().replace("δ", "d").replace("_", "")
    for prefix in ("delta", "d"):
        if n.startswith(prefix) and n[len(prefix):].startswith("p"):
            return "dp" + n[len(prefix) + 1:]
    for prefix in ("θ", "theta", "th"):
        if n.startswith(prefix):
            return "th" + n[len(prefix):]
    return n


CYLINDER = {"2": 0, "3": 1, "4": 2}  # boom, arm, bucket
JOINT = {"1": 0, "2": 1, "3": 2, "4": 3}


def signal_value(name: str, obs: Obs, dp: np.ndarray):
    """(N,) sensor value in physical units for a rule input name. ``dp`` is (N, 3), the
    per-sample change of the head pressures."""
    c = _canonical(name)
    if c.startswith("dp") and c[2:] in CYLINDER:
        return dp[:, CYLINDER[c[2:]]]
    if c.startswith("p") and c[1:] in CYLINDER:
        return obs.p_head[:, CYLINDER[c[1:]]]
    if c.startswith("th") and c[2:] in JOINT:
        return obs.theta[:, JOINT[c[2:]]]
    if c == "fill":
        return obs.fill
    raise KeyError(f"no sensor signal for rule input {name!r}")


def kernel_inputs(io: IoSpec, obs: Obs, dp: np.ndarray) -> dict[str, np.ndarray]:
    """name -> (N,) universe values, ready for ``kernel.step``."""
    return {v.name: v.to_universe(signal_value(v.name, obs, dp)) for v in io.inputs}


def effect_of(name: str) -> str | None:
    """Which tip effect an output drives: 'dx', 'dz', 'dvx', 'dvz' (None: not a motion)."""
    n = name.replace("Δ", "d").lower().replace("δ", "d").replace("_", "").replace("delta", "d")
    return n if n in ("dx", "dz", "dvx", "dvz", "dv") else None


# --- the per-tick path: the scalings and effects above as arrays, built once -------------

# columns of the effects matrix a kernel call yields; "dv" is the speed increment the tick
# uses: the output driving "dvx" if there is one, else the one driving "dv" (else 0)
EFFECTS = ("dx", "dz", "dvx", "dvz", "dv")
SIGNAL_COLUMNS = 11
PRESSURE_COLUMNS = slice(0, 6)  # p_head (3) and dp (3) in the sensor block


def signal_gains(pressure: float = 1.0) -> np.ndarray:
    """(11,) factor per sensor-block column that brings a machine's signals into the units
    the ruleset's scales are written for: the pressures and their changes times ``pressure``;
    angles and the fill are the same numbers on every machine."""
    gains = np.ones(SIGNAL_COLUMNS)
    gains[PRESSURE_COLUMNS] = pressure
    return gains


def signal_column(name: str) -> int:
    """Where ``signal_value(name, ...)`` reads, as a column of the (N, 11) block
    [p_head (3), dp (3), theta (4), fill]; KeyError like signal_value for other names."""
    c = _canonical(name)
    if c.startswith("dp") and c[2:] in CYLINDER:
        return 3 + CYLINDER[c[2:]]
    if c.startswith("p") and c[1:] in CYLINDER:
        return CYLINDER[c[1:]]
    if c.startswith("th") and c[2:] in JOINT:
        return 6 + JOINT[c[2:]]
    if c == "fill":
        return 10
    raise KeyError(f"no sensor signal for rule input {name!r}")


class _Affine:
    """``VarSpec.to_universe`` / ``to_physical`` of several variables at once, with the same
    operations in the same order (so the same bits): ``lo + (x - s0) * w / d`` for the
    scaled columns, the plain value for the others."""

    def __init__(self, scaled, lo, s0, w, d):
        self.scaled = np.asarray(scaled, bool)
        self.all = bool(self.scaled.all()) and len(self.scaled) > 0
        self.any = bool(self.scaled.any())
        self.lo, self.s0, self.w, self.d = (np.asarray(v, float) for v in (lo, s0, w, d))

    def __call__(self, x):
        if not self.any:
            return x
        y = self.lo + (x - self.s0) * self.w / self.d
        return y if self.all else np.where(self.scaled, y, x)


@dataclass(frozen=True, eq=False)
class KernelIo:
    """How the digging tick talks to its kernel, built once per configuration: the input
    scalings as one gather and one affine map, the effects as one (N, 5) matrix (columns
    ``EFFECTS``), the "tries" counter and the "return_to_start" event by column.

    A compiled Kernel (one with ``tick``) is called through ``Kernel.tick``: one packed
    call and one readout per tick, the state a device array. Any other kernel (a stand-in
    with ``init_state`` and ``step(state, x_dict)``) is called with a dict as before."""

    kernel: Any
    fast: bool
    rules: bool
    src: np.ndarray  # (n_in,) sensor-block column of each input
    unit: np.ndarray  # (n_in,) SI value of each input's unit
    # (n_in,) factor into the ruleset's machine units per input; None where every one is 1
    gain: np.ndarray | None
    to_universe: _Affine
    names: tuple[str, ...]  # input names, kernel order
    # fast path only: the effect outputs' columns, their EFFECTS slots, gains and scales
    eff_cols: np.ndarray | None = None
    eff_slots: np.ndarray | None = None
    eff_gain: np.ndarray | None = None
    eff_unit: np.ndarray | None = None
    to_physical: _Affine | None = None
    output_names: tuple[str, ...] = ()
    tries_col: int | None = None
    give_up_col: int | None = None
    # the generic path reads these per tick, as before
    io: IoSpec | None = None
    gains: dict | None = None
    counter: str = "tries"
    event: str = "return_to_start"

    @classmethod
    def build(cls, kernel, io: IoSpec, gains: dict, *, fast: bool = True, rules: bool = True,
              counter: str = "tries", event: str = "return_to_start",
              signal_gain: np.ndarray | None = None) -> KernelIo:
        """``signal_gain``: (11,) per sensor-block column (``signal_gains``), None = all 1."""
        names = tuple(getattr(kernel, "input_names", None) or (v.name for v in io.inputs))
        specs = {v.name: v for v in io.inputs}
        inputs = [specs[n] for n in names] if set(names) <= set(specs) else list(io.inputs)
        names = tuple(v.name for v in inputs)
        scaled = [v.s0 is not None and v.s1 is not None for v in inputs]
        src = np.array([signal_column(v.name) for v in inputs], dtype=np.intp)
        gain = None if signal_gain is None else np.asarray(signal_gain, float)[src]
        common = {
            "kernel": kernel, "rules": rules, "names": names, "src": src,
            "gain": None if gain is None or np.all(gain == 1.0) else gain,
            "unit": np.array([unit_factor(v.unit) for v in inputs], float),
            "to_universe": _Affine(scaled, [v.lo for v in inputs],
                                   [v.s0 if s else 0.0 for v, s in zip(inputs, scaled)],
                                   [v.hi - v.lo for v in inputs],
                                   [v.s1 - v.s0 if s else 1.0 for v, s in zip(inputs, scaled)]),
            "io": io, "gains": dict(gains), "counter": counter, "event": event}
        if not (fast and callable(getattr(kernel, "tick", None))
                and tuple(kernel.input_names) == names):
            return cls(fast=False, **common)
        out_names = tuple(kernel.output_names)
        column: dict[str, int] = {}  # effect -> output column; a later output wins, as before
        for o, name in enumerate(out_names):
            eff = effect_of(name)
            if eff is not None and io.output(name) is not None:
                column[eff] = o
        # (EFFECTS column, output column, effect of that output)
        slots = [(k, column[e], e) for k, e in enumerate(EFFECTS[:4]) if e in column]
        dv = "dvx" if "dvx" in column else "dv" if "dv" in column else None
        if dv is not None:
            slots.append((4, column[dv], dv))
        outs = [io.output(out_names[o]) for _, o, _ in slots]
        scaled = [v.s0 is not None and v.s1 is not None for v in outs]
        ir = getattr(kernel, "ir", None)
        counters = list(getattr(ir, "counter_names", ()))
        events = list(getattr(ir, "event_names", ()))
        return cls(
            fast=True, output_names=out_names,
            eff_cols=np.array([o for _, o, _ in slots], dtype=np.intp),
            eff_slots=np.array([k for k, _, _ in slots], dtype=np.intp),
            eff_gain=np.array([gains.get(e, 1.0) for _, _, e in slots], float),
            eff_unit=np.array([unit_factor(v.unit) if sc else 1.0 for v, sc in zip(outs, scaled)],
                              float),
            # to_physical: s0 + (u - lo) * (s1 - s0) / (hi - lo), then times the unit
            to_physical=_Affine(scaled, [v.s0 if sc else 0.0 for v, sc in zip(outs, scaled)],
                                [v.lo if sc else 0.0 for v, sc in zip(outs, scaled)],
                                [v.s1 - v.s0 if sc else 1.0 for v, sc in zip(outs, scaled)],
                                [v.hi - v.lo if sc else 1.0 for v, sc in zip(outs, scaled)]),
            tries_col=counters.index(counter) if counter in counters else None,
            give_up_col=events.index(event) if event in events else None, **common)

    def _physical(self, u):
        """``VarSpec.to_physical`` of the effect outputs (N, k): scaled ones through their
        scale and unit, the others times their gain."""
        tp = self.to_physical
        if not tp.any:
            return u * self.eff_gain
        y = (tp.lo + (u - tp.s0) * tp.w / tp.d) * self.eff_unit
        return y if tp.all else np.where(tp.scaled, y, u * self.eff_gain)

    def init_state(self, n: int):
        return self.kernel.tick(n, self.rules).init_state() if self.fast else \
            self.kernel.init_state(n)

    def inputs(self, obs: Obs, dp: np.ndarray) -> np.ndarray:
        """(N, n_inputs) universe values in kernel order (``kernel_inputs`` as a matrix)."""
        block = np.concatenate((obs.p_head, dp, obs.theta, obs.fill[:, None]), axis=1)
        x = block[:, self.src]
        if self.gain is not None:
            x = x * self.gain
        return self.to_universe(x / self.unit)

    def run(self, kstate, obs: Obs, dp: np.ndarray):
        """One kernel call: (state, effects (N, 5), tries or None, give_up or None, trace)
        with trace = (rules, facts, events, outputs dict) as the kernel gives them."""
        x = self.inputs(obs, dp)
        if not self.fast:
            return self._run_generic(kstate, x)
        tick = self.kernel.tick(len(x), self.rules)
        kstate, r = tick(kstate, x)  # cast to the kernel's dtype there, as step would
        cols = tick.columns
        eff = np.zeros((len(x), len(EFFECTS)))
        eff[:, self.eff_slots] = self._physical(r[:, self.eff_cols])
        tries = None if self.tries_col is None else \
            tick.ints(r, "counters")[:, self.tries_col].astype(int)
        events = r[:, cols["events"]] != 0
        give_up = None if self.give_up_col is None else events[:, self.give_up_col]
        outputs = {name: r[:, o] for o, name in enumerate(self.output_names)}
        rules = r[:, cols["rules"]] if self.rules else None
        return kstate, eff, tries, give_up, (rules, r[:, cols["facts"]], events, outputs)

    def _run_generic(self, kstate, x):
        kernel = self.kernel
        kstate, outputs, ktrace = kernel.step(kstate, {n: x[:, j] for j, n in enumerate(self.names)})
        eff = np.zeros((len(x), len(EFFECTS)))
        got = {}
        for name, value in outputs.items():
            e, spec = effect_of(name), self.io.output(name)
            if e is not None and spec is not None:
                got[e] = spec.to_physical(np.asarray(value, float), self.gains.get(e, 1.0))
        for k, e in enumerate(EFFECTS[:4]):
            if e in got:
                eff[:, k] = got[e]
        dv = got.get("dvx", got.get("dv"))
        if dv is not None:
            eff[:, 4] = dv
        tries = _counter(ktrace, kernel, self.counter)
        give_up = _event(ktrace, kernel, self.event)
        trace = (ktrace.get("rules"), ktrace.get("facts"), ktrace.get("events"), outputs)
        return kstate, eff, None if tries is None else np.asarray(tries, int), give_up, trace


def _names(kernel, attr: str) -> list[str]:
    """Event/counter/fact names: on the kernel itself or on its IR."""
    names = getattr(kernel, attr, None)
    if names is None:
        names = getattr(getattr(kernel, "ir", None), attr, ())
    return list(names)


def _counter(trace, kernel, name="tries"):
    counters = trace.get("counters")
    if counters is None:
        return None
    if isinstance(counters, dict):
        return np.asarray(counters[name]) if name in counters else None
    names = _names(kernel, "counter_names")
    return np.asarray(counters)[:, names.index(name)] if name in names else None


def _event(trace, kernel, name):
    events = trace.get("events")
    names = _names(kernel, "event_names")
    if events is None or name not in names:
        return None
    return np.asarray(events)[:, names.index(name)].astype(bool)
