"""The export artifact's format, for its writer (compiler.export) and its readers
(runtime.kernels.load_export) alike: a line `DIGFUZZ-EXPORT 1`, one line of JSON header
(source SHA-256, digfuzz and jax versions, dtype, names, the kernel's Signature, the state's
keys and initial row), then the bytes of `jax.export.Exported.serialize()`.

Pure Python (no jax): what can be refused without deserializing anything is refused here,
as a CompileError (code "export-mismatch") naming the file and what to do.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..errors import CompileError, Diagnostic

MAGIC = b"DIGFUZZ-EXPORT 1\n"
# The state the exported step takes; an artifact with another layout is refused, not
# called with a state it cannot read ("since" came with counter gaps).
STATE_KEYS = ["counts", "prev", "since", "hold"]
INT_STATE = ("counts", "since")  # int32 parts of the state; the others are in the kernel's dtype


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
    state = header.get("state", ["counts", "prev", "hold"])  # headers before counter gaps
    if state != STATE_KEYS:
        refuse(f"{path}: artifact takes the kernel state {state}, this digfuzz keeps "
               f"{STATE_KEYS}; recompile it")
    if "signature" not in header:
        refuse(f"{path}: artifact does not carry the kernel's signature; recompile it")
    if set(header.get("init_state", {})) != set(STATE_KEYS):
        refuse(f"{path}: artifact does not record the kernel's initial state; recompile it")
    return header, payload
