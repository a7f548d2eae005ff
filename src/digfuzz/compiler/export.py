"""jax.export artifacts: a serialized step with a JSON header that guards its use.

File layout: one line `DIGFUZZ-EXPORT 1`, one line of JSON header (source SHA-256,
digfuzz and jax versions, dtype, names, the kernel's Signature, the state's keys and initial
row), then the bytes of
`jax.export.Exported.serialize()`.
The exported function is `step(state, x) -> (state, outputs (N, n_outputs), trace)` with a
symbolic batch size and the ruleset's numbers baked in.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, replace
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from jax import export as jax_export

from ..contract.signature import Signature
from ..errors import CompileError, Diagnostic
from . import kernel_core
from .kernel import DTYPES, Kernel

MAGIC = b"DIGFUZZ-EXPORT 1\n"
# The state the exported step takes; an artifact with another layout is refused, not
# called with a state it cannot read ("since" came with counter gaps).
STATE_KEYS = ["counts", "prev", "since", "hold"]


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _versions() -> dict:
    from .. import __version__

    return {"digfuzz": __version__, "jax": jax.__version__}


def state_dtypes(dtype) -> dict:
    return {"counts": jnp.int32, "prev": dtype, "since": jnp.int32, "hold": dtype}


def initial_rows(kernel: Kernel) -> dict:
    """One row of the kernel's initial state per key, for the header: the artifact cannot
    rebuild it (hold starts at each output's midpoint, which the header does not know)."""
    return {key: np.asarray(value)[0].tolist() for key, value in kernel.init_state(1).items()}


def export_kernel(kernel: Kernel, source_text: str | None = None):
    """(header dict, serialized bytes) of the kernel's step for any batch size."""
    dtype = DTYPES[kernel.dtype]
    dtypes = state_dtypes(dtype)
    n_c, n_o = len(kernel.static["counters"]), len(kernel.output_names)
    (n,) = jax_export.symbolic_shape("n")
    widths = {"counts": n_c, "prev": n_c, "since": n_c, "hold": n_o}
    state_spec = {k: jax.ShapeDtypeStruct((n, widths[k]), dtypes[k]) for k in STATE_KEYS}
    x_spec = jax.ShapeDtypeStruct((n, len(kernel.input_names)), dtype)
    params = kernel.params
    core_step = kernel_core.make_step(kernel.static)  # unchunked: the batch is symbolic

    def step(state, x):
        return core_step(params, state, x)

    exported = jax_export.export(jax.jit(step))(state_spec, x_spec)
    ir = kernel.ir
    sha = sha256_text(source_text) if source_text is not None else None
    signature = kernel.signature if sha is None else replace(kernel.signature, source_sha256=sha)
    header = {
        **_versions(), "dtype": kernel.dtype, "signature": json.loads(signature.to_json()),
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


def _refuse(message: str):
    raise CompileError(Diagnostic("error", message, code="export-mismatch"))


@dataclass(frozen=True)
class LoadedExport:
    header: dict
    exported: object

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(self.header["inputs"])

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(self.header["outputs"])

    @property
    def signature(self) -> Signature:
        return Signature.from_json(self.header["signature"])

    def init_state(self, batch: int) -> dict:
        """The compiled kernel's initial state, every row the one stored in the header."""
        dtypes = state_dtypes(DTYPES[self.header["dtype"]])
        rows = self.header["init_state"]
        return {k: jnp.broadcast_to(jnp.asarray(rows[k], dtypes[k]), (batch, len(rows[k])))
                for k in STATE_KEYS}

    def step(self, state, x):
        return self.exported.call(state, jnp.asarray(x, DTYPES[self.header["dtype"]]))


def load_exported(path, source: str | Path | None = None, check_versions: bool = True) -> LoadedExport:
    """Load an artifact; refuse it (CompileError) when its header does not match the source
    text given, or this digfuzz/jax."""
    blob = Path(path).read_bytes()
    if not blob.startswith(MAGIC):
        _refuse(f"{path}: not a digfuzz export artifact")
    head, _, payload = blob[len(MAGIC):].partition(b"\n")
    try:
        header = json.loads(head.decode("ascii"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        _refuse(f"{path}: unreadable artifact header")
    if source is not None:
        text = Path(source).read_text(encoding="utf-8") if isinstance(source, Path) else source
        if header.get("source_sha256") != sha256_text(text):
            _refuse(f"{path}: artifact was compiled from a different source "
                    f"(sha256 {header.get('source_sha256')}, source has {sha256_text(text)}); "
                    "recompile it")
    if check_versions:
        for key, have in _versions().items():
            if header.get(key) != have:
                _refuse(f"{path}: artifact was made with {key} {header.get(key)}, this is {have}; "
                        "recompile it")
    state = header.get("state", ["counts", "prev", "hold"])  # headers before counter gaps
    if state != STATE_KEYS:
        _refuse(f"{path}: artifact takes the kernel state {state}, this digfuzz keeps "
                f"{STATE_KEYS}; recompile it")
    if "signature" not in header:
        _refuse(f"{path}: artifact does not carry the kernel's signature; recompile it")
    if set(header.get("init_state", {})) != set(STATE_KEYS):
        _refuse(f"{path}: artifact does not record the kernel's initial state; recompile it")
    if header.get("dtype") == "float64" and not jax.config.read("jax_enable_x64"):
        _refuse(f"{path}: a float64 artifact needs JAX_ENABLE_X64=1")
    return LoadedExport(header, jax_export.deserialize(bytearray(payload)))
