"""Closed-loop campaigns: a typed plan of (scenario, seed) episodes run in worker processes,
typed results in plan order.

Scenarios are names as ``load_scenario`` takes them; one may name a machine ("S-c@20t": the
lab file on the 20 t machine, docs/sim-api.md "Machines"), and the name is carried unchanged
into the workers and the results.

Seeds. Episode ``(scenario, seed)`` draws its scenario jitter with ``seed``
(``load_scenario(name, jitter_seed=seed)``) and seeds its sensor noise with ``seed``
(``run_episode(..., seeds=[seed])``), the convention of ``digfuzz run --seed`` and of the
published tables. Nothing else feeds an episode: each builds its own env (a fresh pybullet
client in the worker's process), controller and kernel state, so a result depends on
``(scenario, seed, ruleset, law)`` only, never on the worker count or the order episodes
ran in (tests/experiments/test_campaign.py holds this).

Workers. ``workers == 1`` runs in this process (no pool: the thing to debug with).
Otherwise a ``ProcessPoolExecutor`` with the "spawn" start method (jax runs threads, so a
fork after importing it is unsafe); each worker's initializer enables the persistent
compilation cache, imports pybullet once and compiles the ruleset (its first kernel step
too, where the jit compile happens), so the compile is paid once per worker at most, and
read from the disk cache after the first process ever to compile it.

This module imports neither jax nor pybullet at import time: a spawned worker imports it
to find its initializer.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field, fields

LAWS = ("impedance", "apf")
START_METHOD = "spawn"

Scalar = bool | int | float | str
_NAN = float("nan")  # every NaN metric is this object, so equal records compare equal


def default_workers() -> int:
    """CPUs this process may use (os.process_cpu_count on Python 3.13+)."""
    count = getattr(os, "process_cpu_count", None) or os.cpu_count
    return max(1, count() or 1)


@dataclass(frozen=True)
class Plan:
    """What to run: every scenario on every seed, with one ruleset and swing law.

    ``ruleset``: a rule file or a shipped name (None: the default, arm_digging).
    ``workers``: processes to run episodes in (1: in this process).
    ``compile_cache``: enable jax's persistent compilation cache in the workers
    (DIGFUZZ_NO_COMPILE_CACHE=1 still turns it off).
    """

    scenarios: tuple[str, ...]
    seeds: tuple[int, ...]
    ruleset: str | None = None
    law: str = "impedance"
    workers: int = 1
    compile_cache: bool = True

    def __post_init__(self):
        object.__setattr__(self, "scenarios", tuple(str(s) for s in self.scenarios))
        object.__setattr__(self, "seeds", tuple(int(s) for s in self.seeds))
        if not self.scenarios:
            raise ValueError("a plan needs at least one scenario")
        if not self.seeds:
            raise ValueError("a plan needs at least one seed")
        if self.law not in LAWS:
            raise ValueError(f"law must be one of {', '.join(LAWS)}, not {self.law!r}")
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
            raise ValueError(f"workers must be a positive integer, not {self.workers!r}")

    def episodes(self) -> tuple[tuple[str, int], ...]:
        """(scenario, seed) in plan order: scenario-major, seeds in the given order."""
        return tuple((name, seed) for name in self.scenarios for seed in self.seeds)


@dataclass(frozen=True)
class EpisodeResult:
    """One episode's verdict and cost. Equality ignores ``wall_seconds`` (the only field
    that depends on the machine); NaN metrics compare equal to NaN."""

    scenario: str
    seed: int
    ok: bool
    reason: str
    metrics: tuple[tuple[str, Scalar], ...]  # (name, value) in the verdict's order
    sim_seconds: float  # simulated time the episode ran
    wall_seconds: float = field(default=0.0, compare=False)  # build + run + judge

    def __post_init__(self):
        items = self.metrics.items() if isinstance(self.metrics, dict) else self.metrics
        object.__setattr__(self, "metrics", tuple((str(k), _scalar(v)) for k, v in items))
        object.__setattr__(self, "ok", bool(self.ok))
        object.__setattr__(self, "sim_seconds", float(self.sim_seconds))

    def __reduce__(self):  # rebuilt through __init__, so NaNs are canonical after unpickling
        return (type(self), tuple(getattr(self, f.name) for f in fields(self)))

    @property
    def metrics_dict(self) -> dict[str, Scalar]:
        return dict(self.metrics)

    def metric(self, key: str, default=None):
        return self.metrics_dict.get(key, default)

    def verdict(self):
        """The runtime's Verdict (what results_markdown and ``line()`` read)."""
        from .verdicts import Verdict

        return Verdict(self.scenario, self.ok, self.reason, self.metrics_dict)

    def line(self) -> str:
        return self.verdict().line()


