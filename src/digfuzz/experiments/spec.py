"""What an experiment runs, typed and checked at construction: an ``Experiment`` (scenarios x
seeds x rulesets x variations, one swing law, on one or more machines) expands to frozen
``RunSpec``s, one closed-loop episode each.

A run's result depends on its ``RunSpec`` alone (experiments.campaign, "Seeds"), so a run is
named by a deterministic ``run_key`` and a campaign can be resumed by running the keys its
results file lacks. The TOML form is ``experiments.spec_toml``.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from .campaign import LAWS

BASELINE = "none"  # the variation name of a run on the scenario as its file describes it
DEFAULT_MACHINE = "lab"
SHA_KEY_CHARS = 12  # hex digits of the ruleset's sha256 in a run key
KEY_SEPARATOR = "|"


class SpecError(ValueError):
    """An experiment that cannot be run as given (the message says which field and why)."""


@dataclass(frozen=True)
class RunSpec:
    """One episode: ``scenario`` (a name as load_scenario takes it, "S-a@20t" on the 20 t
    machine) jittered and noise-seeded by ``seed``, ``variation`` applied (BASELINE: none),
    dug with ``ruleset`` (a shipped name or a path, as given) under swing law ``law``."""

    experiment: str
    scenario: str
    seed: int
    ruleset: str
    law: str
    variation: str = BASELINE
    ruleset_sha256: str = ""  # of the rule file's bytes

    @property
    def machine(self) -> str:
        from ..sim.scenarios import split_name

        return split_name(self.scenario)[1] or DEFAULT_MACHINE

    @property
    def run_key(self) -> str:
        parts = (self.experiment, self.variation, self.scenario, str(self.seed), self.ruleset,
                 self.ruleset_sha256[:SHA_KEY_CHARS], self.law)
        return KEY_SEPARATOR.join(parts)


@dataclass(frozen=True)
class Experiment:
    """Every scenario on every seed with every ruleset, the baseline and each variation.

    ``scenarios``: names as load_scenario takes them. ``machines``: run each scenario on each
    of these ("S-a" -> "S-a@20t"); empty: as named. ``rulesets``: shipped names or rule files;
    empty: each machine's shipped default. ``variations``: names of
    experiments.variations.VARIATIONS or BASELINE; ``seeds`` seed the baseline runs,
    ``variation_seeds`` (None: ``seeds``) the varied ones; a stone move runs only where the
    scenario has a stone."""

    name: str
    scenarios: tuple[str, ...]
    seeds: tuple[int, ...]
    rulesets: tuple[str, ...] = ()
    law: str = "impedance"
    variations: tuple[str, ...] = (BASELINE,)
    machines: tuple[str, ...] = ()
    variation_seeds: tuple[int, ...] | None = None

    def __post_init__(self):
        for name in ("scenarios", "rulesets", "variations", "machines"):
            object.__setattr__(self, name, _strings(name, getattr(self, name)))
        object.__setattr__(self, "seeds", _seeds("seeds", self.seeds))
        if self.variation_seeds is not None:
            object.__setattr__(self, "variation_seeds", _seeds("variation_seeds", self.variation_seeds))
        self._check()

    def _check(self) -> None:
        from ..sim.config import MACHINES

        if not self.name or any(c in self.name for c in KEY_SEPARATOR + "/\\"):
            raise SpecError(f"name: must be a non-empty word without '|', '/' or '\\', not {self.name!r}")
        if not self.scenarios:
            raise SpecError("scenarios: an experiment needs at least one scenario")
        if self.law not in LAWS:
            raise SpecError(f"law: must be one of {', '.join(LAWS)}, not {self.law!r}")
        for machine in self.machines:
            if machine not in MACHINES:
                raise SpecError(f"machines: unknown machine {machine!r}; known: {', '.join(sorted(MACHINES))}")
        if not self.variations:
            raise SpecError(f"variations: name at least one (the baseline is {BASELINE!r})")
        for v in self.variations:
            _check_variation(v)
        for kind in ("scenarios", "rulesets", "variations", "machines"):
            values = getattr(self, kind)
            if len(set(values)) != len(values):
                raise SpecError(f"{kind}: {sorted({v for v in values if values.count(v) > 1})} named twice")
        self._scenario_names()  # unknown scenarios and machine clashes fail here
        self._ruleset_files()  # rulesets that do not exist fail here

    def _scenario_names(self) -> tuple[str, ...]:
        """The scenarios as run, canonical ("S-a@lab" is "S-a"), machine-major."""
        from ..sim.scenarios import load_scenario, on_machine

        try:
            names = (self.scenarios if not self.machines else
                     tuple(on_machine(s, m) for m in self.machines for s in self.scenarios))
            names = tuple(load_scenario(name).name for name in names)
        except ValueError as err:
            raise SpecError(f"scenarios: {err}") from None
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise SpecError(f"scenarios: {', '.join(twice)} named twice (with its machine)")
        return names

    def _ruleset_files(self) -> dict[tuple[str, str], tuple[str, Path]]:
        """{(ruleset as given or "", machine): (ruleset name for the rows, its file)}."""
        from .. import rulesets
        from .episode import ruleset_path

        out = {}
        for machine in sorted({_machine_of(n) for n in self._scenario_names()}):
            for given in self.rulesets or ("",):
                try:
                    path = ruleset_path(given or None, machine)
                except FileNotFoundError as err:
                    raise SpecError(f"rulesets: {err}") from None
                if not path.is_file():
                    raise SpecError(f"rulesets: no rule file {str(path)!r}")
                out[(given, machine)] = (given or rulesets.default_for(machine), path)
        return out

    @cached_property
    def _runs(self) -> tuple[RunSpec, ...]:
        from ..sim.scenarios import load_scenario
        from .variations import get_variation

        files = self._ruleset_files()
        sha = {path: hashlib.sha256(path.read_bytes()).hexdigest() for _, path in files.values()}
        out = []
        for variation in self.variations:
            seeds = self.seeds if variation == BASELINE else (self.variation_seeds or self.seeds)
            for scenario in self._scenario_names():
                if variation != BASELINE and not get_variation(variation).applies_to(load_scenario(scenario)):
                    continue
                for given in self.rulesets or ("",):
                    name, path = files[(given, _machine_of(scenario))]
                    out.extend(RunSpec(self.name, scenario, seed, name, self.law, variation, sha[path])
                               for seed in seeds)
        return tuple(out)

    def runs(self) -> tuple[RunSpec, ...]:
        """Every run, in order: variation-major (the baseline where listed), then scenario,
        ruleset and seed."""
        return self._runs


def _machine_of(scenario: str) -> str:
    from ..sim.scenarios import split_name

    return split_name(scenario)[1] or DEFAULT_MACHINE


def _check_variation(name: str) -> None:
    from .variations import VARIATIONS

    if name != BASELINE and name not in VARIATIONS:
        raise SpecError(f"variations: unknown variation {name!r}; known: {BASELINE}, {', '.join(VARIATIONS)}")


def _strings(field: str, values) -> tuple[str, ...]:
    if isinstance(values, str) or not all(isinstance(v, str) for v in values):
        raise SpecError(f"{field}: expected a list of strings, got {values!r}")
    return tuple(values)


def _seeds(field: str, values) -> tuple[int, ...]:
    seeds = tuple(values)
    if not seeds:
        raise SpecError(f"{field}: an experiment needs at least one seed")
    bad = [s for s in seeds if isinstance(s, bool) or not isinstance(s, int) or s < 0]
    if bad:
        raise SpecError(f"{field}: seeds are integers >= 0, got {bad[0]!r}")
    if len(set(seeds)) != len(seeds):
        raise SpecError(f"{field}: seed {next(s for s in seeds if seeds.count(s) > 1)} named twice")
    return seeds
