"""digfuzz.testing: property-based tests of a ruleset's semantics (`expect` lines).

    from digfuzz.testing import run_file, strategies
    result = run_file("arm_digging.properties.fz")   # both methods; result.passed
    strategies.inputs(ruleset), strategies.tick_sequences(ruleset)   # for your own tests

A property is checked two ways (docs/testing.md): `search` (hypothesis draws situations and
shrinks a failing one) and `sweep` (a dense grid through the compiled kernel's
`step`). `pytest_plugin` collects properties as pytest items.

Nothing is imported until used: the pytest plugin loads this package in every pytest run
of an environment where digfuzz is installed, before any conftest has configured jax.
"""

from __future__ import annotations

import importlib

_LAZY = {"strategies": ("strategies", None), "run_file": ("runner", "run_file"),
         "run_ruleset": ("runner", "run_ruleset"), "load_properties": ("runner", "load_properties")}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module, attr = _LAZY[name]
    found = importlib.import_module(f"{__name__}.{module}")
    return found if attr is None else getattr(found, attr)
