"""Trajectory files: every per-tick array of an episode in one ``.npz`` (shape (T, N, ...)),
row 0 flattened into a ``.csv`` (one column per scalar: time, sensors, commands, rule
degrees, events, mode), and the faults and verdict as ``.json``.

npz + CSV keep the project free of a columnar-format dependency; ``numpy.load`` reads the
npz back, any spreadsheet the CSV.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np


def _columns(arrays: dict[str, np.ndarray], row: int, names: dict[str, list[str]]):
    cols: dict[str, np.ndarray] = {}
    for key, arr in arrays.items():
        if arr.ndim < 2 or arr.shape[1] <= row or arr.dtype == object:
            continue
        x = arr[:, row]
        if x.ndim == 1:
            cols[key] = x
            continue
        flat = x.reshape(len(x), -1)
        labels = names.get(key)
        for j in range(flat.shape[1]):
            label = labels[j] if labels and j < len(labels) else str(j)
            cols[f"{key}[{label}]"] = flat[:, j]
    return cols


def write_episode(episode, out_dir, stem: str, *, names: dict[str, list[str]] | None = None,
                  meta: dict | None = None, row: int = 0) -> dict[str, Path]:
    """Write ``stem.npz``, ``stem.csv``, ``stem.json``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    arrays = episode.arrays()
    paths = {"npz": out / f"{stem}.npz", "csv": out / f"{stem}.csv", "json": out / f"{stem}.json"}
    np.savez_compressed(paths["npz"], **{k: v for k, v in arrays.items() if v.dtype != object})
    cols = _columns(arrays, row, names or {})
    with open(paths["csv"], "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(cols)
        for i in range(len(arrays["t"])):
            writer.writerow([_cell(c[i]) for c in cols.values()])
    doc = {"meta": meta or {}, "faults": episode.faults}
    paths["json"].write_text(json.dumps(doc, indent=2, default=_json_default), encoding="utf-8")
    return paths


def _cell(v):
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    f = float(v)
    return f"{f:.6g}"


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, (np.bool_,)):
        return bool(o)
    return str(o)


def read_episode(path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}
