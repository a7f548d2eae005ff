"""Results files: the exact Parquet schema, metric columns typed and null where a scenario
does not report them, append and part-file merges keeping one row per run, provenance
without git, a corrupt file a clear error, and the summary from rows. Rows are made from
RunResults built here (no episode runs)."""

from __future__ import annotations

import math
from datetime import UTC, datetime

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from digfuzz.cli import main as digfuzz_main
from digfuzz.experiments import results, summary
from digfuzz.experiments.runner import RunResult
from digfuzz.experiments.spec import Experiment

EXP = Experiment("unit", ("T-1", "S-b"), (0, 1, 2))
RUNS = EXP.runs()
PROV = results.Provenance("9.9.9", None)

SCHEMA_HEAD = [("run_key", pa.string()), ("experiment", pa.string()), ("scenario", pa.string()),
               ("machine", pa.string()), ("seed", pa.int64()), ("variation", pa.string()),
               ("ruleset", pa.string()), ("law", pa.string()), ("ok", pa.bool_()),
               ("reason", pa.string()), ("sim_seconds", pa.float64()), ("wall_seconds", pa.float64())]
SCHEMA_TAIL = [("ruleset_sha256", pa.string()), ("digfuzz_version", pa.string()),
               ("git_revision", pa.string()), ("config_hash", pa.string()),
               ("finished_at", pa.timestamp("us", tz="UTC"))]


def result(spec, ok=True, **metrics):
    metrics = metrics or ({"contacts": 0, "stop_clearance_m": float("nan"), "done": True}
                          if spec.scenario == "T-1" else {"dz_max_m": 0.05, "watchdog": "none"})
    return RunResult(spec, ok, "fine" if ok else "bad", metrics, 7.5 + spec.seed, f"h{spec.seed}",
                     wall_seconds=1.25, finished_at=datetime(2026, 1, 2, 3, 4, 5, 6, tzinfo=UTC))


def rows(specs=RUNS, **kw):
    return [results.row_of(result(s, **kw), PROV) for s in specs]


def test_schema_is_exactly_the_contract(tmp_path):
    path = results.write(tmp_path / "r.parquet", rows())
    schema = pq.read_schema(path)
    metrics = [("metric_contacts", pa.int64()), ("metric_stop_clearance_m", pa.float64()),
               ("metric_done", pa.bool_()), ("metric_dz_max_m", pa.float64()),
               ("metric_watchdog", pa.string())]
    assert [(f.name, f.type) for f in schema] == SCHEMA_HEAD + metrics + SCHEMA_TAIL
    table = pq.read_table(path)
    assert table.column("metric_contacts").to_pylist() == [0, 0, 0, None, None, None]
    assert table.column("metric_watchdog").to_pylist() == [None, None, None, "none", "none", "none"]
    assert table.column("git_revision").null_count == len(RUNS)
    assert table.column("finished_at").to_pylist()[0] == datetime(2026, 1, 2, 3, 4, 5, 6, tzinfo=UTC)
    assert table.column("run_key").to_pylist() == [r.run_key for r in RUNS]
    assert table.column("machine").to_pylist() == ["lab"] * len(RUNS)


def test_rows_round_trip(tmp_path):
    path = results.write(tmp_path / "r.parquet", rows())
    back = results.read_results(path)
    assert back == rows()
    assert math.isnan(back[0].metrics_dict["stop_clearance_m"])
    assert "dz_max_m" not in back[0].metrics_dict  # null: T-1 does not report it


def test_mixed_metric_types_take_the_wider_column():
    table = results.table_of([results.row_of(result(RUNS[0], n=1, b=True, s=2), PROV),
                              results.row_of(result(RUNS[1], n=1.5, b=True, s="x"), PROV),
                              results.row_of(result(RUNS[2], n=2, b=False), PROV)])
    assert table.schema.field("metric_n").type == pa.float64()
    assert table.schema.field("metric_b").type == pa.bool_()
    assert table.schema.field("metric_s").type == pa.string()
    assert table.column("metric_s").to_pylist() == ["2", "x", None]


def test_append_keeps_one_row_per_run(tmp_path):
    path = tmp_path / "r.parquet"
    results.append(path, rows(RUNS[:4]))
    results.append(path, rows(RUNS[2:], ok=False))
    back = results.read_results(path)
    assert [r.run_key for r in back] == [r.run_key for r in RUNS]
    assert [r.ok for r in back] == [True] * 4 + [False] * 2  # the first row of a run is kept


