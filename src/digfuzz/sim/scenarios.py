"""Scenarios as data files (`scenarios/*.toml`): the paper's Fig. 4 a-d digging cases and five
transport cases, each with its plan and jitter ranges for Monte-Carlo runs.

`load_scenario(name, jitter_seed=None)` turns a file into a frozen `Scenario` whose `env_config`
is ready for `ExcavatorEnv`; `scenario.make_env()` (or `make_env(name, jitter_seed)`) builds one
(this module imports `env`, never the other way round). Rock breakout factors are resolved
against the machine's maximum tip force at the dig pose (hydraulics.max_tip_force).

A file is written for the machine its `[scenario] machine` names. `S-a@20t` (or
`load_scenario("S-a", machine="20t")`) is the same file on another machine: every length in it
(LENGTH_KEYS) is multiplied by the machine's geometric scale against the file's machine
(`config.Scale`), the dig's tip speed (SPEED_KEYS) by its tip-speed factor (what the arm
cylinders allow along the drag), angles, fractions and factors are kept. Where that machine's physics needs
another value than the scaled one, `scenarios/<machine>/<name>.toml` (an overlay) replaces those
keys, in that machine's units; it may only replace keys the file has (`check_overlay`).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from . import hydraulics, kinematics
from .config import Scale, get_machine
from .env import EnvConfig, ExcavatorEnv
from .rocks import RockSpec
from .scene import ObstacleSpec
from .sonar import SonarConfig, transducer_offsets

SCENARIO_DIR = Path(__file__).with_name("scenarios")
# every jitter key a scenario file may use (additive offsets unless named *_scale / *_factor)
JITTER_KEYS = frozenset({
    "rock.along", "rock.size_scale", "rock.breakout_factor", "soil.cohesion_scale", "soil.gamma_scale",
    "dig.start_r", "obstacle.angle", "obstacle.radius", "obstacle.height_scale", "transport.dump_angle",
})
# m on the file's machine: the dig starts with the tip this high above its start point
# (runtime.setup.APPROACH_Z, the same height on the runtime's side)
APPROACH_HEIGHT = 0.25
MACHINE_SEPARATOR = "@"  # "S-a@20t": scenario S-a on machine 20t

# the keys of each table that hold lengths (m), multiplied by the machine scale when a file is
# loaded for another machine; SPEED_KEYS hold tip speeds (m/s), multiplied by its tip-speed
# factor (config.Scale.speed); every other key is an angle, an angular rate (swing_speed), a
# fraction, a factor, a density or a name and keeps its value
LENGTH_KEYS: dict[str, frozenset[str]] = {
    "dig": frozenset({"start_r", "depth", "length"}),
    "transport": frozenset({"radius", "carry_z", "dump_z"}),
    "rocks": frozenset({"size", "top_depth"}),
    "obstacles": frozenset({"radius", "size", "base_z"}),
    # where the transducers sit and look scales with the machine; what a transducer reads
    # (its range, noise and bias) does not: the same sensor, its faults in metres of reading
    "sonar": frozenset({"mount_offset", "look_ahead"}),
    "jitter": frozenset({"dig.start_r", "obstacle.radius"}),
}
# the planned speed of the teeth along the drag, which the arm drives through the soil: scaled
# like a length it ran the 20 t arm at its flow limit (docs/sim-api.md, "What is scaled")
SPEED_KEYS: dict[str, frozenset[str]] = {"dig": frozenset({"speed"})}


@dataclass(frozen=True)
class DigPlan:
    start_r: float
    depth: float
    length: float
    speed: float
    pitch: float


@dataclass(frozen=True)
class TransportPlan:
    radius: float
    carry_z: float
    carry_pitch: float
    start_angle: float
    dump_angle: float
    dump_z: float
    swing_speed: float


@dataclass(frozen=True)
class Scenario:
    name: str
    label: str
    description: str
    kind: str  # "dig" or "transport"
    env_config: EnvConfig
    dig: DigPlan | None = None
    transport: TransportPlan | None = None
    jitter: dict = field(default_factory=dict)
    max_tip_force: float = math.nan  # N, at the dig start pose

    def make_env(self, **overrides) -> ExcavatorEnv:
        """An `ExcavatorEnv` for this scenario; keyword arguments replace `EnvConfig` fields
        (e.g. ``noise=NoiseConfig.off()``, ``gui=True``)."""
        return ExcavatorEnv(replace(self.env_config, **overrides) if overrides else self.env_config)


def make_env(scenario: str | Scenario, jitter_seed: int | None = None, **overrides) -> ExcavatorEnv:
    """`load_scenario(name, jitter_seed).make_env(**overrides)`; a `Scenario` is used as given."""
    if isinstance(scenario, str):
        scenario = load_scenario(scenario, jitter_seed=jitter_seed)
    elif jitter_seed is not None:
        raise ValueError("jitter_seed applies to a scenario name, not to a loaded Scenario")
    return scenario.make_env(**overrides)


def list_scenarios(machine: str | None = None) -> list[str]:
    """The shipped scenario names; with `machine`, those names on that machine ("S-a@20t")."""
    names = sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))
    return names if machine is None else [on_machine(n, machine) for n in names]


def on_machine(name: str, machine: str) -> str:
    """The name of scenario `name` on `machine` ("S-a", "20t" -> "S-a@20t"); ValueError for
    an unknown machine or a name that already names another one."""
    get_machine(machine)  # a ValueError naming the known machines
    base, named = split_name(name)
    if named is not None and named != machine:
        raise ValueError(f"scenario {name!r} names machine {named!r}, not {machine!r}")
    return f"{base}{MACHINE_SEPARATOR}{machine}"


def split_name(name: str) -> tuple[str, str | None]:
    """"S-a@20t" -> ("S-a", "20t"); "S-a" -> ("S-a", None)."""
    base, sep, machine = name.partition(MACHINE_SEPARATOR)
    if sep and not machine:
        raise ValueError(f"scenario name {name!r} ends in {MACHINE_SEPARATOR!r} without a machine")
    return base, machine or None


def _sample_jitter(jitter: dict, seed) -> dict[str, float]:
    if seed is None:
        return {}
    rng = np.random.default_rng(seed)
    return {key: float(rng.uniform(lo, hi)) for key, (lo, hi) in sorted(jitter.items())}


def _rock(raw: dict, plan: DigPlan, j: dict, tip_force: float) -> RockSpec:
    scale = j.get("rock.size_scale", 1.0)
    size = tuple(float(s) * scale for s in raw["size"])
    along = float(raw["along"]) + j.get("rock.along", 0.0)
    near_face_r = plan.start_r - along * plan.length
    half = size[0] / 2  # radial half-size (sphere: radius)
    top_z = -float(raw["top_depth"])
    half_h = size[0] / 2 if raw.get("shape", "box") == "sphere" else size[2] / 2
    breakout = str(raw["breakout"])
    if breakout == "inf":
        force = math.inf
    else:
        force = j.get("rock.breakout_factor", float(breakout)) * tip_force
    return RockSpec(name=raw.get("name", "rock"), shape=raw.get("shape", "box"), size=size,
                    density=float(raw.get("density", 2650.0)),
                    position=(near_face_r - half, 0.0, top_z - half_h), breakout=force)


def _obstacle(raw: dict, j: dict) -> ObstacleSpec:
    size = tuple(float(s) for s in raw.get("size", (0.1, 0.1, 0.1)))
    if raw["kind"] != "target":
        size = (size[0], size[1], size[2] * j.get("obstacle.height_scale", 1.0))
        angle = float(raw["angle"]) + j.get("obstacle.angle", 0.0)
        radius = float(raw["radius"]) + j.get("obstacle.radius", 0.0)
    else:
        angle = float(raw["angle"]) + j.get("transport.dump_angle", 0.0)
        radius = float(raw["radius"])
    return ObstacleSpec(kind=raw["kind"], name=raw.get("name", ""), angle=angle, radius=radius, size=size,
                        base_z=float(raw.get("base_z", 0.0)))


def _soil_overrides(name: str, j: dict) -> tuple[tuple[str, float], ...]:
    from .soil import get_soil

    base = get_soil(name)
    out = []
    if "soil.cohesion_scale" in j:
        out.append(("cohesion", base.cohesion * j["soil.cohesion_scale"]))
    if "soil.gamma_scale" in j:
        out.append(("gamma", base.gamma * j["soil.gamma_scale"]))
    return tuple(out)


class ScenarioFileError(ValueError):
    """A scenario file that does not follow the schema: names the file, table and key."""


def _names(cls) -> frozenset[str]:
    return frozenset(f.name for f in fields(cls))


# The keys each table of a scenario file may hold; anything else is an error, not ignored.
SCHEMA: dict[str, frozenset[str]] = {
    "scenario": frozenset({"label", "description", "kind", "machine", "soil"}),
    "dig": _names(DigPlan),
    "transport": _names(TransportPlan),
    "rocks": frozenset({"name", "shape", "size", "density", "along", "top_depth", "breakout"}),
    "obstacles": frozenset({"kind", "name", "angle", "radius", "size", "base_z"}),
    "sonar": _names(SonarConfig) - {"mount_offsets"},
    "jitter": JITTER_KEYS,
}
REQUIRED = {"scenario": frozenset({"label", "description", "kind"})}
KINDS = ("dig", "transport")


def _check_table(where: str, table: str, raw: dict) -> None:
    unknown = sorted(set(raw) - SCHEMA[table])
    if unknown:
        raise ScenarioFileError(f"{where}: [{table}] has unknown key(s) {unknown}; "
                                f"known: {sorted(SCHEMA[table])}")
    missing = sorted(REQUIRED.get(table, frozenset()) - set(raw))
    if missing:
        raise ScenarioFileError(f"{where}: [{table}] lacks {missing}")


def check_schema(path: Path, raw: dict) -> None:
    """Every table and key of a parsed scenario file is one the loader reads."""
    unknown = sorted(set(raw) - set(SCHEMA))
    if unknown:
        hint = " (machine and soil go under [scenario])" if {"machine", "soil"} & set(unknown) else ""
        raise ScenarioFileError(f"{path.name}: unknown top-level key(s) {unknown}{hint}; "
                                f"known tables: {sorted(SCHEMA)}")
    if "scenario" not in raw:
        raise ScenarioFileError(f"{path.name}: no [scenario] table")
    for table, value in raw.items():
        for entry in value if isinstance(value, list) else [value]:
            if not isinstance(entry, dict):
                raise ScenarioFileError(f"{path.name}: {table} must be a table")
            _check_table(path.name, table, entry)
    kind = raw["scenario"]["kind"]
    if kind not in KINDS or kind not in raw:
        raise ScenarioFileError(f"{path.name}: [scenario] kind {kind!r} needs a [{kind}] table "
                                f"(kinds: {', '.join(KINDS)})")


def _scaled(value, factor: float):
    return [float(v) * factor for v in value] if isinstance(value, list) else float(value) * factor


def scale_lengths(raw: dict, factor: float, speed: float | None = None) -> dict:
    """A parsed file with every length (LENGTH_KEYS) multiplied by `factor` and every tip speed
    (SPEED_KEYS) by `speed` (None: kept); the rest as it is."""
    def table(name: str, entry: dict) -> dict:
        keys = LENGTH_KEYS.get(name, frozenset())
        speeds = SPEED_KEYS.get(name, frozenset()) if speed is not None else frozenset()
        return {k: _scaled(v, factor) if k in keys else _scaled(v, speed) if k in speeds else v
                for k, v in entry.items()}

    return {name: [table(name, e) for e in value] if isinstance(value, list) else table(name, value)
            for name, value in raw.items()}


def check_overlay(path: Path, over: dict, raw: dict) -> None:
    """An overlay only replaces keys its base file has: same tables, the same number of
    [[rocks]] / [[obstacles]] entries (matched in order), no [scenario] (the folder names the
    machine), every key one the schema knows and the base entry holds."""
    where = f"{path.parent.name}/{path.name}"
    for table, value in over.items():
        if table not in SCHEMA or table == "scenario":
            raise ScenarioFileError(f"{where}: an overlay cannot set [{table}]; "
                                    f"it may set {sorted(set(SCHEMA) - {'scenario'})}")
        if table not in raw:
            raise ScenarioFileError(f"{where}: overlay sets [{table}], which the base file lacks")
        entries, bases = (value, raw[table]) if isinstance(value, list) else ([value], [raw[table]])
        if len(entries) != len(bases) or not all(isinstance(e, dict) for e in entries):
            raise ScenarioFileError(f"{where}: overlay has {len(entries)} {table} table(s), "
                                    f"the base file {len(bases)}")
        for entry, base in zip(entries, bases):
            _check_table(where, table, entry)
            missing = sorted(set(entry) - set(base))
            if missing:
                raise ScenarioFileError(f"{where}: [{table}] overlay key(s) {missing} are not "
                                        "in the base file (an overlay replaces, it never adds)")


def apply_overlay(raw: dict, over: dict) -> dict:
    """The file's tables with the overlay's keys replacing theirs."""
    def merged(base, entry):
        return {**base, **entry}

    out = dict(raw)
    for table, value in over.items():
        out[table] = ([merged(b, e) for b, e in zip(raw[table], value)] if isinstance(value, list)
                      else merged(raw[table], value))
    return out


def overlay_path(folder: Path, machine: str, base: str) -> Path:
    return folder / machine / f"{base}.toml"


def _resolve_machine(name: str, machine: str | None) -> tuple[str, str | None]:
    base, named = split_name(name)
    if named is not None and machine is not None and get_machine(named) is not get_machine(machine):
        raise ValueError(f"scenario {name!r} names machine {named!r}, but machine={machine!r} was asked for")
    return base, named or machine


def load_scenario(name: str, jitter_seed: int | None = None, *, machine: str | None = None,
                  directory: Path | None = None) -> Scenario:
    """The scenario `name` (a file `name.toml` in `directory`), its jitter drawn with
    `jitter_seed` (None: the nominal values); `directory` defaults to the shipped files.
    `machine` (or a name "S-a@20t") runs the file on another machine than its own, its lengths
    scaled and the machine's overlay applied (module docstring). Raises ScenarioFileError for
    a key the loader would not read (so an edit never silently does nothing) and ValueError for
    a name with no file or an unknown machine."""
    base, wanted = _resolve_machine(name, machine)
    folder = Path(SCENARIO_DIR if directory is None else directory)
    path = folder / f"{base}.toml"
    if not path.is_file():
        known = sorted(p.stem for p in folder.glob("*.toml"))
        raise ValueError(f"unknown scenario {base!r}; known: {known}")
    raw = tomllib.loads(path.read_text(encoding="utf-8"))
    check_schema(path, raw)
    head = raw["scenario"]
    own = get_machine(head.get("machine", "lab"))
    machine = own if wanted is None else get_machine(wanted)
    scale = Scale.between(machine, own)
    if machine is not own:
        raw = scale_lengths(raw, scale.length, scale.factor("tip speed"))
        name = on_machine(base, machine.name)
    else:
        name = base
    overlay = overlay_path(folder, machine.name, base)
    if overlay.is_file():
        over = tomllib.loads(overlay.read_text(encoding="utf-8"))
        check_overlay(overlay, over, raw)
        raw = apply_overlay(raw, over)
    jitter = {k: tuple(v) for k, v in raw.get("jitter", {}).items()}
    j = _sample_jitter(jitter, jitter_seed)
    soil = head.get("soil", "sandy_loam")
    dig = transport = None
    tip_force = math.nan
    rocks: list[RockSpec] = []
    initial = None
    if head["kind"] == "dig":
        d = raw["dig"]
        dig = DigPlan(start_r=float(d["start_r"]) + j.get("dig.start_r", 0.0), depth=float(d["depth"]),
                      length=float(d["length"]), speed=float(d["speed"]), pitch=float(d["pitch"]))
        theta = (0.0, *kinematics.ik(dig.start_r, -dig.depth, dig.pitch, machine))
        tip_force = hydraulics.max_tip_force(theta, machine, (-1.0, 0.0))
        rocks = [_rock(r, dig, j, tip_force) for r in raw.get("rocks", [])]
        initial = (0.0, *kinematics.ik(dig.start_r, APPROACH_HEIGHT * scale.length, dig.pitch, machine))
    else:
        t = raw["transport"]
        transport = TransportPlan(**{k: float(v) for k, v in t.items()})
        transport = replace(transport, dump_angle=transport.dump_angle + j.get("transport.dump_angle", 0.0))
        initial = (transport.start_angle,
                   *kinematics.ik(transport.radius, transport.carry_z, transport.carry_pitch, machine))
    sonar = replace(SonarConfig(), **raw.get("sonar", {}))
    # resolve the transducer layout here, so a controller can read where the sensors sit
    sonar = replace(sonar, mount_offsets=transducer_offsets(sonar, machine))
    cfg = EnvConfig(machine=machine.name, soil=soil, soil_overrides=_soil_overrides(soil, j),
                    rocks=tuple(rocks), obstacles=tuple(_obstacle(o, j) for o in raw.get("obstacles", [])),
                    sonar=sonar, initial_theta=initial)
    return Scenario(name=name, label=head["label"], description=head["description"], kind=head["kind"],
                    env_config=cfg, dig=dig, transport=transport, jitter=jitter, max_tip_force=tip_force)
