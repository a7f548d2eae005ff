"""One ``RunSpec`` run and judged (``run_spec``, what a worker of any backend calls), and an
``Experiment`` run on a backend with its rows made durable as they finish
(``run_experiment``).

A baseline run is judged by its scenario's criterion (``verdicts.judge``). A varied digging
run is judged by the decision it took (``decisions.judge_decision``): ``ok`` says whether that
decision is one the case allows, ``reason`` is the scenario's own criterion, and the metrics
add ``decision``, ``allowed_decisions`` and ``stone_on_cut``. A varied transport run is judged
by its own criterion. This module imports neither jax nor pybullet at import time.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from datetime import UTC, datetime

from . import campaign as cp
from .spec import BASELINE, Experiment, RunSpec

Scalar = cp.Scalar


@dataclass(frozen=True)
class RunResult:
    """A run's verdict, cost and what identifies its inputs. Equality ignores
    ``wall_seconds`` and ``finished_at`` (the fields that depend on the machine and the
    clock); NaN metrics compare equal to NaN."""

    spec: RunSpec
    ok: bool
    reason: str
    metrics: tuple[tuple[str, Scalar], ...]  # (name, value) in the verdict's order
    sim_seconds: float
    config_hash: str  # sha256 of the RunSpec and the scenario config the run used
    wall_seconds: float = field(default=0.0, compare=False)
    finished_at: datetime = field(default_factory=lambda: datetime.now(UTC), compare=False)

    def __post_init__(self):
        items = self.metrics.items() if isinstance(self.metrics, dict) else self.metrics
        object.__setattr__(self, "metrics", tuple((str(k), cp._scalar(v)) for k, v in items))
        object.__setattr__(self, "ok", bool(self.ok))
        object.__setattr__(self, "sim_seconds", float(self.sim_seconds))

    def __reduce__(self):  # rebuilt through __init__, so NaNs are canonical after unpickling
        return (type(self), tuple(getattr(self, f.name) for f in fields(self)))

    def line(self) -> str:
        s = self.spec
        varied = "" if s.variation == BASELINE else f" [{s.variation}]"
        m = dict(self.metrics)
        took = f"took {m['decision']} (allowed: {m['allowed_decisions']}); " if "decision" in m else ""
        return (f"{s.scenario}{varied} seed {s.seed}: {'PASS' if self.ok else 'FAIL'} - "
                f"{took}{self.reason}  [{self.wall_seconds:.1f} s]")


def config_hash(spec: RunSpec, scenario) -> str:
    """The run's inputs: its spec and the (jittered, varied) scenario config it ran; the
    dataclasses' reprs are deterministic (no addresses, sorted nothing)."""
    return hashlib.sha256(f"{spec!r}\n{scenario!r}".encode()).hexdigest()


def run_spec(spec: RunSpec) -> RunResult:
    """One closed-loop episode of ``spec`` in this process."""
    cp.raise_worker_error()
    from ..runtime.loop import run_episode as loop
    from ..sim.env import Command
    from .episode import prepare_scenario

    start = time.perf_counter()
    scenario = spec_scenario(spec)
    env, ctl, loop_cfg, ctx = prepare_scenario(scenario, spec.ruleset, spec.law)
    try:
        episode = loop([env], ctl, Command, cfg=loop_cfg, seeds=[spec.seed])
    finally:
        env.close()
    sim_seconds = round(len(episode.ticks) * loop_cfg.dt, 9)  # ticks x control period
    return judged(spec, scenario, episode, ctx, sim_seconds, time.perf_counter() - start)


def run_specs(specs: tuple[RunSpec, ...]) -> tuple[RunResult, ...]:
    """The runs of one batch (``batch_groups``: one scenario, variation, ruleset and law,
    several seeds) stepped together in this process (experiments.batch), what every
    backend's worker runs; each result equals ``run_spec``'s for its spec. A batch whose
    rows' controllers differ beyond their plans (a variation that moves one) runs one
    after another."""
    cp.raise_worker_error()
    from .batch import run_scenarios

    start = time.perf_counter()
    scenarios = [spec_scenario(s) for s in specs]
    first = specs[0]
    try:
        rows = run_scenarios(scenarios, [s.seed for s in specs], first.ruleset, first.law)
    except ValueError as exc:
        if "one batch needs one" not in str(exc):
            raise
        return tuple(run_spec(s) for s in specs)
    share = (time.perf_counter() - start) / len(specs)  # each row's part of the batch's wall time
    return tuple(judged(spec, scenario, row.episode, row.ctx, row.sim_seconds, share)
                 for spec, scenario, row in zip(specs, scenarios, rows))


