"""KernelLike values from compiled artifacts, without the compiler: a standalone module
written by ``digfuzz compile -o kernel.py`` needs only numpy and jax, and brings its own
signature (``SIGNATURE_JSON``), so the runtime can drive a machine with it in a process
that never imports the language or the compiler.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

from ..contract import Signature


@dataclass(frozen=True, eq=False)
class ModuleKernel:
    """A standalone module as a KernelLike: its signature, init_state and step."""

    module: ModuleType
    signature: Signature

    def init_state(self, batch: int) -> Any:
        return self.module.init_state(batch)

    def step(self, state, x):
        return self.module.step(state, x)


def load_module(path) -> ModuleKernel:
    """Import a module written by ``digfuzz compile`` (it executes that file: load only
    modules you compiled yourself) and wrap it; ValueError if it carries no signature."""
    path = Path(path)
    spec = importlib.util.spec_from_file_location(f"digfuzz_kernel_{path.stem}", path)
    if spec is None or spec.loader is None:
        raise ValueError(f"{path}: not a Python module")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    text = getattr(module, "SIGNATURE_JSON", None)
    if text is None:
        raise ValueError(f"{path}: no SIGNATURE_JSON; recompile it with this digfuzz")
    return ModuleKernel(module, Signature.from_json(text))
