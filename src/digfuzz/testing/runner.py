"""Run every property of a file both ways: the search (hypothesis) and the sweep (grid)."""

from __future__ import annotations

import fnmatch
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..dsl import ast
from ..dsl.format import expect as expect_text
from .checks import Check
from .differential import DifferentialResult, differential
from .probe import Probe
from .search import DEFAULT_EXAMPLES, SearchResult, search
from .sweep import DEFAULT_POINTS, SweepResult, sweep


@dataclass
class PropertyResult:
    name: str
    kind: str
    text: str
    line: int
    file: str
    search: SearchResult | None
    sweep: SweepResult | None

    @property
    def passed(self) -> bool:
        return all(r.passed for r in (self.search, self.sweep) if r is not None)


@dataclass
class FileResult:
    path: str
    ruleset: str
    properties: list[PropertyResult] = field(default_factory=list)
    differential: DifferentialResult | None = None
    seconds: float = 0.0

    @property
    def passed(self) -> bool:
        ok = all(p.passed for p in self.properties)
        return ok and (self.differential is None or self.differential.passed)


def load_properties(path) -> ast.RuleSet:
    """A checked ruleset with its properties: a ruleset file with `expect` lines, or a
    property file (`properties for "FILE"`) merged with its ruleset."""
    from ..dsl import load

    return load(path)


def select(ruleset: ast.RuleSet, pattern: str | None) -> list[int]:
    """Indices of the properties whose label matches the glob `pattern` (None: all)."""
    return [k for k, e in enumerate(ruleset.expects)
            if pattern is None or fnmatch.fnmatchcase(e.label, pattern)
            or (e.name is None and pattern == str(e.span.line))]


def run_ruleset(ruleset: ast.RuleSet, path: str = "<ruleset>", *, examples: int = DEFAULT_EXAMPLES,
                points: int = DEFAULT_POINTS, seed: int = 0, pattern: str | None = None,
                methods: tuple[str, ...] = ("search", "sweep"), with_differential: bool = False,
                probe: Probe | None = None, indices: list[int] | None = None) -> FileResult:
    t0 = time.perf_counter()
    result = FileResult(str(path), ruleset.name)
    chosen = select(ruleset, pattern) if indices is None else indices
    if chosen:
        probe = probe or Probe(ruleset)
        for k in chosen:
            check = Check(probe, k)
            e = check.expect
            result.properties.append(PropertyResult(
                e.label, e.kind, expect_text(e), e.span.line, e.span.file,
                search(check, examples, seed) if "search" in methods else None,
                sweep(check, points, seed) if "sweep" in methods else None))
    if with_differential:
        result.differential = differential(ruleset, seed=seed)
    result.seconds = time.perf_counter() - t0
    return result


def run_file(path, **options) -> FileResult:
    return run_ruleset(load_properties(path), str(Path(path)), **options)
