"""Between sensors and a compiled kernel, through the contract: each input reads the
machine profile's signal it is bound to (``sensor arm.p_head``), scaled into its universe;
each output drives the channel it is bound to (``drives tip.dz``); the give-up event, the
tries counter and the obstacle fact are found by the ruleset's ``role`` lines. The runtime
builds this from a kernel's Signature and a MachineProfile only (contract package), so it
imports nothing of the language or the compiler, and finds nothing by a ruleset's names.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..contract import GIVE_UP, OBSTACLE, TRIES, MachineProfile, Signature
from ..contract.units import si_factor
from .controller import Obs

# columns of the effects matrix a kernel call yields (a profile channel's ``effect``); 0
# where no output drives one
EFFECTS = ("dx", "dz", "dvx", "dvz", "dcurl")

# where a profile signal's ``source`` sits in the per-tick sensor block (first column,
# width): the observation fields, and the runtime's Δp of the head pressures
SOURCES = {"p_head": (0, 3), "p_rod": (3, 3), "dp_head": (6, 3), "theta": (9, 4),
           "fill": (13, 1), "sonar_range": (14, 1)}
BLOCK_COLUMNS = 15


class ContractError(ValueError):
    """A kernel that does not fit the machine: an unbound or unknown input, output or role.
    ``digfuzz check --machine`` reports the same as positioned diagnostics before a run."""


def sensor_block(obs: Obs, dp: np.ndarray) -> np.ndarray:
    """(N, BLOCK_COLUMNS): the signals of ``SOURCES`` side by side, in SI units."""
    return np.concatenate((obs.p_head, obs.p_rod, dp, obs.theta, obs.fill[:, None],
                           obs.sonar_range[:, None]), axis=1)


def signal_column(profile: MachineProfile, name: str) -> int:
    """The sensor-block column of the profile signal ``name``."""
    signal = profile.signal(name)
    if signal is None:
        raise ContractError(f"machine {profile.name} has no sensor signal {name!r}")
    first, width = SOURCES[signal.source]
    if not 0 <= signal.index < width:
        raise ContractError(f"profile {profile.name}: {name} index {signal.index} outside {signal.source}")
    return first + signal.index


def _role_column(sig: Signature, role: str, kind: str, names: tuple[str, ...]) -> int:
    binding = sig.role(role)
    if binding is None:
        raise ContractError(f"ruleset {sig.ruleset}: role {role} is not bound "
                            f"(add `role {role} = <{kind}>`)")
    if binding.target not in names:
        raise ContractError(f"ruleset {sig.ruleset}: role {role} names {binding.target!r}, "
                            f"which is not one of its {kind}s {list(names)}")
    return names.index(binding.target)


def check_fits(sig: Signature, profile: MachineProfile) -> None:
    """ContractError unless every input and output is bound to this profile and every
    role is bound to a part of the right kind (the check's verdict, as a guard)."""
    if sig.machine is not None and sig.machine != profile.name:
        raise ContractError(f"ruleset {sig.ruleset} is written for machine {sig.machine}, "
                            f"not {profile.name}")
    for port in sig.inputs:
        if port.binding is None:
            raise ContractError(f"ruleset {sig.ruleset}: input {port.name} reads no sensor "
                                "(add `sensor <signal>`; digfuzz check --machine lists them)")
        signal_column(profile, port.binding)
    for port in sig.outputs:
        if port.binding is None or profile.channel(port.binding) is None:
            raise ContractError(f"ruleset {sig.ruleset}: output {port.name} drives no channel "
                                f"of machine {profile.name} (binding {port.binding!r})")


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
    """How the digging tick talks to its kernel, built once from the kernel's Signature and
    the machine's profile: the input scalings as one gather and one affine map, the effects
    as one (N, 5) matrix (columns ``EFFECTS``), the roles by column.

    A compiled Kernel (one with ``tick``) is called through ``Kernel.tick``: one packed
    call and one readout per tick, the state a device array. Any other KernelLike (a
    standalone module, a loaded export, a stand-in) through ``step(state, x)``."""

    kernel: Any
    fast: bool
    rules: bool
    src: np.ndarray  # (n_in,) sensor-block column of each input
    unit: np.ndarray  # (n_in,) SI value of each input's unit
    to_universe: _Affine
    names: tuple[str, ...]  # input names, kernel order
    output_names: tuple[str, ...]
    eff_cols: np.ndarray  # output column of each bound effect
    eff_slots: np.ndarray  # its EFFECTS column
    eff_gain: np.ndarray  # channel gain (universe 1) for an output without a scale
    eff_unit: np.ndarray
    to_physical: _Affine
    tries_col: int
    give_up_col: int
    obstacle_col: int

    @classmethod
    def build(cls, kernel, profile: MachineProfile, *, fast: bool = True,
              rules: bool = True) -> KernelIo:
        sig: Signature = kernel.signature
        check_fits(sig, profile)
        inputs = sig.inputs
        scaled = [p.scale is not None for p in inputs]
        channels = {profile.channel(p.binding).effect: (o, p, profile.channel(p.binding))
                    for o, p in enumerate(sig.outputs)}
        slots = [(k, *channels[e]) for k, e in enumerate(EFFECTS) if e in channels]
        outs = [p for _, _, p, _ in slots]
        out_scaled = [p.scale is not None for p in outs]
        fast = bool(fast and callable(getattr(kernel, "tick", None)))
        return cls(
            kernel=kernel, fast=fast, rules=rules, names=sig.input_names,
            src=np.array([signal_column(profile, p.binding) for p in inputs], dtype=np.intp),
            unit=np.array([si_factor(p.unit) for p in inputs], float),
            to_universe=_Affine(scaled, [p.lo for p in inputs],
                                [p.scale[0] if s else 0.0 for p, s in zip(inputs, scaled)],
                                [p.hi - p.lo for p in inputs],
                                [p.scale[1] - p.scale[0] if s else 1.0 for p, s in zip(inputs, scaled)]),
            output_names=sig.output_names,
            eff_cols=np.array([o for _, o, _, _ in slots], dtype=np.intp),
            eff_slots=np.array([k for k, _, _, _ in slots], dtype=np.intp),
            eff_gain=np.array([c.gain for _, _, _, c in slots], float),
            eff_unit=np.array([si_factor(p.unit) if s else 1.0 for p, s in zip(outs, out_scaled)], float),
            # to_physical: s0 + (u - lo) * (s1 - s0) / (hi - lo), then times the unit
            to_physical=_Affine(out_scaled, [p.scale[0] if s else 0.0 for p, s in zip(outs, out_scaled)],
                                [p.lo if s else 0.0 for p, s in zip(outs, out_scaled)],
                                [p.scale[1] - p.scale[0] if s else 1.0 for p, s in zip(outs, out_scaled)],
                                [p.hi - p.lo if s else 1.0 for p, s in zip(outs, out_scaled)]),
            tries_col=_role_column(sig, TRIES, "counter", sig.counters),
            give_up_col=_role_column(sig, GIVE_UP, "event", sig.events),
            obstacle_col=_role_column(sig, OBSTACLE, "fact", sig.facts))

    def _physical(self, u):
        """The effect outputs (N, k) in SI: scaled ones through their scale and unit, the
        others times their channel's gain."""
        tp = self.to_physical
        if not tp.any:
            return u * self.eff_gain
        y = (tp.lo + (u - tp.s0) * tp.w / tp.d) * self.eff_unit
        return y if tp.all else np.where(tp.scaled, y, u * self.eff_gain)

    def init_state(self, n: int):
        return self.kernel.tick(n, self.rules).init_state() if self.fast else \
            self.kernel.init_state(n)

    def inputs(self, obs: Obs, dp: np.ndarray) -> np.ndarray:
        """(N, n_inputs) universe values in kernel order."""
        x = sensor_block(obs, dp)[:, self.src]
        return self.to_universe(x / self.unit)

    def run(self, kstate, obs: Obs, dp: np.ndarray):
        """One kernel call: (state, effects (N, 5), tries, give_up, trace) with trace =
        (rules, facts, events, outputs dict) as the kernel gives them."""
        x = self.inputs(obs, dp)
        if not self.fast:
            return self._run_generic(kstate, x)
        tick = self.kernel.tick(len(x), self.rules)
        kstate, r = tick(kstate, x)  # cast to the kernel's dtype there, as step would
        cols = tick.columns
        eff = np.zeros((len(x), len(EFFECTS)))
        eff[:, self.eff_slots] = self._physical(r[:, self.eff_cols])
        tries = tick.ints(r, "counters")[:, self.tries_col].astype(int)
        events = r[:, cols["events"]] != 0
        outputs = {name: r[:, o] for o, name in enumerate(self.output_names)}
        rules = r[:, cols["rules"]] if self.rules else None
        return kstate, eff, tries, events[:, self.give_up_col], (rules, r[:, cols["facts"]], events, outputs)

    def _run_generic(self, kstate, x):
        kstate, y, trace = self.kernel.step_traced(kstate, x)
        y = np.asarray(y)
        outputs = {name: y[:, o] for o, name in enumerate(self.output_names)}
        u = np.asarray(y[:, self.eff_cols], float)
        eff = np.zeros((len(x), len(EFFECTS)))
        eff[:, self.eff_slots] = self._physical(u)
        events = np.asarray(trace.events).astype(bool)
        tries = np.asarray(trace.counters)[:, self.tries_col].astype(int)
        rules = np.asarray(trace.rules) if self.rules else None
        return kstate, eff, tries, events[:, self.give_up_col], (
            rules, np.asarray(trace.facts), events, outputs)
