"""Campaigns in worker processes: the same verdicts whatever the worker count and the order
episodes run in, results in plan order, nothing carried from one episode to the next in a
process, and the CLI's --workers. Two short scenarios (T-1 transport, S-b digging with the
kernel) on two seeds; about 30 s on a 2-core machine."""

from __future__ import annotations

import pytest

from digfuzz.cli import main as digfuzz_main
from digfuzz.experiments.markdown import results_markdown
from digfuzz.experiments import (
    EpisodeResult,
    Plan,
    cache_dir,
    enable_compile_cache,
    run_campaign,
)
from digfuzz.experiments.campaign import run_episode

SCENARIOS = ("T-1", "S-b")
SEEDS = (0, 1)


@pytest.fixture(scope="module")
def compile_cache(tmp_path_factory):
    """The workers' persistent compilation cache, in a temporary folder (inherited by the
    spawned workers through the environment)."""
    path = tmp_path_factory.mktemp("jax-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("DIGFUZZ_CACHE_DIR", str(path))
        mp.delenv("DIGFUZZ_NO_COMPILE_CACHE", raising=False)
        yield path


@pytest.fixture(scope="module")
def serial(compile_cache):
    # in this process; without the disk cache, so the test process's jax is left as it was
    return run_campaign(Plan(SCENARIOS, SEEDS, workers=1, compile_cache=False))


@pytest.fixture(scope="module")
def parallel(compile_cache):
    # two spawned workers, and the plan in the other order: scenarios and seeds reversed
    return run_campaign(Plan(SCENARIOS[::-1], SEEDS[::-1], workers=2))


def outcome(r: EpisodeResult):
    """Everything an episode decided, exactly (repr keeps NaN == NaN and every float bit)."""
    return (r.scenario, r.seed, r.ok, r.reason, repr(r.metrics), repr(r.sim_seconds))


def test_results_come_in_plan_order(serial, parallel):
    for done in (serial, parallel):
        assert [(r.scenario, r.seed) for r in done.episodes] == list(done.plan.episodes())
    assert serial.workers == 1 and parallel.workers == 2


def test_one_and_two_workers_give_identical_verdicts(serial, parallel):
    by_key = {(r.scenario, r.seed): r for r in parallel.episodes}
    assert len(by_key) == len(serial.episodes) == len(SCENARIOS) * len(SEEDS)
    for r in serial.episodes:
        other = by_key[(r.scenario, r.seed)]
        assert outcome(other) == outcome(r)
        assert other == r  # the record's equality: everything but the wall time
    assert all(r.ok for r in serial.episodes), [r.line() for r in serial.episodes if not r.ok]
    assert all(r.sim_seconds > 1.0 and r.wall_seconds > 0.0 for r in serial.episodes)


def test_an_episode_run_again_in_the_same_process_is_identical(serial):
    """The serial campaign ran T-1 0, T-1 1, S-b 0, S-b 1 in this process (kernel compiled
    once, lru-cached); running the first of each again after all of them must give the same
    numbers: no RNG, env, kernel or controller state carried between episodes."""
    first = {(r.scenario, r.seed): r for r in serial.episodes}
    for name in ("S-b", "T-1"):
        again = run_episode(name, 0)
        assert outcome(again) == outcome(first[(name, 0)])


def test_workers_used_the_disk_cache(parallel, compile_cache):
    assert any(compile_cache.iterdir()), "no compilation cache entries were written"


def test_results_markdown_header_has_wall_time_and_workers(serial):
    text = results_markdown(serial.verdicts(), list(SEEDS), "impedance", 12.3, workers=2)
    header = text.splitlines()[2]
    assert "12 s wall time with 2 workers" in header
    assert "| T-1 | free | 2/2 | 100 % (34.2-100.0 %) |" in text  # Wilson interval of 2/2
    assert "1 worker on" in results_markdown(serial.verdicts(), list(SEEDS), "impedance", 1.0)


def test_cli_campaign_in_process(capsys, monkeypatch):
    monkeypatch.setenv("DIGFUZZ_NO_COMPILE_CACHE", "1")  # leave this process's jax config alone
    assert digfuzz_main(["campaign", "--seeds", "1", "--scenarios", "T-1", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "T-1: PASS" in out and "1 worker on" in out


@pytest.mark.parametrize("bad", ["0", "-2", "two", "1.5"])
def test_cli_workers_rejects_non_positive(bad, capsys):
    with pytest.raises(SystemExit) as exc:
        digfuzz_main(["campaign", "--workers", bad])
    assert exc.value.code == 2
    assert "--workers" in capsys.readouterr().err


def test_cli_workers_parses():
    from digfuzz.cli import build_parser

    assert build_parser().parse_args(["campaign", "--workers", "3"]).workers == 3
    assert build_parser().parse_args(["campaign"]).workers is None  # run_cmds: default_workers()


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
