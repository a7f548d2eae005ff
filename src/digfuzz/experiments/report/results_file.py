"""A results file written from runs already in hand (``digfuzz demo``'s), in the campaign's
schema (one row per run; ``data.REQUIRED_COLUMNS`` plus ``metric_<name>`` columns), so the
demo's page is built by the same path as ``digfuzz report``.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
from datetime import datetime, timezone
from pathlib import Path

from ... import __version__
from .data import BASELINE, METRIC_PREFIX

GIT_TIMEOUT_S = 5.0


def git_revision(where: Path | None = None) -> str | None:
    """The checkout's HEAD commit, or None outside a git checkout (an installed package)."""
    try:
        done = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where or Path(__file__).parent,
                              capture_output=True, text=True, timeout=GIT_TIMEOUT_S, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() or None if done.returncode == 0 else None


def _metric_type(values):
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.bool_()
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.int64()
    if present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.float64()
    return pa.string()


def _plain(v):
    """A metric value as a Python scalar (numpy scalars carry their type along)."""
    return v.item() if hasattr(v, "item") else v


def write_runs(runs, path, *, experiment: str, ruleset_name: str, ruleset_sha256: str,
               machine: str = "lab") -> Path:
    """One row per ``experiments.episode.Run`` (all on the baseline variation)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    revision = git_revision()
    now = datetime.now(timezone.utc)
    rows = []
    for run in runs:
        config = {"scenario": run.ctx.name, "seed": run.seed, "ruleset_sha256": ruleset_sha256,
                  "law": "impedance", "variation": BASELINE}
        rows.append({
            "run_key": f"{experiment}|{run.ctx.name}|{run.seed}|{BASELINE}|{ruleset_sha256[:12]}",
            "experiment": experiment, "scenario": run.ctx.name, "machine": machine, "seed": run.seed,
            "variation": BASELINE, "ruleset": ruleset_name, "law": "impedance", "ok": bool(run.verdict.ok),
            "reason": run.verdict.reason, "sim_seconds": float(run.episode.arrays()["t"][-1, 0]),
            "wall_seconds": float(run.seconds), "ruleset_sha256": ruleset_sha256,
            "digfuzz_version": __version__, "git_revision": revision,
            "config_hash": hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest(),
            "finished_at": now, "metrics": {k: _plain(v) for k, v in run.verdict.metrics.items()},
        })
    names = list(dict.fromkeys(k for r in rows for k in r["metrics"]))
    columns = {k: [r[k] for r in rows] for k in rows[0] if k != "metrics"}
    types = {"seed": pa.int64(), "ok": pa.bool_(), "sim_seconds": pa.float64(),
             "wall_seconds": pa.float64(), "finished_at": pa.timestamp("us", tz="UTC")}
    arrays = {k: pa.array(v, type=types.get(k, pa.string())) for k, v in columns.items()}
    for name in names:
        values = [r["metrics"].get(name) for r in rows]
        arrays[METRIC_PREFIX + name] = pa.array(values, type=_metric_type(values))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.table(arrays), path)
    return path
