"""The export artifact's format, for its writer (compiler.export) and its readers
(runtime.kernels.load_export) alike: a line `DIGFUZZ-EXPORT 2`, one line of JSON header
(source SHA-256, digfuzz and jax versions, dtype, names, the kernel's Signature, the state's
fields and initial row), then the bytes of `jax.export.Exported.serialize()`: the function
`(state, x) -> (state, y, trace)` with state the tuple of kernel_state.State's fields, y the
(N, n_outputs) outputs and trace the tuple of Trace's fields but `sets`.

Format 1 (a dict state, outputs and trace) is refused with the command that remakes it.

Pure Python (no jax): what can be refused without deserializing anything is refused here,
as a CompileError (code "export-mismatch") naming the file and what to do.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..errors import CompileError, Diagnostic
from .kernel_state import INT_STATE, State, Trace

__all__ = ["FORMAT", "INT_STATE", "MAGIC", "STATE_KEYS", "TRACE_KEYS", "read", "refuse",
           "sha256_text", "versions"]

FORMAT = 2
MAGIC_PREFIX = b"DIGFUZZ-EXPORT "
MAGIC = MAGIC_PREFIX + str(FORMAT).encode("ascii") + b"\n"
# The state the exported step takes; an artifact with another layout is refused, not
# called with a state it cannot read.
STATE_KEYS = list(State._fields)
# the Trace fields an artifact returns, in order (the sampled sets are not exported)
TRACE_KEYS = [k for k in Trace._fields if k != "sets"]


def versions() -> dict:
    """What an artifact records and a reader checks: the installed digfuzz's and jax's
    versions (read from the package metadata, so this needs no jax import)."""
    from importlib.metadata import PackageNotFoundError, version

    from .. import __version__

    try:
        jax_version = version("jax")
    except PackageNotFoundError:
        jax_version = None
    return {"digfuzz": __version__, "jax": jax_version}


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def refuse(message: str):
    raise CompileError(Diagnostic("error", message, code="export-mismatch"))


def read(path, source: str | Path | None = None, versions: dict | None = None) -> tuple[dict, bytes]:
    """(header, payload) of an artifact; refused when it is none, its header is unreadable
    or incomplete, it was compiled from another source than ``source`` (text, or a Path to
    read), or made with other ``versions`` ({"digfuzz": ..., "jax": ...}; None: not checked)."""
    blob = Path(path).read_bytes()
    if not blob.startswith(MAGIC):
        if blob.startswith(MAGIC_PREFIX):
            found = blob[len(MAGIC_PREFIX):].partition(b"\n")[0].decode("ascii", "replace")
            refuse(f"{path}: export artifact format {found[:20]}, this digfuzz reads format "
                   f"{FORMAT}; recompile it with `digfuzz compile FILE.fz --format export -o "
                   f"{Path(path).name}`")
        refuse(f"{path}: not a digfuzz export artifact")
    head, _, payload = blob[len(MAGIC):].partition(b"\n")
    try:
        header = json.loads(head.decode("ascii"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        refuse(f"{path}: unreadable artifact header")
    if source is not None:
        text = Path(source).read_text(encoding="utf-8") if isinstance(source, Path) else source
        if header.get("source_sha256") != sha256_text(text):
            refuse(f"{path}: artifact was compiled from a different source "
                   f"(sha256 {header.get('source_sha256')}, source has {sha256_text(text)}); "
                   "recompile it")
    for key, have in (versions or {}).items():
        if header.get(key) != have:
            refuse(f"{path}: artifact was made with {key} {header.get(key)}, this is {have}; "
                   "recompile it")
    state = header.get("state")
    if state != STATE_KEYS:
        refuse(f"{path}: artifact takes the kernel state {state}, this digfuzz keeps "
               f"{STATE_KEYS}; recompile it")
    if "signature" not in header:
        refuse(f"{path}: artifact does not carry the kernel's signature; recompile it")
    if set(header.get("init_state", {})) != set(STATE_KEYS):
        refuse(f"{path}: artifact does not record the kernel's initial state; recompile it")
    return header, payload
