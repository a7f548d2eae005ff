"""The baseline's configurations from today's: same field values, the baseline's classes."""

from __future__ import annotations

import dataclasses

from . import digging as b_dig
from . import kernel_io as b_kio
from . import loop as b_loop
from . import workcycle as b_wc


def _fields(obj, cls) -> dict:
    names = {f.name for f in dataclasses.fields(cls)}
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj) if f.name in names}


def _io(sig) -> b_kio.IoSpec:
    """The baseline's IoSpec of a Signature: the same universes, scales and units (the
    baseline finds signals and effects by these names)."""
    def var(p):
        if p.scale is None:
            return b_kio.VarSpec(p.name, p.lo, p.hi, unit=p.unit)
        return b_kio.VarSpec(p.name, p.lo, p.hi, p.scale[0], p.scale[1], p.unit)

    return b_kio.IoSpec(tuple(map(var, sig.inputs)), tuple(map(var, sig.outputs)))


def dig_config(cfg) -> b_dig.DiggingConfig:
    """The baseline's digging config; its io from the kernel's signature, its gains the
    profile's channel gains (the baseline's own defaults on the lab profile)."""
    gains = {c.effect: c.gain for c in cfg.profile.channels}
    gains["dv"] = gains["dvx"]
    return b_dig.DiggingConfig(io=_io(cfg.kernel.signature), gains=gains,
                               **_fields(cfg, b_dig.DiggingConfig))


def cycle_config(cfg) -> b_wc.CycleConfig:
    kw = _fields(cfg, b_wc.CycleConfig)
    kw["dig"] = dig_config(cfg.dig) if cfg.dig is not None else None
    return b_wc.CycleConfig(**kw)


def controller(ctl) -> b_wc.WorkCycleController:
    """The baseline WorkCycleController for today's (same plans, kernel and settings)."""
    return b_wc.WorkCycleController(cycle_config(ctl.cfg))


def loop_config(cfg) -> b_loop.LoopConfig:
    return b_loop.LoopConfig(**_fields(cfg, b_loop.LoopConfig))
