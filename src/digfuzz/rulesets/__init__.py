"""Shipped rulesets, as package data: `path(name)` and `names()`."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

EXTENSION = ".fz"


def directory() -> Path:
    return Path(str(resources.files(__name__)))


def names() -> list[str]:
    return sorted(p.stem for p in directory().glob(f"*{EXTENSION}"))


def path(name: str) -> Path:
    """The file of a shipped ruleset, by name (`arm_digging`) or file name."""
    stem = name[: -len(EXTENSION)] if name.endswith(EXTENSION) else name
    found = directory() / f"{stem}{EXTENSION}"
    if not found.is_file():
        raise FileNotFoundError(f"no shipped ruleset {name!r}; shipped: {', '.join(names())}")
    return found
