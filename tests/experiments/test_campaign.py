"""Campaigns in worker processes: the same rows whatever the backend (1 and 2 local workers,
Ray), the worker count and the order runs finish in, rows in the experiment's order, nothing
carried from one episode to the next in a process, a campaign killed with SIGKILL resumed to
the same rows, and the CLI's --workers. Two short scenarios (T-1 transport, S-b digging with
the kernel) on two seeds; about 25 s on a 2-core machine."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from digfuzz.cli import main as digfuzz_main
from digfuzz.experiments import (
    EpisodeResult,
    Plan,
    cache_dir,
    enable_compile_cache,
)
from digfuzz.experiments import results as res
from digfuzz.experiments.backends import Local, Ray
from digfuzz.experiments.markdown import results_markdown
from digfuzz.experiments.runner import run_experiment, run_spec
from digfuzz.experiments.spec import Experiment

SCENARIOS = ("T-1", "S-b")
SEEDS = (0, 1)
NAME = "campaign"  # the experiment name the CLI gives a campaign from flags
EXPERIMENT = Experiment(NAME, SCENARIOS, SEEDS)
CLI_ARGS = ["campaign", "--scenarios", *SCENARIOS, "--seeds", str(len(SEEDS)), "--workers", "1",
            "--quiet", "--flush-seconds", "0"]
# what may differ between two runs of a spec: the clock, and the commit checked out between them
MACHINE_COLUMNS = ("wall_seconds", "finished_at", "git_revision")


@pytest.fixture(scope="module")
def compile_cache(tmp_path_factory):
    """The workers' persistent compilation cache, in a temporary folder (inherited by the
    spawned workers, the Ray workers and the CLI subprocesses through the environment)."""
    path = tmp_path_factory.mktemp("jax-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("DIGFUZZ_CACHE_DIR", str(path))
        mp.delenv("DIGFUZZ_NO_COMPILE_CACHE", raising=False)
        yield path


def campaign(experiment, backend, path):
    done = run_experiment(experiment, res.ResultsStore(path), backend)
    return done, res.read_table(path)


@dataclass(frozen=True)
class Resumed:
    table: object  # the results file after the resumed run
    returncode: int  # of the killed process
    parts_before: int  # part files the killed run left
    file_before: bool  # whether it left the results file
    done_before: frozenset  # run keys in its parts
    ran_after: int  # runs the second run ran
    second: subprocess.CompletedProcess


@pytest.fixture(scope="module")
def serial(compile_cache, tmp_path_factory):
    """One worker (the CLI's process itself), killed with SIGKILL once its first run is on
    disk, then the same command again, which runs the rest."""
    tmp = tmp_path_factory.mktemp("serial")
    out = tmp / "r.parquet"
    parts = out.with_name(out.name + ".parts")
    cmd = [sys.executable, "-c", "import sys; from digfuzz.cli import main; sys.exit(main())",
           *CLI_ARGS, "--out", str(out)]
    first = subprocess.Popen(cmd, cwd=tmp, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    try:
        for line in first.stderr:
            if " seed " in line:  # a finished run's line: its part is written before it
                break
        os.kill(first.pid, signal.SIGKILL)
    finally:
        first.wait(timeout=60)
    found = sorted(parts.glob("part-*.parquet"))
    done_before = frozenset(r.run_key for p in found for r in res.read_results(p))
    file_before = out.exists()
    second = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stderr
    ran = sum(" seed " in line for line in second.stderr.splitlines())
    return Resumed(res.read_table(out), first.returncode, len(found), file_before, done_before,
                   ran, second)


@pytest.fixture(scope="module")
def parallel(compile_cache, tmp_path_factory):
    # two spawned workers, and the experiment in the other order: scenarios and seeds reversed
    path = tmp_path_factory.mktemp("parallel") / "r.parquet"
    return campaign(Experiment(NAME, SCENARIOS[::-1], SEEDS[::-1]), Local(2), path)


def outcome(table):
    """{run_key: every column but the machine's}, exactly (repr keeps NaN == NaN and every
    float bit); a metric the row does not report (null) left out, since a file's columns are
    the metrics any of its rows report."""
    keep = [c for c in table.column_names if c not in MACHINE_COLUMNS]
    return {row["run_key"]: repr(sorted((k, v) for k, v in row.items()
                                        if not (k.startswith("metric_") and v is None)))
            for row in table.select(keep).to_pylist()}


def test_rows_come_in_the_experiments_order(serial, parallel):
    done, table = parallel
    assert table.column("run_key").to_pylist() == [r.run_key for r in done.experiment.runs()]
    assert serial.table.column("run_key").to_pylist() == [r.run_key for r in EXPERIMENT.runs()]
    assert done.workers == 2


def test_one_and_two_workers_give_identical_rows(serial, parallel):
    one, two = outcome(serial.table), outcome(parallel[1])
    assert len(one) == len(SCENARIOS) * len(SEEDS)
    assert two == one
    assert set(serial.table.schema) == set(parallel[1].schema)  # the column order follows the runs'
    assert all(serial.table.column("ok").to_pylist()), serial.table.column("reason").to_pylist()
    assert all(s > 1.0 for s in serial.table.column("sim_seconds").to_pylist())
    assert all(w > 0.0 for w in serial.table.column("wall_seconds").to_pylist())


def test_the_ray_backend_gives_the_same_rows(serial, tmp_path):
    pytest.importorskip("ray")
    exp = Experiment(NAME, SCENARIOS[:1], SEEDS)  # two transport runs (no compile) in two Ray workers
    done, table = campaign(exp, Ray(workers=2), tmp_path / "r.parquet")
    assert done.ran == 2
    expected = {k: v for k, v in outcome(serial.table).items() if k in {r.run_key for r in exp.runs()}}
    assert outcome(table) == expected and len(expected) == 2


def test_an_episode_run_again_in_the_same_process_is_identical(serial):
    """The serial campaign ran T-1 0, T-1 1, S-b 0, S-b 1 in this process (kernel compiled
    once, lru-cached); running the first of each again after all of them must give the same
    numbers: no RNG, env, kernel or controller state carried between episodes."""
    first = {(r["scenario"], r["seed"]): r for r in serial.table.to_pylist()}
    for spec in EXPERIMENT.runs():
        if spec.seed == 0:
            again = res.table_of([res.row_of(run_spec(spec))]).to_pylist()[0]
            old = first[(spec.scenario, 0)]
            assert {k: repr(v) for k, v in again.items() if k not in MACHINE_COLUMNS} == \
                   {k: repr(v) for k, v in old.items() if k in again and k not in MACHINE_COLUMNS}


def test_workers_used_the_disk_cache(parallel, compile_cache):
    assert any(compile_cache.iterdir()), "no compilation cache entries were written"


def test_a_campaign_killed_mid_run_resumes_to_the_same_rows(serial, parallel):
    """Every run exactly once after the resume, the rows equal to the uninterrupted (two
    worker) campaign's, and only the missing runs run again."""
    assert serial.returncode == -signal.SIGKILL
    assert serial.parts_before >= 1 and not serial.file_before
    assert 1 <= len(serial.done_before) < len(EXPERIMENT.runs())
    assert serial.ran_after == len(EXPERIMENT.runs()) - len(serial.done_before)
    assert f"{len(serial.done_before)} already in" in serial.second.stderr
    keys = serial.table.column("run_key").to_pylist()
    assert sorted(keys) == sorted(r.run_key for r in EXPERIMENT.runs()) and len(set(keys)) == len(keys)
    assert outcome(serial.table) == outcome(parallel[1])


def test_ctrl_c_stops_a_two_worker_campaign_keeps_what_finished_and_says_so(compile_cache,
                                                                         tmp_path):
    """Ctrl-C (SIGINT to the whole process group) once a run is on disk: exit 130 with a
    line naming what was kept, no worker's traceback, no worker left running."""
    out = tmp_path / "r.parquet"
    cmd = [sys.executable, "-c", "import sys; from digfuzz.cli import main; sys.exit(main())",
           "campaign", "--scenarios", *SCENARIOS, "--seeds", str(len(SEEDS)), "--workers", "2",
           "--batch-rows", "1", "--flush-seconds", "0", "--out", str(out)]
    first = subprocess.Popen(cmd, cwd=tmp_path, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                             text=True, start_new_session=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    lines = []
    try:
        for line in first.stderr:
            lines.append(line)
            if " seed " in line:  # a finished run: written before its line is printed
                break
        os.killpg(first.pid, signal.SIGINT)
        lines += first.stderr.readlines()
    finally:
        first.wait(timeout=60)
    err = "".join(lines)
    parts = sorted(out.with_name(out.name + ".parts").glob("part-*.parquet"))
    kept = {r.run_key for p in parts for r in res.read_results(p)}
    assert first.returncode == 130, err
    assert f"interrupted: {len(kept)} of {len(EXPERIMENT.runs())} runs of {NAME} are kept" in err
    assert 1 <= len(kept) < len(EXPERIMENT.runs()) and "Traceback" not in err
    # the workers went with it; multiprocessing's resource tracker leaves when the parent's
    # pipe closes, a moment after the parent: a worker left running would stay for good
    left = running_in_group(first.pid)
    deadline = time.monotonic() + 5.0
    while left and time.monotonic() < deadline:
        time.sleep(0.05)
        left = running_in_group(first.pid)
    assert left == [], [command_line(pid) for pid in left]


def command_line(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return f"{pid} (gone)"


def running_in_group(pgid: int) -> list[int]:
    """Processes of process group pgid that are not zombies (Linux /proc; a stopped
    worker stays a zombie until whoever inherited it reaps it)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # gone meanwhile
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            found.append(int(stat.parent.name))
    return found


def test_results_markdown_header_has_wall_time_and_workers(serial):
    from digfuzz.experiments.verdicts import Verdict

    verdicts = {}
    for r in res.rows_of(serial.table):
        verdicts.setdefault(r.scenario, []).append(Verdict(r.scenario, r.ok, r.reason, r.metrics_dict))
    text = results_markdown(verdicts, list(SEEDS), "impedance", 12.3, workers=2)
    header = text.splitlines()[2]
    assert "12 s wall time with 2 workers" in header
    assert "| T-1 | free | 2/2 | 100 % (34.2-100.0 %) |" in text  # Wilson interval of 2/2
    assert "1 worker on" in results_markdown(verdicts, list(SEEDS), "impedance", 1.0)


def test_cli_campaign_in_process(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("DIGFUZZ_NO_COMPILE_CACHE", "1")  # leave this process's jax config alone
    md, out = tmp_path / "results.md", tmp_path / "r.parquet"
    args = ["campaign", "--seeds", "1", "--scenarios", "T-1", "--workers", "1", "--out", str(out)]
    assert digfuzz_main([*args, "--write", str(md)]) == 0
    captured = capsys.readouterr()
    assert "T-1 seed 0: PASS" in captured.err  # not a terminal: one line per finished run
    assert "1/1" in captured.out and f"wrote {out}" in captured.out
    text = md.read_text(encoding="utf-8")
    assert "| T-1 | free | 1/1 | 100 % (" in text and "1 worker on" in text
    assert digfuzz_main(args) == 0  # again: nothing left to run
    assert "0 run now, 1 from before" in capsys.readouterr().out
    assert len(res.read_results(out)) == 1


@pytest.mark.parametrize("bad", ["0", "-2", "two", "1.5"])
def test_cli_workers_rejects_non_positive(bad, capsys):
    with pytest.raises(SystemExit) as exc:
        digfuzz_main(["campaign", "--workers", bad])
    assert exc.value.code == 2
    assert "--workers" in capsys.readouterr().err


def test_cli_workers_parses():
    from digfuzz.cli import build_parser

    assert build_parser().parse_args(["campaign", "--workers", "3"]).workers == 3
    assert build_parser().parse_args(["campaign"]).workers is None  # the backend picks: default_workers()


@pytest.mark.parametrize("kw", [{"workers": 0}, {"workers": -1}, {"workers": True},
                                {"law": "pid"}, {"seeds": ()}])
def test_plan_rejects(kw):
    args = {"scenarios": SCENARIOS, "seeds": SEEDS, **kw}
    with pytest.raises(ValueError):
        Plan(**args)


def test_plan_is_typed_and_frozen():
    plan = Plan(["S-b"], range(2))
    assert plan.scenarios == ("S-b",) and plan.seeds == (0, 1)
    assert plan.episodes() == (("S-b", 0), ("S-b", 1))
    with pytest.raises(AttributeError):
        plan.workers = 4


def test_episode_result_nan_metrics_compare_equal_after_pickling():
    import pickle

    r = EpisodeResult("T-1", 0, True, "ok", {"a": float("nan"), "b": 1}, 7.9, wall_seconds=1.0)
    back = pickle.loads(pickle.dumps(r))
    assert back == r and back.wall_seconds == 1.0
    assert EpisodeResult("T-1", 0, True, "ok", {"a": float("nan"), "b": 1}, 7.9, 2.0) == r


def test_cache_dir_from_env_and_opt_out(monkeypatch, tmp_path):
    monkeypatch.setenv("DIGFUZZ_CACHE_DIR", str(tmp_path / "c"))
    assert cache_dir() == str(tmp_path / "c")
    monkeypatch.delenv("DIGFUZZ_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == str(tmp_path / "xdg" / "digfuzz" / "jax")
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_dir() == str(tmp_path / "home" / ".cache" / "digfuzz" / "jax")
    monkeypatch.setenv("DIGFUZZ_NO_COMPILE_CACHE", "1")
    assert enable_compile_cache(str(tmp_path / "never")) is None
    assert not (tmp_path / "never").exists()
