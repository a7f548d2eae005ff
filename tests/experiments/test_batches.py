"""A campaign's runs in batches (runner.batch_groups, runner.run_specs): one scenario,
variation, ruleset and law per batch, and each row's result its run's alone."""

from __future__ import annotations

from digfuzz.experiments.backends import rows_for
from digfuzz.experiments.batch import BATCH_ROWS
from digfuzz.experiments.runner import batch_groups, run_spec, run_specs
from digfuzz.experiments.spec import RunSpec


def _spec(scenario="T-1", seed=0, variation="none"):
    return RunSpec("e", scenario, seed, "arm_digging", "impedance", variation)


def test_batches_hold_consecutive_runs_of_one_kind_at_most_rows_long():
    runs = [_spec(seed=s) for s in range(5)] + [_spec("T-2", 0), _spec("T-2", 1, "noise-x2")]
    groups = batch_groups(runs, 2)
    assert [[(r.scenario, r.seed, r.variation) for r in g] for g in groups] == [
        [("T-1", 0, "none"), ("T-1", 1, "none")], [("T-1", 2, "none"), ("T-1", 3, "none")],
        [("T-1", 4, "none")], [("T-2", 0, "none")], [("T-2", 1, "noise-x2")]]
    assert [r for g in groups for r in g] == runs  # nothing lost, nothing reordered


def test_rows_per_batch_leave_no_worker_idle():
    assert rows_for(8, 2) == 4
    assert rows_for(1000, 2) == BATCH_ROWS
    assert rows_for(1000, 2, batch_rows=8) == 8
    assert rows_for(1, 4) == 1


def test_a_varied_batch_gives_each_run_its_result_alone():
    group = (_spec(seed=2, variation="noise-x2"), _spec(seed=6, variation="noise-x2"))
    assert run_specs(group) == tuple(run_spec(s) for s in group)
