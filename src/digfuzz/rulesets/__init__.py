"""Shipped rulesets, as package data: `path(name)`, `names()` and `default_for(machine)`."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

EXTENSION = ".fz"
# `NAME.properties.fz`: the properties of ruleset NAME (`properties for "NAME.fz"`), no ruleset
PROPERTIES = ".properties.fz"

# the shipped digging ruleset run on each machine when none is named (its `machine` line
# must name that machine; tests/rulesets checks it)
DEFAULTS = {"lab": "arm_digging", "20t": "arm_digging_20t"}


def directory() -> Path:
    return Path(str(resources.files(__name__)))


def names() -> list[str]:
    """The shipped rulesets (property files are not rulesets: see `properties`)."""
    return sorted(p.stem for p in directory().glob(f"*{EXTENSION}")
                  if not p.name.endswith(PROPERTIES))


def properties(name: str) -> Path:
    """The property file of a shipped ruleset (`digfuzz test` runs it)."""
    found = directory() / f"{name}{PROPERTIES}"
    if not found.is_file():
        raise FileNotFoundError(f"no property file for shipped ruleset {name!r}")
    return found


def path(name: str) -> Path:
    """The file of a shipped ruleset, by name (`arm_digging`) or file name."""
    stem = name[: -len(EXTENSION)] if name.endswith(EXTENSION) else name
    found = directory() / f"{stem}{EXTENSION}"
    if not found.is_file():
        raise FileNotFoundError(f"no shipped ruleset {name!r}; shipped: {', '.join(names())}")
    return found


def default_for(machine: str) -> str:
    """The name of the shipped ruleset written for ``machine``."""
    try:
        return DEFAULTS[machine]
    except KeyError:
        raise FileNotFoundError(f"no shipped ruleset for machine {machine!r}; "
                                f"shipped for: {', '.join(sorted(DEFAULTS))}") from None
