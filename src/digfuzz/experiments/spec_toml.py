"""An ``Experiment`` from a TOML file (docs/experiments.md, "Spec files")::

    [experiment]
    name = "robustness"
    scenarios = ["S-a", "S-b"]
    machines = ["lab"]            # optional; default: as named
    rulesets = ["arm_digging"]    # optional; default: each machine's shipped one
    law = "impedance"             # optional
    seeds = { first = 0, count = 200 }   # or a list of seeds

    [variations]                  # optional; without it only the baseline runs
    names = ["none", "noise-x2"]  # or "all": the baseline and every named variation
    seeds = { first = 0, count = 20 }    # optional; default: the experiment's seeds

Every error (a key the loader would not read, a value of the wrong type, an unknown
scenario) is a SpecError naming the file, the table and the key.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from .spec import BASELINE, Experiment, SpecError

EXPERIMENT_KEYS = {"name", "scenarios", "machines", "rulesets", "law", "seeds"}
VARIATION_KEYS = {"names", "seeds"}
SEED_RANGE_KEYS = {"first", "count"}
TABLES = {"experiment": EXPERIMENT_KEYS, "variations": VARIATION_KEYS}
ALL_VARIATIONS = "all"


SHIPPED = Path(__file__).with_name("specs")  # the spec files shipped with digfuzz
SUFFIX = ".toml"


def spec_path(name_or_path: str | Path) -> Path:
    """A spec file, or a shipped spec by name ("robustness": specs/robustness.toml)."""
    path = Path(name_or_path)
    shipped = SHIPPED / f"{name_or_path}{SUFFIX}"
    return shipped if path.suffix != SUFFIX and not path.exists() and shipped.is_file() else path


def shipped_specs() -> list[str]:
    return sorted(p.stem for p in SHIPPED.glob(f"*{SUFFIX}"))


def load_experiment(path: str | Path) -> Experiment:
    """The Experiment of a spec file (or a shipped spec's name); SpecError naming the file."""
    path = spec_path(path)
    if not path.is_file():
        raise SpecError(f"{path}: no such spec file (shipped specs: {', '.join(shipped_specs())})")
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as err:
        raise SpecError(f"{path}: not valid TOML: {err}") from None
    return experiment_from_dict(raw, str(path))


def experiment_from_dict(raw: dict, where: str) -> Experiment:
    for table, value in raw.items():
        if table not in TABLES:
            raise SpecError(f"{where}: unknown table [{table}]; known: {', '.join(f'[{t}]' for t in TABLES)}")
        if not isinstance(value, dict):
            raise SpecError(f"{where}: {table} must be a table ([{table}]), got {value!r}")
        unknown = sorted(set(value) - TABLES[table])
        if unknown:
            raise SpecError(f"{where}: [{table}] unknown key {unknown[0]!r}; "
                            f"known: {', '.join(sorted(TABLES[table]))}")
    if "experiment" not in raw:
        raise SpecError(f"{where}: no [experiment] table")
    exp, var = raw["experiment"], raw.get("variations", {})
    for key in ("name", "scenarios", "seeds"):
        if key not in exp:
            raise SpecError(f"{where}: [experiment] missing key {key!r}")
    fields = {"name": _typed(where, "experiment", "name", exp["name"], str),
              "scenarios": _strings(where, "experiment", "scenarios", exp["scenarios"]),
              "seeds": _seeds(where, "experiment", "seeds", exp["seeds"])}
    for key in ("machines", "rulesets"):
        if key in exp:
            fields[key] = _strings(where, "experiment", key, exp[key])
    if "law" in exp:
        fields["law"] = _typed(where, "experiment", "law", exp["law"], str)
    if "names" in var:
        fields["variations"] = _variation_names(where, var["names"])
    if "seeds" in var:
        fields["variation_seeds"] = _seeds(where, "variations", "seeds", var["seeds"])
    try:
        return Experiment(**fields)
    except SpecError as err:
        key, _, message = str(err).partition(": ")
        table = "variations" if key in ("variations", "variation_seeds") else "experiment"
        key = {"variations": "names", "variation_seeds": "seeds"}.get(key, key)
        raise SpecError(f"{where}: [{table}] {key}: {message or err}") from None


def _variation_names(where: str, value) -> tuple[str, ...]:
    from .variations import VARIATIONS

    if value == ALL_VARIATIONS:
        return (BASELINE, *VARIATIONS)
    return _strings(where, "variations", "names", value)


def _typed(where, table, key, value, kind):
    if not isinstance(value, kind):
        raise SpecError(f"{where}: [{table}] {key}: expected a {kind.__name__}, got {value!r}")
    return value


def _strings(where, table, key, value) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise SpecError(f"{where}: [{table}] {key}: expected a list of strings, got {value!r}")
    return tuple(value)


def _seeds(where, table, key, value) -> tuple[int, ...]:
    """A list of seeds, or {first = F, count = N}: F, F + 1, ..., F + N - 1."""
    if isinstance(value, dict):
        unknown = sorted(set(value) - SEED_RANGE_KEYS)
        if unknown or set(value) != SEED_RANGE_KEYS:
            raise SpecError(f"{where}: [{table}] {key}: expected {{ first = F, count = N }}, got {value!r}")
        first, count = value["first"], value["count"]
        for name, v in (("first", first), ("count", count)):
            if isinstance(v, bool) or not isinstance(v, int) or v < (1 if name == "count" else 0):
                raise SpecError(f"{where}: [{table}] {key}.{name}: expected an integer "
                                f"{'>= 1' if name == 'count' else '>= 0'}, got {v!r}")
        return tuple(range(first, first + count))
    if not isinstance(value, list):
        raise SpecError(f"{where}: [{table}] {key}: expected a list of seeds or "
                        f"{{ first = F, count = N }}, got {value!r}")
    return tuple(value)  # Experiment checks the elements
