"""A campaign's results as a Parquet file, one row per run (docs/experiments.md, "Results").

Columns, in this order: ``FIXED`` (the run, its verdict and cost), one ``metric_<name>`` per
metric any row reports (bool, int64, float64 or string; null where a row's scenario does not
report it), then ``PROVENANCE``. pandas and polars read the file as it is.

Durability (``ResultsStore``): finished runs are written as small Parquet part files in
``<file>.parts/`` (each written to a temporary name and renamed, so a part is whole or
absent), at least every ``flush_seconds`` or ``part_rows`` rows; the merge writes the file
(again through a temporary name) from the file's old rows and every part, one row per
run_key, runs in the experiment's order, then removes the parts. A campaign killed at any
point loses at most its unflushed runs, which the next run of the same command runs again.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import time
import uuid
from dataclasses import dataclass, field, fields
from datetime import UTC, datetime
from functools import cache
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from .campaign import _NAN  # the one NaN object, so equal rows compare equal

METRIC_PREFIX = "metric_"
PARTS_SUFFIX = ".parts"
TIMESTAMP = pa.timestamp("us", tz="UTC")
FIXED = pa.schema([("run_key", pa.string()), ("experiment", pa.string()), ("scenario", pa.string()),
                   ("machine", pa.string()), ("seed", pa.int64()), ("variation", pa.string()),
                   ("ruleset", pa.string()), ("law", pa.string()), ("ok", pa.bool_()),
                   ("reason", pa.string()), ("sim_seconds", pa.float64()),
                   ("wall_seconds", pa.float64())])
PROVENANCE = pa.schema([("ruleset_sha256", pa.string()), ("digfuzz_version", pa.string()),
                        ("git_revision", pa.string()), ("config_hash", pa.string()),
                        ("finished_at", TIMESTAMP)])
GIT_TIMEOUT = 5.0  # s, for `git rev-parse` where a repository is slow or locked


class ResultsError(ValueError):
    """A results file that cannot be read as one (the message names the file)."""


@dataclass(frozen=True)
class RunRow:
    """One row of a results file."""

    run_key: str
    experiment: str
    scenario: str
    machine: str
    seed: int
    variation: str
    ruleset: str
    law: str
    ok: bool
    reason: str
    sim_seconds: float
    wall_seconds: float
    metrics: tuple[tuple[str, object], ...]  # (name, value) of the metrics this row reports
    ruleset_sha256: str
    digfuzz_version: str
    git_revision: str | None
    config_hash: str
    finished_at: datetime = field(compare=False)

    @property
    def metrics_dict(self) -> dict:
        return dict(self.metrics)


@dataclass(frozen=True)
class Provenance:
    digfuzz_version: str
    git_revision: str | None


@cache
def provenance() -> Provenance:
    from .. import __version__

    return Provenance(__version__, git_revision())


def git_revision() -> str | None:
    """The commit of the source tree digfuzz runs from; None outside a git checkout (an
    installed wheel, no git)."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, text=True,
                             capture_output=True, timeout=GIT_TIMEOUT, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    rev = out.stdout.strip()
    return rev if out.returncode == 0 and rev else None


def row_of(result, prov: Provenance | None = None) -> RunRow:
    """The row of a runner.RunResult."""
    prov = prov or provenance()
    s = result.spec
    return RunRow(s.run_key, s.experiment, s.scenario, s.machine, s.seed, s.variation, s.ruleset,
                  s.law, result.ok, result.reason, result.sim_seconds, float(result.wall_seconds),
                  result.metrics, s.ruleset_sha256, prov.digfuzz_version, prov.git_revision,
                  result.config_hash, result.finished_at)


# --- rows <-> tables --------------------------------------------------------------------


def _metric_type(values) -> pa.DataType:
    """The one column type for a metric's values: bool only when all are, int64 for ints
    (and bools among them), float64 once a float is there, string where any is a string."""
    kinds = {type(v) for v in values if v is not None}
    if not kinds or str in kinds:
        return pa.string()
    if kinds == {bool}:
        return pa.bool_()
    if float in kinds:
        return pa.float64()
    return pa.int64()


def _cast(value, kind: pa.DataType):
    if value is None:
        return None
    if kind == pa.string():
        return value if isinstance(value, str) else repr(value)
    if kind == pa.float64():
        return float(value)
    if kind == pa.int64():
        return int(value)
    return bool(value)


def table_of(rows) -> pa.Table:
    """The Parquet table of ``rows`` (RunRow), in the given order."""
    rows = list(rows)
    names: list[str] = []
    for r in rows:
        names.extend(k for k, _ in r.metrics if k not in names)
    per_row = [r.metrics_dict for r in rows]
    columns = {f.name: [getattr(r, f.name) for r in rows] for f in fields(RunRow) if f.name != "metrics"}
    arrays, schema = [], []
    for col in FIXED:
        arrays.append(pa.array(columns[col.name], col.type))
        schema.append(col)
    for name in names:
        values = [m.get(name) for m in per_row]
        kind = _metric_type(values)
        arrays.append(pa.array([_cast(v, kind) for v in values], kind))
        schema.append(pa.field(METRIC_PREFIX + name, kind))
    for col in PROVENANCE:
        values = columns[col.name]
        if col.name == "finished_at":
            values = [v.astimezone(UTC) for v in values]
        arrays.append(pa.array(values, col.type))
        schema.append(col)
    return pa.Table.from_arrays(arrays, schema=pa.schema(schema))


