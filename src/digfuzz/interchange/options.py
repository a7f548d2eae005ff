"""What an import may be told that the source file leaves open."""

from __future__ import annotations

from dataclasses import dataclass

from ..dsl import ast
from ..span import Span
from .common import fail

MIDPOINT = "midpoint"


@dataclass(frozen=True)
class ImportOptions:
    """`nan_default`: what an output whose file says `default: nan` (no value when no rule
    fires) takes instead: a number in its universe, "hold" or "midpoint". None: such a file
    is refused, since digfuzz outputs are always numbers (its no_rule_fired status bit says
    when no rule fired)."""

    nan_default: float | str | None = None


def resolve_default(options: ImportOptions, universe: ast.Range, span: Span,
                    source: str | None) -> float | str:
    choice = options.nan_default
    if choice is None:
        raise fail("nan-default", "default nan: a digfuzz output always has a number (the "
                   "no_rule_fired status bit tells when no rule fired)", span,
                   "choose one with --nan-default NUMBER|hold|midpoint", source)
    if choice == MIDPOINT:
        return (universe.lo + universe.hi) / 2
    if choice == ast.HOLD:
        return ast.HOLD
    return float(choice)