@dataclass(frozen=True)
class CampaignResult:
    plan: Plan
    episodes: tuple[EpisodeResult, ...]  # plan order
    wall_seconds: float
    workers: int  # processes actually used (1: in-process)

    def by_scenario(self) -> dict[str, list[EpisodeResult]]:
        out: dict[str, list[EpisodeResult]] = {name: [] for name in self.plan.scenarios}
        for r in self.episodes:
            out[r.scenario].append(r)
        return out

    def verdicts(self) -> dict[str, list]:
        """{scenario: [Verdict per seed]} (the shape of the old serial ``campaign``)."""
        return {name: [r.verdict() for r in rs] for name, rs in self.by_scenario().items()}

    @property
    def ok(self) -> bool:
        return all(r.ok for r in self.episodes)


def _scalar(v):
    if hasattr(v, "item") and getattr(v, "size", 1) == 1:  # numpy scalars and 1-element arrays
        v = v.item()
    if isinstance(v, float) and math.isnan(v):
        return _NAN
    return v


# --- running ---------------------------------------------------------------------------


def run_campaign(plan: Plan, progress: Callable[[EpisodeResult], None] | None = None) -> CampaignResult:
    """Run every episode of ``plan``; ``progress(result)`` is called in this process as each
    finishes (completion order). Results come back in plan order.

    Raises what an episode raised (the remaining episodes are cancelled); a bad ruleset
    raises its DslError here, before any worker starts."""
    start = time.perf_counter()
    jobs = plan.episodes()
    workers = min(plan.workers, len(jobs))
    kernels = kernels_needed(plan.scenarios, plan.ruleset, load=workers > 1)
    init = (kernels, plan.compile_cache)
    results = run_jobs(run_episode, [(name, seed, plan.ruleset, plan.law) for name, seed in jobs],
                       init, workers, progress)
    return CampaignResult(plan, tuple(results), time.perf_counter() - start, workers)


def run_jobs(fn: Callable, jobs, init: tuple, workers: int, progress: Callable | None = None) -> list:
    """``fn(*job)`` for every job, in ``workers`` processes set up by ``init_worker(*init)``
    (1: in this process); results in job order, ``progress(result)`` called here as each
    finishes. Raises what a job raised, the remaining ones cancelled. ``fn`` must be a
    module-level function (it is pickled to the workers) that calls ``raise_worker_error()``."""
    results: list = [None] * len(jobs)
    if workers == 1:
        init_worker(*init)
        for i, job in enumerate(jobs):
            results[i] = fn(*job)
            if progress:
                progress(results[i])
        return results
    ctx = multiprocessing.get_context(START_METHOD)
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_pool_init,
                             initargs=init) as pool:
        pending = {pool.submit(fn, *job): i for i, job in enumerate(jobs)}
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    i = pending.pop(fut)
                    results[i] = fut.result()
                    if progress:
                        progress(results[i])
        except KeyboardInterrupt:  # the workers ignore it: stop their unfinished jobs now
            procs = list((getattr(pool, "_processes", None) or {}).values())
            for proc in procs:
                proc.terminate()
            pool.shutdown(wait=True, cancel_futures=True)
            for proc in procs:  # gone before the command returns, not a moment after
                proc.join(timeout=2.0)
            raise
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return results