def rows_of(table: pa.Table) -> list[RunRow]:
    metric_cols = [c for c in table.column_names if c.startswith(METRIC_PREFIX)]
    out = []
    for rec in table.to_pylist():
        metrics = tuple((c[len(METRIC_PREFIX):], _nan_canonical(rec[c])) for c in metric_cols
                        if rec[c] is not None)
        plain = {k: v for k, v in rec.items() if not k.startswith(METRIC_PREFIX)}
        out.append(RunRow(metrics=metrics, **plain))
    return out


def _nan_canonical(v):
    return _NAN if isinstance(v, float) and math.isnan(v) else v


# --- files --------------------------------------------------------------------------------


def read_table(path: str | Path) -> pa.Table:
    """A results file as a pyarrow Table (ResultsError for a missing, corrupt or foreign file)."""
    path = Path(path)
    try:
        table = pq.read_table(path)
    except FileNotFoundError:
        parts = path.with_name(path.name + PARTS_SUFFIX)
        if any(parts.glob("part-*.parquet")):  # a campaign interrupted before it wrote the file
            raise ResultsError(f"{path}: not written yet: its campaign stopped with finished "
                               f"runs in {parts.name}; the same campaign command finishes "
                               "and writes it") from None
        raise ResultsError(f"{path}: no such results file") from None
    except (pa.ArrowException, OSError) as err:
        raise ResultsError(f"{path}: not a Parquet results file ({err})") from None
    missing = [c.name for c in (*FIXED, *PROVENANCE) if c.name not in table.column_names]
    if missing:
        raise ResultsError(f"{path}: not a digfuzz results file (no column {missing[0]!r})")
    return table


def read_results(path: str | Path) -> list[RunRow]:
    return rows_of(read_table(path))


def write(path: str | Path, rows) -> Path:
    """Write ``rows`` as the results file ``path`` (replacing it whole, never half-written)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        pq.write_table(table_of(rows), tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def append(path: str | Path, rows) -> Path:
    """Add ``rows`` to the results file ``path`` (created if missing); a run_key already in
    the file keeps its old row."""
    path = Path(path)
    old = read_results(path) if path.exists() else []
    return write(path, _unique([*old, *rows]))


def _unique(rows) -> list[RunRow]:
    seen, out = set(), []
    for r in rows:
        if r.run_key not in seen:
            seen.add(r.run_key)
            out.append(r)
    return out


@dataclass
class ResultsStore:
    """The results file ``path`` of a campaign in progress, with its part files."""

    path: Path
    flush_seconds: float = 10.0  # s, the most a finished run waits in memory
    part_rows: int = 64  # rows that flush at once whatever the time
    _buffer: list = field(default_factory=list)
    _since: float = 0.0

    def __post_init__(self):
        self.path = Path(self.path)

    @property
    def parts_dir(self) -> Path:
        return self.path.with_name(self.path.name + PARTS_SUFFIX)

    def _part_rows(self) -> list[RunRow]:
        if not self.parts_dir.is_dir():
            return []
        out = []
        for part in sorted(self.parts_dir.glob("part-*.parquet")):
            out.extend(read_results(part))
        return out

    def done_keys(self) -> set[str]:
        """Every run_key already in the file or a part."""
        old = read_table(self.path).column("run_key").to_pylist() if self.path.exists() else []
        return set(old) | {r.run_key for r in self._part_rows()}

    def add(self, result) -> None:
        if not self._buffer:
            self._since = time.monotonic()
        self._buffer.append(row_of(result))
        if len(self._buffer) >= self.part_rows or time.monotonic() - self._since >= self.flush_seconds:
            self.flush()

    def flush(self) -> None:
        if not self._buffer:
            return
        self.parts_dir.mkdir(parents=True, exist_ok=True)
        stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S%f")
        write(self.parts_dir / f"part-{stamp}-{uuid.uuid4().hex[:8]}.parquet", self._buffer)
        self._buffer = []

    def merge(self, runs=()) -> list[RunRow]:
        """Write the file from its old rows and every part (parts' rows in the order of
        ``runs``, RunSpecs), one row per run_key; remove the parts. Returns the rows."""
        self.flush()
        old = read_results(self.path) if self.path.exists() else []
        order = {r.run_key: i for i, r in enumerate(runs)}
        new = sorted(self._part_rows(), key=lambda r: (order.get(r.run_key, len(order)), r.run_key))
        rows = _unique([*old, *new])
        if new or not self.path.exists():
            write(self.path, rows)
        shutil.rmtree(self.parts_dir, ignore_errors=True)
        return rows
