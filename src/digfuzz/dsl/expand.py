"""Materialise term sets: every variable gets its concrete terms, `uses` is resolved.

The compiler and the reference interpreter both consume an *expanded* ruleset, so
neither needs to know about term sets or uniform partitions. Expects a checked
ruleset (unknown term-set names are the checker's business, not ours).
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

from .ast import InputVar, OutputVar, Range, RuleSet, Term, TermSet, UniformPartition


def uniform_terms(partition: UniformPartition, universe: Range) -> tuple[Term, ...]:
    """N triangles with evenly spaced peaks; the outer two are shoulders (docs/semantics.md §2).
    Variables sharing a partition and a universe share the (immutable) terms: 1000 inputs
    using one 1000-label set build 1000 terms, not 10^6."""
    lo, hi = universe.lo, universe.hi
    return _uniform_terms(partition, lo, hi, math.copysign(1, lo), math.copysign(1, hi))


@functools.lru_cache(maxsize=256)
def _uniform_terms(partition: UniformPartition, lo: float, hi: float, *signs) -> tuple[Term, ...]:
    # signs: 0.0 == -0.0 as keys, yet the terms keep the bound as written
    labels = partition.labels
    n = len(labels)
    step = (hi - lo) / (n - 1)
    peaks = [lo + k * step for k in range(n)]
    peaks[-1] = hi  # exact end point, whatever the rounding of lo + (n-1)*step
    terms = []
    for k, label in enumerate(labels):
        a = peaks[k - 1] if k > 0 else lo
        c = peaks[k + 1] if k < n - 1 else hi
        terms.append(Term(label, "triangle", (a, peaks[k], c), partition.span))
    return tuple(terms)


def termset_terms(termset: TermSet, universe: Range) -> tuple[Term, ...]:
    own = uniform_terms(termset.partition, universe) if termset.partition else ()
    return own + termset.terms


def expand_variable(var: InputVar | OutputVar, termsets: dict[str, TermSet]):
    shared: tuple[Term, ...] = ()
    for name in var.uses:
        shared += termset_terms(termsets[name], var.universe)
    return replace(var, uses=(), terms=shared + var.terms)


def expand(ruleset: RuleSet) -> RuleSet:
    termsets = {ts.name: ts for ts in ruleset.termsets}
    return replace(
        ruleset,
        includes=(),
        termsets=(),
        inputs=tuple(expand_variable(v, termsets) for v in ruleset.inputs),
        outputs=tuple(expand_variable(v, termsets) for v in ruleset.outputs),
    )
