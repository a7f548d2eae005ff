"""Where runs execute. ``Local``: campaign.run_jobs, this machine's worker processes (1: in
this process). ``Ray``: tasks on a Ray cluster (``address``) or a local Ray instance started
for the campaign. Both call runner.run_specs in a process set up once by
campaign.init_worker, and hand each result back as it finishes; a run's result depends on its
RunSpec alone, so every backend gives the same rows.

Both run batches of runs (runner.batch_groups, runner.run_specs: the seeds of one scenario
stepped together, each row its run alone), so a batch is the unit of work and of a result's
arrival.

Ray is an optional extra (``pip install 'digfuzz[ray]'``); on a cluster every node needs
digfuzz installed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from . import campaign as cp
from .batch import BATCH_ROWS
from .runner import RunResult, batch_groups, run_specs, worker_init
from .spec import SpecError

BACKENDS = ("local", "ray")
RAY_EXTRA = "ray"


@dataclass(frozen=True)
class Local:
    """``workers`` processes on this machine (1: in this process); ``compile_cache``: enable
    jax's persistent compilation cache in them (DIGFUZZ_NO_COMPILE_CACHE=1 still turns it off)."""

    workers: int
    compile_cache: bool = True
    batch_rows: int = BATCH_ROWS  # runs stepped together in one process (1: one run per job)

    def run(self, runs, finished: Callable[[RunResult], None]) -> int:
        groups = batch_groups(runs, rows_for(len(runs), self.workers, self.batch_rows))
        workers = min(self.workers, len(groups))
        init = worker_init(runs, load=workers > 1, compile_cache=self.compile_cache)
        cp.run_jobs(run_specs, [(g,) for g in groups], init, workers,
                    lambda results: _each(results, finished))
        return workers


@dataclass(frozen=True)
class Ray:
    """Ray tasks, at most ``workers`` in flight (None: one per CPU Ray reports);
    ``address``: a running cluster ("auto", "ray://host:10001"), None: start a local
    instance for this campaign and stop it after."""

    workers: int | None = None
    address: str | None = None
    batch_rows: int = BATCH_ROWS  # runs stepped together in one task (1: one run per task)

    def run(self, runs, finished: Callable[[RunResult], None]) -> int:
        ray = import_ray()
        init = worker_init(runs, load=True)
        started = not ray.is_initialized()
        if started:
            ray.init(address=self.address, include_dashboard=False, log_to_driver=False,
                     **({} if self.address or not self.workers else {"num_cpus": self.workers}))
        try:
            task = ray.remote(num_cpus=1, max_retries=0)(_ray_run)
            limit = self.workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
            return _drain(ray, task, init, batch_groups(runs, rows_for(len(runs), limit, self.batch_rows)), limit,
                          finished)
        finally:
            if started:
                ray.shutdown()


def _drain(ray, task, init, groups, limit: int, finished) -> int:
    """Keep ``limit`` tasks (one batch each) in flight; results handed back in completion order."""
    pending, queue = [], list(reversed(groups))
    while queue or pending:
        while queue and len(pending) < limit:
            pending.append(task.remote(init, queue.pop()))
        done, pending = ray.wait(pending, num_returns=1)
        _each(ray.get(done[0]), finished)
    return limit


def rows_for(runs: int, workers: int, batch_rows: int = BATCH_ROWS) -> int:
    """Rows per batch: ``batch_rows``, fewer where that would leave a worker idle (8 runs on
    2 workers: two batches of 4)."""
    return max(1, min(batch_rows, -(-runs // max(1, workers))))


def _each(results, finished: Callable[[RunResult], None]) -> None:
    for result in results:
        finished(result)


def _ray_run(init: tuple, group) -> tuple[RunResult, ...]:
    """A Ray task: set its worker process up once (as a pool's initializer would), then run."""
    if not cp._WORKER.get("ready"):
        cp._pool_init(*init)
        cp._WORKER["ready"] = True
    return run_specs(group)


def import_ray():
    try:
        import ray
    except ImportError:
        raise SpecError(f"--backend ray needs ray: pip install 'digfuzz[{RAY_EXTRA}]'") from None
    return ray


def backend(name: str, workers: int | None = None, address: str | None = None,
            batch_rows: int = BATCH_ROWS):
    """The backend ``name`` with ``workers`` runs at once (None: one per CPU of this machine,
    or of the Ray cluster), stepping up to ``batch_rows`` runs together in one process."""
    if batch_rows < 1:
        raise SpecError(f"a batch needs at least one run, not {batch_rows}")
    if name == "local":
        if address is not None:
            raise SpecError("--address is for --backend ray")
        return Local(workers or cp.default_workers(), batch_rows=batch_rows)
    if name == "ray":
        import_ray()
        return Ray(workers, address, batch_rows)
    raise SpecError(f"unknown backend {name!r}; known: {', '.join(BACKENDS)}")
