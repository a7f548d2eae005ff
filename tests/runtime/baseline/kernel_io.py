"""Between sensors and a compiled kernel: which signal feeds which rule input, how it is
scaled into the universe, and how outputs come back in physical units.

The ruleset declares the scalings (``input p3 in [0, 1] from [0, 24.5e6] Pa``); the runtime
receives them as plain numbers (``IoSpec``), never as AST objects, so this module imports
nothing of the language. ``signal_value`` knows the paper's signal names (and ASCII
spellings of them).
"""

from __future__ import annotations

from dataclasses import dataclass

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
    (``input_names``, ``params.in_lo/in_hi/out_lo/out_hi``, ``input_scale`` rows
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
    return IoSpec(side(ir.input_names, p.in_lo, p.in_hi, ir.input_scale, ir.input_units),
                  side(ir.output_names, p.out_lo, p.out_hi, ir.output_scale, ir.output_units))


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
    """name -> (N,) universe values, ready for ``kernel.step_traced``."""
    return {v.name: v.to_universe(signal_value(v.name, obs, dp)) for v in io.inputs}


def effect_of(name: str) -> str | None:
    """Which tip effect an output drives: 'dx', 'dz', 'dvx', 'dvz' (None: not a motion)."""
    n = name.replace("Δ", "d").lower().replace("δ", "d").replace("_", "").replace("delta", "d")
    return n if n in ("dx", "dz", "dvx", "dvz", "dv") else None
