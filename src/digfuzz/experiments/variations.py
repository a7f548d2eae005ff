"""Named variations of a scenario beyond its own jitter ranges, for judging a strategy on
cases nobody tuned it on: the stone moved along the path or in depth, another soil preset,
twice the sensor noise, a pressure-transducer gain error.

A variation is applied to a loaded (already jittered) scenario and returns a new one; the
verdict context is built from the result, so the judged geometry is the varied one. The plan
itself never moves: the rules have to find the stone where it is.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..sim.config import get_machine
from ..sim.scenarios import Scenario
from ..sim.sensors import NoiseConfig
from ..sim.soil import PRESETS


@dataclass(frozen=True)
class Variation:
    """One change to a scenario, with units. ``stone_along`` moves every rock along the dig
    path (positive: later on the path, toward the machine; negative: nearer the dig start),
    ``stone_depth`` moves it down (positive) or up; ``soil`` replaces the preset (keeping the
    scenario's jittered scale factors off: a preset is a preset); ``noise_scale`` multiplies
    every sensor noise sigma (pressure, angle, rate, sonar); ``pressure_scale`` is the
    pressure transducers' gain (1.05 reads 5 % high)."""

    name: str
    stone_along: float = 0.0  # m
    # (scenario label, decisions the rules may also take) when the stone is met elsewhere on
    # the path than the scenario intends (the paper's rules 3 and 4 choose by the dug length)
    also_allowed: tuple[tuple[str, tuple[str, ...]], ...] = ()
    stone_depth: float = 0.0  # m
    soil: str | None = None
    noise_scale: float = 1.0
    pressure_scale: float = 1.0

    def __post_init__(self):
        if self.soil is not None and self.soil not in PRESETS:
            raise ValueError(f"unknown soil {self.soil!r}; known: {sorted(PRESETS)}")
        if self.noise_scale < 0 or self.pressure_scale <= 0:
            raise ValueError(f"{self.name}: noise_scale must be >= 0 and pressure_scale > 0")

    def allowed(self, label: str) -> tuple[str, ...]:
        """The scenario's own decision and the alternatives this variation admits for it."""
        return (label, *dict(self.also_allowed).get(label, ()))

    @property
    def moves_stone(self) -> bool:
        return bool(self.stone_along or self.stone_depth)

    def applies_to(self, scenario: Scenario) -> bool:
        """A stone move needs a stone; everything else applies to every scenario."""
        return bool(scenario.env_config.rocks) or not self.moves_stone

    def apply(self, scenario: Scenario) -> Scenario:
        cfg = scenario.env_config
        changes = {}
        if self.moves_stone:
            changes["rocks"] = tuple(_moved(rock, self.stone_along, self.stone_depth)
                                     for rock in cfg.rocks)
        if self.soil is not None:
            changes["soil"], changes["soil_overrides"] = self.soil, ()
        if self.noise_scale != 1.0 or self.pressure_scale != 1.0:
            changes["noise"] = _noise(cfg.noise, get_machine(cfg.machine), self)
            changes["sonar"] = replace(cfg.sonar, sigma0=cfg.sonar.sigma0 * self.noise_scale,
                                       sigma_rel=cfg.sonar.sigma_rel * self.noise_scale)
        return replace(scenario, env_config=replace(cfg, **changes)) if changes else scenario


def _moved(rock, along: float, depth: float):
    x, y, z = rock.position
    # the dig path runs toward the machine (decreasing r) in every shipped scenario
    return replace(rock, position=(x - along, y, z - depth))


def _noise(noise: NoiseConfig, machine, v: Variation) -> NoiseConfig:
    sigma_p = machine.sensor_sigma_p if noise.pressure_sigma is None else noise.pressure_sigma
    return replace(noise, pressure_sigma=sigma_p * v.noise_scale,
                   angle_sigma=noise.angle_sigma * v.noise_scale,
                   rate_sigma=noise.rate_sigma * v.noise_scale,
                   pressure_scale=noise.pressure_scale * v.pressure_scale)


def _wider() -> tuple[Variation, ...]:
    """The issue's wider ranges: stone +-10 cm along, +-5 cm in depth, the soil presets,
    noise x2, +-5 % pressure gain."""
    later = (("dig_out", ("lift_over",)), ("return", ("lift_over",)))  # met after a longer dug path
    earlier = (("lift_over", ("return",)),)  # met after a shorter one: tried, then given up
    out = [Variation("stone-along+10cm", stone_along=0.10, also_allowed=later),
           Variation("stone-along-10cm", stone_along=-0.10, also_allowed=earlier),
           Variation("stone-deeper-5cm", stone_depth=0.05),
           Variation("stone-higher-5cm", stone_depth=-0.05)]
    out += [Variation(f"soil-{name}", soil=name) for name in sorted(PRESETS)]
    out += [Variation("noise-x2", noise_scale=2.0),
            Variation("pressure+5%", pressure_scale=1.05),
            Variation("pressure-5%", pressure_scale=0.95)]
    return tuple(out)


WIDER: tuple[Variation, ...] = _wider()
VARIATIONS: dict[str, Variation] = {v.name: v for v in WIDER}


def get_variation(name: str) -> Variation:
    try:
        return VARIATIONS[name]
    except KeyError:
        raise ValueError(f"unknown variation {name!r}; known: {', '.join(VARIATIONS)}") from None