def spec_scenario(spec: RunSpec):
    """The scenario ``spec`` runs: jittered by its seed, its variation applied."""
    from ..sim.scenarios import load_scenario
    from .variations import get_variation

    scenario = load_scenario(spec.scenario, jitter_seed=spec.seed)
    return scenario if spec.variation == BASELINE else get_variation(spec.variation).apply(scenario)


def judged(spec: RunSpec, scenario, episode, ctx, sim_seconds: float, wall: float) -> RunResult:
    """The result of ``spec``'s episode (module docstring: how each kind of run is judged)."""
    from .verdicts import judge

    start = time.perf_counter()
    verdict = judge(episode, ctx)
    ok, metrics = verdict.ok, dict(verdict.metrics)
    if spec.variation != BASELINE and ctx.planned is not None:
        from .decisions import judge_decision
        from .variations import get_variation

        d = judge_decision(episode, ctx, spec.seed, get_variation(spec.variation))
        ok = d.ok
        metrics.update(decision=d.taken or "none", allowed_decisions=", ".join(d.allowed),
                       stone_on_cut=d.stone_on_cut)
    return RunResult(spec, ok, verdict.reason, metrics, sim_seconds, config_hash(spec, scenario),
                     wall + time.perf_counter() - start)


def batch_groups(runs, rows: int) -> list[tuple[RunSpec, ...]]:
    """``runs`` in order, cut into batches of at most ``rows`` consecutive runs of one
    scenario, variation, ruleset and law."""
    def key(run: RunSpec):
        return run.experiment, run.scenario, run.variation, run.ruleset, run.law

    out: list[list[RunSpec]] = []
    for run in runs:
        if out and len(out[-1]) < rows and key(out[-1][0]) == key(run):
            out[-1].append(run)
        else:
            out.append([run])
    return [tuple(g) for g in out]


def worker_init(runs: tuple[RunSpec, ...], load: bool, compile_cache: bool = True) -> tuple:
    """``init_worker``'s arguments for these runs: every (rule file, machine) a digging
    scenario needs, checked here first (``load``: before any worker starts), and whether to
    enable the persistent compilation cache."""
    pairs: list[tuple[str, str]] = []
    for ruleset in sorted({r.ruleset for r in runs}):
        for pair in cp.kernels_needed(sorted({r.scenario for r in runs if r.ruleset == ruleset}),
                                      ruleset, load):
            if pair not in pairs:
                pairs.append(pair)
    return (tuple(pairs), compile_cache)


@dataclass(frozen=True)
class Outcome:
    """What ``run_experiment`` did: ``skipped`` runs were in the results already."""

    experiment: Experiment
    ran: int
    skipped: int
    wall_seconds: float
    workers: int


def run_experiment(experiment: Experiment, store, backend, progress: Callable[[RunResult], None] | None = None
                   ) -> Outcome:
    """Run every run of ``experiment`` that ``store`` (results.ResultsStore) lacks on
    ``backend`` (backends.Local or backends.Ray), handing each result to the store as it
    finishes (durable within its flush interval), then merge the store's file."""
    start = time.perf_counter()
    done = store.done_keys()
    todo = tuple(r for r in experiment.runs() if r.run_key not in done)

    def finished(result: RunResult) -> None:
        store.add(result)
        if progress:
            progress(result)

    workers = 0
    try:
        if todo:
            workers = backend.run(todo, finished)
    finally:
        store.flush()
    store.merge(experiment.runs())
    return Outcome(experiment, len(todo), len(experiment.runs()) - len(todo),
                   time.perf_counter() - start, workers)
