"""The representative episodes a report draws: one closed-loop run per scenario (re-run from
its ``EpisodeSpec`` unless the caller already has it), and each rule's firing statistics
over the digging ticks of those runs.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ...runtime import cycle
from ...sim.scenarios import split_name
from ..episode import Run, compiled, ruleset_path, run_one
from ..spec import DEFAULT_MACHINE
from .data import EpisodeSpec

STRONG_DEGREE = 0.5  # a rule at or above this degree dominates its conclusion's min-max set


@dataclass(frozen=True)
class Shown:
    """A scenario's representative episode: the spec it was run from and the run."""

    spec: EpisodeSpec
    run: Run
    rerun: bool = True  # run for the report; False: the run that made the file's row


def representatives(specs, runs=(), ruleset: str | None = None, progress=None,
                    machine: str | None = None) -> tuple[Shown, ...]:
    """Each spec's episode: the one of ``runs`` with its (scenario, seed), else run in closed
    loop now (with ``ruleset`` in place of the spec's where given, on ``machine``'s scenarios
    only where one is named: another machine's dig with their own; ``progress(run)`` after)."""
    have = {(run.ctx.name, run.seed): run for run in runs}
    shown = []
    for spec in specs:
        run = have.get((spec.scenario, spec.seed))
        if run is not None:
            shown.append(Shown(spec, run, rerun=False))
            continue
        mine = machine is None or (split_name(spec.scenario)[1] or DEFAULT_MACHINE) == machine
        run = run_one(spec.scenario, spec.seed, (ruleset if mine else None) or spec.ruleset or None, spec.law)
        if progress:
            progress(run)
        shown.append(Shown(spec, run))
    return tuple(shown)


def ruleset_file(shown: Shown):
    """The rule file the run dug with (or would have: a transport scenario runs none)."""
    return ruleset_path(shown.run.ruleset, shown.run.scenario.env_config.machine)


def ruleset_of(shown: Shown):
    """The checked ruleset (AST) the run dug with; None for a transport scenario."""
    if shown.run.ctx.planned is None:
        return None
    return compiled(str(ruleset_file(shown)), shown.run.scenario.env_config.machine)[0]


@dataclass(frozen=True)
class RuleStats:
    """One rule over the digging ticks of every representative dig episode: the share of
    ticks it fired (degree > 0) and fired strongly (>= STRONG_DEGREE), its peak degree, and
    the scenarios where it fired."""

    label: str
    index: int
    ticks: int
    share_fired: float
    share_strong: float
    peak: float
    scenarios: tuple[str, ...]


def digging_degrees(run: Run) -> np.ndarray:
    """(T_dig, n_rules) rule degrees of row 0 over the ticks in the DIG phase."""
    a = run.episode.arrays()
    if "dig_rules" not in a:
        return np.zeros((0, 0), np.float32)
    return a["dig_rules"][a["phase"][:, 0] == cycle.DIG, 0, :]


def rule_stats(labels, shown) -> tuple[RuleStats, ...]:
    """Statistics of each rule (``labels`` in rule order) over the dig episodes in ``shown``."""
    per = [(s.spec.scenario, digging_degrees(s.run)) for s in shown]
    per = [(name, d) for name, d in per if d.shape[1] == len(labels) and len(d)]
    stats = []
    for k, label in enumerate(labels):
        cols = [(name, d[:, k]) for name, d in per]
        ticks = sum(len(c) for _, c in cols)
        fired = sum(int(np.count_nonzero(c > 0)) for _, c in cols)
        strong = sum(int(np.count_nonzero(c >= STRONG_DEGREE)) for _, c in cols)
        peak = max((float(c.max()) for _, c in cols), default=0.0)
        where = tuple(name for name, c in cols if np.any(c > 0))
        stats.append(RuleStats(label, k, ticks, fired / ticks if ticks else 0.0,
                               strong / ticks if ticks else 0.0, peak, where))
    return tuple(stats)


def kernel_inputs(run: Run, kernel, window: int, mean: bool) -> np.ndarray:
    """(T, n_inputs) universe values the rules read at each tick of row 0, rebuilt from the
    recorded observations through the runtime's own sensor binding (Δp: ``window``, ``mean``
    as the digging controller forms it)."""
    from ...contract import load_profile
    from ...runtime.controller import Obs
    from ...runtime.kernel_io import KernelIo
    from ..plots import pressure_change

    a = run.episode.arrays()
    obs = Obs(**{f.name: a[f.name][:, 0] for f in fields(Obs)})
    io = KernelIo.build(kernel, load_profile(run.scenario.env_config.machine), fast=False)
    return io.inputs(obs, pressure_change(obs.p_head, window, mean))


def typical_inputs(shown, kernel, window: int, mean: bool) -> tuple[tuple[str, float], ...]:
    """Each input's median over the digging ticks of the dig episodes in ``shown``."""
    rows = [kernel_inputs(s.run, kernel, window, mean)[s.run.episode.arrays()["phase"][:, 0] == cycle.DIG]
            for s in shown if s.run.ctx.planned is not None]
    rows = [r for r in rows if len(r)]
    if not rows:
        return ()
    medians = np.median(np.concatenate(rows), axis=0)
    return tuple((name, float(v)) for name, v in zip(kernel.input_names, medians))
