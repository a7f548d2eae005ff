"""The persistent XLA compilation cache: a kernel's compile is paid once, later processes
read the executable from disk.

Not switched on by importing digfuzz: the CLI and the campaign workers call
``enable_compile_cache()``. Where it lives: ``$DIGFUZZ_CACHE_DIR``, else
``$XDG_CACHE_HOME/digfuzz/jax``, else ``~/.cache/digfuzz/jax`` (resolved when called).
``DIGFUZZ_NO_COMPILE_CACHE=1`` turns it off.
"""

from __future__ import annotations

import os
import sys

CACHE_DIR_ENV = "DIGFUZZ_CACHE_DIR"
NO_CACHE_ENV = "DIGFUZZ_NO_COMPILE_CACHE"

_FALSE = ("", "0", "false", "no", "off")


def cache_disabled() -> bool:
    return os.environ.get(NO_CACHE_ENV, "").strip().lower() not in _FALSE


def cache_dir() -> str:
    """Where the cache goes (the directory need not exist yet)."""
    explicit = os.environ.get(CACHE_DIR_ENV, "").strip()
    if explicit:
        return os.path.abspath(os.path.expanduser(explicit))
    base = os.environ.get("XDG_CACHE_HOME", "").strip() or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "digfuzz", "jax")


def enable_compile_cache(directory: str | None = None) -> str | None:
    """Point jax's persistent compilation cache at ``directory`` (default ``cache_dir()``),
    with thresholds that let our small kernels in (any compile time, any size).

    Returns the directory, or None when the cache is opted out (DIGFUZZ_NO_COMPILE_CACHE)
    or the directory cannot be created (then jax compiles as if there were no cache).
    Call it before the first jit compile: jax settles whether to use the cache then. If jax
    is not imported yet, this does not import it (a transport-only run never needs it): the
    settings go into the JAX_* environment variables jax reads when it is imported.
    """
    if cache_disabled():
        return None
    path = directory or cache_dir()
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return None
    settings = {
        "jax_compilation_cache_dir": path,
        "jax_persistent_cache_min_compile_time_secs": 0.0,
        # -1: no size floor, and jax does not raise it to its file-system default either
        "jax_persistent_cache_min_entry_size_bytes": -1,
    }
    if "jax" in sys.modules:
        for name, value in settings.items():
            sys.modules["jax"].config.update(name, value)
    else:
        for name, value in settings.items():
            os.environ[name.upper()] = str(value)
    return path