def test_store_merges_parts_in_run_order_once(tmp_path):
    path = tmp_path / "r.parquet"
    store = results.ResultsStore(path, flush_seconds=0.0)
    for spec in reversed(RUNS[1:]):  # finished in another order than the runs'
        store.add(result(spec))
    assert len(list(store.parts_dir.glob("part-*.parquet"))) == len(RUNS) - 1 and not path.exists()
    assert store.done_keys() == {r.run_key for r in RUNS[1:]}
    # a crash after the merge wrote the file but before the parts went: merged again, once
    results.write(path, rows(RUNS[1:3]))
    store.add(result(RUNS[0]))
    merged = store.merge(RUNS)
    assert not store.parts_dir.exists()
    keys = [r.run_key for r in results.read_results(path)]
    assert len(keys) == len(set(keys)) == len(RUNS) and keys == [r.run_key for r in merged]
    assert keys[:2] == [r.run_key for r in RUNS[1:3]]  # rows already in the file stay first
    assert sorted(keys) == sorted(r.run_key for r in RUNS)


def test_store_buffers_until_its_flush_interval(tmp_path):
    store = results.ResultsStore(tmp_path / "r.parquet", flush_seconds=3600.0, part_rows=3)
    store.add(result(RUNS[0]))
    store.add(result(RUNS[1]))
    assert not store.parts_dir.exists()
    store.add(result(RUNS[2]))  # part_rows reached
    assert len(list(store.parts_dir.iterdir())) == 1


def test_git_revision_is_none_without_git(monkeypatch):
    monkeypatch.setenv("PATH", "")
    assert results.git_revision() is None


def test_corrupt_or_foreign_file_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.parquet"
    bad.write_bytes(b"not parquet at all")
    with pytest.raises(results.ResultsError, match="not a Parquet results file"):
        results.read_results(bad)
    foreign = tmp_path / "foreign.parquet"
    pq.write_table(pa.table({"x": [1]}), foreign)
    with pytest.raises(results.ResultsError, match="no column 'run_key'"):
        results.read_results(foreign)
    for path, message in ((bad, "not a Parquet results file"), (tmp_path / "none.parquet", "no such results file")):
        assert digfuzz_main(["campaign", "--summary", str(path)]) == 1
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err


def test_summary_cells_and_the_cli_table(tmp_path, capsys):
    rs = rows()
    rs[1] = results.row_of(result(RUNS[1], ok=False), PROV)
    cells = summary.cells(rs)
    assert [(c.scenario, c.successes, c.n) for c in cells] == [("T-1", 2, 3), ("S-b", 3, 3)]
    lo, hi = cells[0].interval
    assert 0.2 < lo < 2 / 3 < hi < 1.0
    path = results.write(tmp_path / "r.parquet", rs)
    assert digfuzz_main(["campaign", "--summary", str(path)]) == 0
    out = capsys.readouterr().out
    assert "T-1" in out and "2/3" in out and "3/3" in out and f"{100 * lo:.1f}-{100 * hi:.1f} %" in out


def test_span_reads_wall_time_and_concurrency():
    rs = rows(RUNS[:2])
    seconds, in_flight = summary.span(rs)  # both finished at the same instant after 1.25 s
    assert seconds == pytest.approx(1.25) and in_flight == 2


def test_progress_bar_counts_passes_and_failures_per_scenario(capsys):
    from digfuzz.experiments.progress import Bar, Lines, reporter

    with Bar(len(RUNS), skipped=1) as bar:
        bar(result(RUNS[0]))
        bar(result(RUNS[3], ok=False))
    assert bar._counts == {"T-1": (1, 0), "S-b": (0, 1)}
    assert bar._progress.tasks[0].completed == 3  # the skipped run counts as done
    assert isinstance(reporter(3, 0, quiet=True), Lines)
    assert isinstance(reporter(3, 0, quiet=False), Lines)  # stderr is not a terminal here
    with Lines() as lines:
        lines(result(RUNS[3], ok=False))
    assert "S-b seed 0: FAIL - bad  [1.2 s]" in capsys.readouterr().err


def test_a_varied_runs_line_says_the_decision():
    varied = Experiment("unit", ("S-b",), (4,), variations=("stone-deeper-5cm",)).runs()[0]
    r = result(varied, decision="follow", allowed_decisions="follow", stone_on_cut=False)
    assert r.line().startswith("S-b [stone-deeper-5cm] seed 4: PASS - took follow (allowed: follow); fine")


def test_a_file_whose_campaign_stopped_before_writing_it_says_how_to_finish(tmp_path):
    out = tmp_path / "r.parquet"
    parts = out.with_name(out.name + ".parts")
    parts.mkdir()
    (parts / "part-1.parquet").write_bytes(b"")
    with pytest.raises(results.ResultsError, match="not written yet: its campaign stopped with "
                       "finished runs in r.parquet.parts; the same campaign command finishes"):
        results.read_table(out)
    with pytest.raises(results.ResultsError, match="no such results file"):
        results.read_table(tmp_path / "other.parquet")
