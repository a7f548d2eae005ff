"""Machine profiles: what a ruleset may read (sensor signals), drive (actuation channels)
and must name (roles) on one machine. Each machine ships a TOML file in
``digfuzz/contract/profiles``; ``load_profile`` reads it into frozen dataclasses.

A profile is the machine's side of the contract; a ruleset's side is its ``machine``
header, the ``sensor``/``drives`` bindings of its inputs and outputs and its ``role``
lines (docs/language.md, "Machines and bindings"). ``digfuzz check --machine`` compares the
two; the runtime builds a controller from a kernel's Signature and a profile only.
"""

from __future__ import annotations

import functools
import tomllib
from dataclasses import dataclass
from importlib import resources

from . import units

ROLE_KINDS = ("fact", "event", "counter")
# the roles a digging controller needs, by meaning (every shipped profile declares them;
# the runtime names them only through these)
GIVE_UP, TRIES, OBSTACLE = "give_up", "tries", "obstacle"


@dataclass(frozen=True)
class Signal:
    """One sensor signal: ``name`` as rulesets bind it (``arm.p_head``), its SI unit, the
    physical range it reports, its sample rate, and where the runtime reads it
    (``source``: an observation field or a runtime-derived signal, ``index`` into it)."""

    name: str
    description: str
    unit: str
    lo: float
    hi: float
    rate_hz: float
    source: str
    index: int = 0

    @property
    def dimension(self) -> str:
        return units.UNITS[self.unit].dimension


@dataclass(frozen=True)
class Channel:
    """One actuation channel the runtime consumes: ``tip.dz`` and the like. ``effect`` is
    the runtime's slot for it; ``gain`` is the physical value (in ``unit``) of universe 1
    for an output without a ``from`` scale."""

    name: str
    description: str
    unit: str
    gain: float
    effect: str

    @property
    def dimension(self) -> str:
        return units.UNITS[self.unit].dimension


@dataclass(frozen=True)
class Role:
    """A part of the ruleset the controller needs by meaning, not by name: ``give_up`` (an
    event), ``tries`` (a counter), ``obstacle`` (a fact)."""

    name: str
    kind: str  # one of ROLE_KINDS
    description: str
    required: bool = True


@dataclass(frozen=True)
class MachineProfile:
    name: str
    description: str
    control_hz: float
    signals: tuple[Signal, ...]
    channels: tuple[Channel, ...]
    roles: tuple[Role, ...]

    def signal(self, name: str) -> Signal | None:
        return next((s for s in self.signals if s.name == name), None)

    def channel(self, name: str) -> Channel | None:
        return next((c for c in self.channels if c.name == name), None)

    def role(self, name: str) -> Role | None:
        return next((r for r in self.roles if r.name == name), None)


class ProfileError(ValueError):
    """A profile file that does not follow the schema (a packaging bug, not user input)."""


@functools.lru_cache(maxsize=None)
def profile_names() -> tuple[str, ...]:
    files = resources.files(__package__).joinpath("profiles")
    return tuple(sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml")))


@functools.lru_cache(maxsize=None)
def load_profile(name: str) -> MachineProfile:
    """The shipped profile of machine ``name``; KeyError with the known names otherwise."""
    if name not in profile_names():
        raise KeyError(f"unknown machine {name!r}; known: {', '.join(profile_names())}")
    text = resources.files(__package__).joinpath("profiles", f"{name}.toml").read_text("utf-8")
    return parse_profile(tomllib.loads(text), f"{name}.toml")


def parse_profile(data: dict, where: str = "<profile>") -> MachineProfile:
    try:
        m = data["machine"]
        signals = tuple(Signal(s["name"], s["description"], s["unit"], float(s["range"][0]),
                               float(s["range"][1]), float(s["rate_hz"]), s["source"],
                               int(s.get("index", 0))) for s in data["signal"])
        channels = tuple(Channel(c["name"], c["description"], c["unit"], float(c["gain"]),
                                 c["effect"]) for c in data["channel"])
        roles = tuple(Role(r["name"], r["kind"], r["description"], bool(r.get("required", True)))
                      for r in data["role"])
        profile = MachineProfile(m["name"], m["description"], float(m["control_hz"]),
                                 signals, channels, roles)
    except (KeyError, TypeError, IndexError, ValueError) as err:
        raise ProfileError(f"{where}: {type(err).__name__}: {err}") from None
    for thing in (*signals, *channels):
        if thing.unit not in units.UNITS:
            raise ProfileError(f"{where}: {thing.name}: unknown unit {thing.unit!r}")
    for role in roles:
        if role.kind not in ROLE_KINDS:
            raise ProfileError(f"{where}: role {role.name}: kind {role.kind!r} not in {ROLE_KINDS}")
    return profile


def _range(lo: float, hi: float, unit: str) -> str:
    if unit == "Pa":  # pressures read in MPa
        return f"{lo / 1e6:g} to {hi / 1e6:g} MPa"
    return f"{lo:g} to {hi:g}" + ("" if unit == "1" else f" {unit}")


def markdown_table(profiles: tuple[MachineProfile, ...]) -> str:
    """The profiles side by side as Markdown (docs/runtime.md embeds it; a test keeps the
    two equal): signals with their range per machine, channels with their gain, roles."""
    head = "| kind | name | meaning | unit | rate | " + " | ".join(p.name for p in profiles) + " |"
    rule = "|---|---|---|---|---|" + "---|" * len(profiles)
    rows = [head, rule]
    first = profiles[0]
    for s in first.signals:
        per = [_range(p.signal(s.name).lo, p.signal(s.name).hi, s.unit) for p in profiles]
        rows.append(f"| sensor | `{s.name}` | {s.description} | {s.unit} | {s.rate_hz:g} Hz | "
                    + " | ".join(per) + " |")
    for c in first.channels:
        per = [f"{p.channel(c.name).gain:.4g} {c.unit} at 1" for p in profiles]
        rows.append(f"| channel | `{c.name}` | {c.description} | {c.unit} | "
                    f"{first.control_hz:g} Hz | " + " | ".join(per) + " |")
    for r in first.roles:
        per = ["required" if p.role(r.name).required else "optional" for p in profiles]
        rows.append(f"| role | `{r.name}` | {r.description} | {r.kind} | - | " + " | ".join(per) + " |")
    return "\n".join(rows)
