"""KernelLike values from compiled artifacts, without the compiler: a standalone module
written by ``digfuzz compile -o kernel.py`` needs only numpy and jax, an export artifact
(``--format export``) only jax; each brings its own signature, so the runtime can drive a
machine with it in a process that never imports the language or the compiler.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

from ..contract import Signature, State, Trace
from ..contract import artifact


@dataclass(frozen=True, eq=False)
class ModuleKernel:
    """A standalone module as a KernelLike: its signature, init_state, step, step_traced
    and named. The module carries its own copy of the State and Trace classes (it needs no
    digfuzz); these return the contract's, with the same fields."""

    module: ModuleType
    signature: Signature

    def init_state(self, batch: int) -> State:
        return State(*self.module.init_state(batch))

    def step(self, state: State, x) -> tuple[State, Any]:
        new, y = self.module.step(state, x)
        return State(*new), y

    def step_traced(self, state: State, x) -> tuple[State, Any, Trace]:
        new, y, trace = self.module.step_traced(state, x)
        return State(*new), y, Trace(*trace)

    def named(self, y) -> dict:
        return self.module.named(y)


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


@dataclass(frozen=True, eq=False)
class ExportKernel:
    """A loaded export artifact as a KernelLike: ``step(state, x) -> (state, y)`` and
    ``step_traced(state, x) -> (state, y, trace)`` with y (N, n_outputs), as a Kernel's
    (the trace has no sampled sets)."""

    header: dict
    exported: Any

    @property
    def signature(self) -> Signature:
        return Signature.from_json(self.header["signature"])

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(self.header["inputs"])

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(self.header["outputs"])

    def _dtypes(self) -> dict:
        import jax.numpy as jnp

        dtype = jnp.dtype(self.header["dtype"])
        return {k: jnp.int32 if k in artifact.INT_STATE else dtype for k in artifact.STATE_KEYS}

    def init_state(self, batch: int) -> State:
        """The compiled kernel's initial state, every row the one stored in the header."""
        import jax.numpy as jnp

        dtypes, rows = self._dtypes(), self.header["init_state"]
        return State(*(jnp.broadcast_to(jnp.asarray(rows[k], dtypes[k]), (batch, len(rows[k])))
                       for k in artifact.STATE_KEYS))

    def step_traced(self, state: State, x) -> tuple[State, Any, Trace]:
        import jax.numpy as jnp

        new, y, trace = self.exported.call(tuple(state), jnp.asarray(x, self.header["dtype"]))
        return State(*new), y, Trace(*trace)

    def step(self, state: State, x) -> tuple[State, Any]:
        return self.step_traced(state, x)[:2]

    def named(self, y) -> dict:
        return {name: y[:, o] for o, name in enumerate(self.output_names)}


def load_export(path, source=None, check_versions: bool = True) -> ExportKernel:
    """Load an export artifact; refuse it (CompileError, code export-mismatch) when its header
    does not match the source text given (text, or a Path), or this digfuzz and jax, or a
    float64 artifact without x64."""
    import jax
    from jax import export as jax_export

    header, payload = artifact.read(path, source, artifact.versions() if check_versions else None)
    if header.get("dtype") == "float64" and not jax.config.read("jax_enable_x64"):
        artifact.refuse(f"{path}: a float64 artifact needs JAX_ENABLE_X64=1")
    return ExportKernel(header, jax_export.deserialize(bytearray(payload)))
