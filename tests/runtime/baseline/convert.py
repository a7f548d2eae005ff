"""The baseline's configurations from today's: same field values, the baseline's classes."""

from __future__ import annotations

import dataclasses

from . import digging as b_dig
from . import loop as b_loop
from . import workcycle as b_wc


def _fields(obj, cls) -> dict:
    names = {f.name for f in dataclasses.fields(cls)}
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj) if f.name in names}


def dig_config(cfg) -> b_dig.DiggingConfig:
    return b_dig.DiggingConfig(**_fields(cfg, b_dig.DiggingConfig))


def cycle_config(cfg) -> b_wc.CycleConfig:
    kw = _fields(cfg, b_wc.CycleConfig)
    kw["dig"] = dig_config(cfg.dig) if cfg.dig is not None else None
    return b_wc.CycleConfig(**kw)


def controller(ctl) -> b_wc.WorkCycleController:
    """The baseline WorkCycleController for today's (same plans, kernel and settings)."""
    return b_wc.WorkCycleController(cycle_config(ctl.cfg))


def loop_config(cfg) -> b_loop.LoopConfig:
    return b_loop.LoopConfig(**_fields(cfg, b_loop.LoopConfig))