def raise_worker_error() -> None:
    """Raise what this worker's initialisation raised, if anything (the first job reports it)."""
    if "error" in _WORKER:
        raise _WORKER["error"]


def kernels_needed(scenarios, ruleset: str | None, load: bool) -> tuple[tuple[str, str], ...]:
    """(rule file, machine) of every digging scenario, failing early in this process on an
    unknown scenario or (``load``: before a pool starts) a rule file that does not check
    against its machine's profile (DslError with positioned diagnostics)."""
    from ..sim.scenarios import load_scenario
    from .episode import ruleset_path

    out: list[tuple[str, str]] = []
    for name in scenarios:
        scenario = load_scenario(name)
        machine = scenario.env_config.machine
        pair = (str(ruleset_path(ruleset, machine)), machine)
        if scenario.dig is not None and pair not in out:
            out.append(pair)
    if load:
        from ..dsl import load as load_ruleset

        for path, machine in out:
            load_ruleset(path, machine=machine)  # no jax needed
    return tuple(out)


_WORKER: dict = {}  # what this process's initialisation found (cache dir, seconds, error)


def init_worker(kernels: tuple[tuple[str, str], ...], compile_cache: bool = True) -> float:
    """Get a process ready for episodes: compile cache, pybullet, each (rule file, machine)
    of ``kernels`` checked, compiled and jit-compiled. Returns the seconds it took."""
    start = time.perf_counter()
    if compile_cache:
        from .cache import enable_compile_cache

        _WORKER["cache_dir"] = enable_compile_cache()
    from ..sim.__main__ import import_pybullet_quietly

    import_pybullet_quietly()
    for path, machine in kernels:
        warm_kernel(path, machine)
    _WORKER["setup_seconds"] = time.perf_counter() - start
    return _WORKER["setup_seconds"]


def _pool_init(*args) -> None:
    """A pool's initializer: an exception is kept and raised by the worker's episodes (one
    raised here would only break the pool and lose the message). A worker runs one
    episode at a time, so its kernel calls run inline rather than on jax's dispatch thread
    (benchmarks/README.md, "Closed loop": about half the call's cost); set before jax loads."""
    os.environ.setdefault("JAX_CPU_ENABLE_ASYNC_DISPATCH", "false")
    # Ctrl-C reaches the whole process group: the parent stops the workers (run_jobs), keeps
    # what finished and says so, so a worker prints no traceback of its own
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        init_worker(*args)
    except BaseException as exc:  # noqa: BLE001 - re-raised by run_episode
        _WORKER["error"] = exc


def warm_kernel(ruleset: str, machine: str = "lab"):
    """Compile the ruleset (cached per process by episode.compiled) and its one-row tick,
    the path the digging controller steps (with the rule trace the loop records), so the
    jit compile (or its read from the disk cache) happens here rather than in the first
    episode."""
    from .episode import compiled

    _, kernel = compiled(ruleset, machine)
    kernel.tick(1, rules=True).warm()
    return kernel


def run_episode(name: str, seed: int, ruleset: str | None = None, law: str = "impedance") -> EpisodeResult:
    """One closed-loop episode in this process (what a worker runs)."""
    raise_worker_error()
    from ..runtime.loop import run_episode as loop
    from ..sim.env import Command
    from .episode import prepare
    from .verdicts import judge

    start = time.perf_counter()
    env, ctl, loop_cfg, ctx, _ = prepare(name, seed, ruleset, law)
    try:
        episode = loop([env], ctl, Command, cfg=loop_cfg, seeds=[seed])
    finally:
        env.close()
    v = judge(episode, ctx)
    sim_seconds = round(len(episode.ticks) * loop_cfg.dt, 9)  # ticks x control period
    return EpisodeResult(name, seed, v.ok, v.reason, v.metrics, sim_seconds, time.perf_counter() - start)
