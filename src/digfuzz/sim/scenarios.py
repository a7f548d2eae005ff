"""Scenarios as data files (`scenarios/*.toml`): the paper's Fig. 4 a-d digging cases and five
transport cases, each with its plan and jitter ranges for Monte-Carlo runs.

`load_scenario(name, jitter_seed=None)` turns a file into a frozen `Scenario` whose `env_config`
is ready for `ExcavatorEnv`; `scenario.make_env()` (or `make_env(name, jitter_seed)`) builds one
(this module imports `env`, never the other way round). Rock breakout factors are resolved
against the machine's maximum tip force at the dig pose (hydraulics.max_tip_force).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import hydraulics, kinematics
from .config import get_machine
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


def list_scenarios() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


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


def load_scenario(name: str, jitter_seed: int | None = None) -> Scenario:
    path = SCENARIO_DIR / f"{name}.toml"
    if not path.is_file():
        raise ValueError(f"unknown scenario {name!r}; known: {list_scenarios()}")
    raw = tomllib.loads(path.read_text(encoding="utf-8"))
    head = raw["scenario"]
    jitter = {k: tuple(v) for k, v in raw.get("jitter", {}).items()}
    unknown = sorted(set(jitter) - JITTER_KEYS)
    if unknown:
        raise ValueError(f"{path.name}: unknown jitter keys {unknown}; known: {sorted(JITTER_KEYS)}")
    j = _sample_jitter(jitter, jitter_seed)
    machine = get_machine(raw.get("machine", "lab"))
    soil = raw.get("soil", "sandy_loam")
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
        initial = (0.0, *kinematics.ik(dig.start_r, 0.25, dig.pitch, machine))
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
