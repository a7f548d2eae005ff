"""What an import may be told that the source file leaves open."""

from __future__ import annotations

from dataclasses import dataclass

from ..dsl import ast

MIDPOINT = "midpoint"


@dataclass(frozen=True)
class ImportOptions:
    """`nan_default`: what an output whose file says `default: nan` (no value when no rule
    fires) takes instead: a number in its universe, "hold" or "midpoint". None: digfuzz's
    own `default nan` (NaN where no rule fired, with the no_rule_fired status bit)."""

    nan_default: float | str | None = None


def resolve_default(options: ImportOptions, universe: ast.Range) -> float | str:
    choice = options.nan_default
    if choice is None:
        return ast.NAN
    if choice == MIDPOINT:
        return (universe.lo + universe.hi) / 2
    if choice == ast.HOLD:
        return ast.HOLD
    return float(choice)
