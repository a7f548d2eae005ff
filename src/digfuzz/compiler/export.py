"""jax.export artifacts, written: a serialized step with a JSON header that guards its use
(the format: contract.artifact; reading one back needs no compiler: runtime.kernels.load_export).

The exported function is `step(state, x) -> (state, y (N, n_outputs), trace)` on plain
tuples of State's and Trace's fields (contract.artifact), with a symbolic batch size and the
ruleset's numbers baked in.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from jax import export as jax_export

from ..contract.artifact import INT_STATE, MAGIC, STATE_KEYS, TRACE_KEYS, sha256_text, versions
from ..contract.kernel_state import State
from . import kernel_core
from .kernel import DTYPES, Kernel

__all__ = ["MAGIC", "STATE_KEYS", "export_kernel", "sha256_text", "versions", "write_export"]


def state_dtypes(dtype) -> dict:
    return {k: jnp.int32 if k in INT_STATE else dtype for k in STATE_KEYS}


def initial_rows(kernel: Kernel) -> dict:
    """One row of the kernel's initial state per key, for the header: the artifact cannot
    rebuild it (hold starts at each output's midpoint, which the header does not know)."""
    return {key: np.asarray(value)[0].tolist()
            for key, value in zip(STATE_KEYS, kernel.init_state(1))}


def export_kernel(kernel: Kernel, source_text: str | None = None):
    """(header dict, serialized bytes) of the kernel's step for any batch size."""
    dtype = DTYPES[kernel.dtype]
    dtypes = state_dtypes(dtype)
    n_c, n_o = len(kernel.static.counters), len(kernel.output_names)
    (n,) = jax_export.symbolic_shape("n")
    widths = {"counts": n_c, "prev": n_c, "since": n_c, "hold": n_o}
    state_spec = tuple(jax.ShapeDtypeStruct((n, widths[k]), dtypes[k]) for k in STATE_KEYS)
    x_spec = jax.ShapeDtypeStruct((n, len(kernel.input_names)), dtype)
    params = kernel.params
    core_step = kernel_core.make_step(kernel.static)  # unchunked: the batch is symbolic

    def step(state, x):
        state, y, trace = core_step(params, State(*state), x)
        return tuple(state), y, tuple(getattr(trace, k) for k in TRACE_KEYS)

    exported = jax_export.export(jax.jit(step))(state_spec, x_spec)
    ir = kernel.ir
    sha = sha256_text(source_text) if source_text is not None else None
    signature = kernel.signature if sha is None else replace(kernel.signature, source_sha256=sha)
    header = {
        **versions(), "dtype": kernel.dtype, "signature": json.loads(signature.to_json()),
        "source_sha256": sha,
        "ruleset": ir.name, "inputs": list(ir.input_names), "outputs": list(ir.output_names),
        "n_counters": n_c, "state": STATE_KEYS, "init_state": initial_rows(kernel),
    }
    return header, bytes(exported.serialize())


def write_export(kernel: Kernel, path, source_text: str | None = None) -> Path:
    header, payload = export_kernel(kernel, source_text)
    path = Path(path)
    line = json.dumps(header, ensure_ascii=True).encode("ascii") + b"\n"
    path.write_bytes(MAGIC + line + payload)
    return path
