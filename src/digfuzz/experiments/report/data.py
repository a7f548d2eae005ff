"""The results file a report reads: one Parquet row per run (``digfuzz campaign``'s schema,
``experiments.results``), read into typed summaries: provenance, success rates with Wilson intervals per
scenario and per variation, metric means, and the seed each scenario's representative
episode is re-run at.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

from ..campaign import LAWS
from ..results import METRIC_PREFIX, ResultsError, RunRow, read_table, rows_of
from ..spec import BASELINE
from ..stats import wilson_interval


class ReportError(Exception):
    """A results file the report cannot read: missing, not Parquet, or without the schema."""


@dataclass(frozen=True)
class Provenance:
    """Where the runs came from; every field lists the distinct values in the file."""

    path: str
    n_runs: int
    experiments: tuple[str, ...]
    digfuzz_versions: tuple[str, ...]
    git_revisions: tuple[str, ...]  # "unknown" where a run had none
    ruleset_sha256: tuple[str, ...]
    rulesets: tuple[str, ...]
    laws: tuple[str, ...]
    first_finished: str
    last_finished: str


@dataclass(frozen=True)
class Rate:
    """passed of n runs of ``scenario`` under ``variation``, with the 95 % Wilson interval."""

    scenario: str
    variation: str
    passed: int
    n: int
    lo: float
    hi: float

    @property
    def rate(self) -> float:
        return self.passed / self.n if self.n else math.nan


@dataclass(frozen=True)
class MetricMean:
    """A metric over the baseline runs of a scenario that report it: the mean of its finite
    values (a bool: the share true), and how many runs gave one."""

    scenario: str
    name: str
    mean: float
    count: int


@dataclass(frozen=True)
class Results:
    rows: tuple[RunRow, ...]
    provenance: Provenance
    metric_names: tuple[str, ...]

    @property
    def scenarios(self) -> tuple[str, ...]:
        """Scenario names in the order they first appear in the file."""
        return tuple(dict.fromkeys(r.scenario for r in self.rows))

    @property
    def variations(self) -> tuple[str, ...]:
        """Variation names, the baseline first, the others in file order."""
        names = dict.fromkeys(r.variation for r in self.rows)
        return tuple(sorted(names, key=lambda v: v != BASELINE))


def read_results(path) -> Results:
    """Read and check a results file (experiments.results.read_table: the columns of the
    schema); raises ReportError with the cause."""
    path = Path(path)
    try:
        table = read_table(path)
    except ResultsError as err:
        raise ReportError(str(err)) from None
    if table.num_rows == 0:
        raise ReportError(f"{path}: holds no runs")
    cols = table.to_pydict()
    nulls = [c for c in ("scenario", "seed", "variation", "ok") if any(v is None for v in cols[c])]
    if nulls:
        raise ReportError(f"{path}: null values in column(s) {', '.join(nulls)}")
    metric_names = tuple(c[len(METRIC_PREFIX):] for c in table.column_names if c.startswith(METRIC_PREFIX))
    rows = tuple(rows_of(table))
    return Results(rows, _provenance(path, cols), metric_names)


def _distinct(values, missing: str = "unknown") -> tuple[str, ...]:
    return tuple(dict.fromkeys(missing if v is None or v == "" else str(v) for v in values))


def _provenance(path: Path, cols: dict) -> Provenance:
    finished = sorted(t for t in cols["finished_at"] if t is not None)
    stamp = (lambda t: t.strftime("%Y-%m-%d %H:%M:%S UTC"))
    return Provenance(path.name, len(cols["scenario"]), _distinct(cols["experiment"]),
                      _distinct(cols["digfuzz_version"]), _distinct(cols["git_revision"]),
                      _distinct(cols["ruleset_sha256"]), _distinct(cols["ruleset"], "default"),
                      _distinct(cols["law"]),
                      stamp(finished[0]) if finished else "unknown",
                      stamp(finished[-1]) if finished else "unknown")


def success_rates(results: Results, variation: str = BASELINE) -> tuple[Rate, ...]:
    """One Rate per scenario (file order) over its runs under ``variation``."""
    return tuple(rate for rate in all_rates(results) if rate.variation == variation)


def all_rates(results: Results) -> tuple[Rate, ...]:
    """One Rate per (scenario, variation) present in the file."""
    counts: dict[tuple[str, str], list[int]] = defaultdict(lambda: [0, 0])
    for r in results.rows:
        c = counts[(r.scenario, r.variation)]
        c[0] += r.ok
        c[1] += 1
    order = {v: k for k, v in enumerate(results.variations)}
    keys = sorted(counts, key=lambda k: (results.scenarios.index(k[0]), order[k[1]]))
    return tuple(Rate(s, v, counts[(s, v)][0], counts[(s, v)][1],
                      *wilson_interval(counts[(s, v)][0], counts[(s, v)][1])) for s, v in keys)


def metric_means(results: Results) -> tuple[MetricMean, ...]:
    """The numeric and bool metrics of each scenario's baseline runs (strings are skipped)."""
    values: dict[tuple[str, str], list[float]] = defaultdict(list)
    for r in results.rows:
        if r.variation != BASELINE:
            continue
        for name, v in r.metrics:
            if isinstance(v, (bool, int, float)) and math.isfinite(float(v)):
                values[(r.scenario, name)].append(float(v))
    return tuple(MetricMean(s, m, sum(values[(s, m)]) / len(values[(s, m)]), len(values[(s, m)]))
                 for s in results.scenarios for m in results.metric_names if values.get((s, m)))


@dataclass(frozen=True)
class EpisodeSpec:
    """The episode re-run to show a scenario: its first seed in the file (a baseline run's
    where there is one), with that run's law and ruleset; ``baseline`` False where the file
    holds only varied runs of the scenario (the episode is still run as the scenario is)."""

    scenario: str
    seed: int
    law: str
    ruleset: str
    baseline: bool = True


def representative_specs(results: Results) -> tuple[EpisodeSpec, ...]:
    specs = []
    for name in results.scenarios:
        mine = [r for r in results.rows if r.scenario == name]
        baseline = [r for r in mine if r.variation == BASELINE]
        first = min(baseline or mine, key=lambda r: r.seed)
        specs.append(EpisodeSpec(name, first.seed, first.law or LAWS[0], first.ruleset, bool(baseline)))
    return tuple(specs)
