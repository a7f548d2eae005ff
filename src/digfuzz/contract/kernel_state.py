"""The kernel's state and trace as typed pytrees, one definition for every kernel form.

The compiled `Kernel`, a standalone module written by `digfuzz compile` and a loaded export
artifact all take and return these. They are NamedTuples, so jax treats them as pytrees
(`jax.jit`, `vmap`, `tree.map` see through them) and a standalone module needs no digfuzz to
read them: this file imports nothing beyond the standard library and is copied verbatim into
standalone modules (compiler/module.py, CORE_FILES).

Every array has one row per batch row. Shapes for a batch of N rows:

| State field | shape | dtype | meaning (docs/semantics.md) |
|---|---|---|---|
| counts | (N, n_counters) | int32 | each counter's count (§6) |
| prev | (N, n_counters) | kernel's | the counted rule's stored strength, its armed flag (§6) |
| since | (N, n_counters) | int32 | ticks since the counter last counted (saturating) |
| hold | (N, n_outputs) | kernel's | each output's last value, for `default hold` (§1.1) |

| Trace field | shape | dtype | meaning |
|---|---|---|---|
| rules | (N, n_rules) | kernel's | each rule's firing strength after its weight and activation |
| facts | (N, n_facts) | kernel's | each fact's degree |
| events | (N, n_events) | bool | each event raised this tick |
| counters | (N, n_counters) | int32 | each counter after this tick |
| status | (N, n_outputs) | int32 | status bits per output (compiler.status: 1 no rule fired, 2 sensor fault, 4 clamped) |
| sets | dict or None | | with `trace_sets` only: output -> SampledSet |
"""

from __future__ import annotations

from typing import Any, NamedTuple

# the fields that hold int32 whatever the kernel's dtype
INT_STATE = ("counts", "since")


class State(NamedTuple):
    """What a kernel carries from one tick to the next (table above)."""

    counts: Any
    prev: Any
    since: Any
    hold: Any


class SampledSet(NamedTuple):
    """An output's aggregated fuzzy set sampled on a grid: mu (N, G) over grid (G,)."""

    mu: Any
    grid: Any


class Trace(NamedTuple):
    """What a traced tick reports beside its outputs (table above)."""

    rules: Any
    facts: Any
    events: Any
    counters: Any
    status: Any
    sets: Any = None
