"""Importer side: the foreign file's operator choices as one digfuzz `operators` list.

digfuzz has one `and`, `or`, `implication` and `aggregation` per ruleset; the formats set
them per rule block (FLL, FCL) or per output (FLL's aggregation, FCL's ACCU). Choices that
agree map exactly; choices that differ are an error at the second one.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..dsl import ast
from ..dsl.vocabulary import (
    MAMDANI_DEFUZZIFIERS, OPERATOR_KEYS, SHAPES, SUGENO_AGGREGATION, SUGENO_DEFUZZIFIERS,
)
from ..span import NO_SPAN, Span
from .common import fail


@dataclass(frozen=True)
class Choice:
    """One operator choice of the source file: a digfuzz name, or None where it says none."""

    value: str | int | None
    span: Span = NO_SPAN


def is_sugeno(terms: tuple[ast.Term, ...]) -> bool:
    return bool(terms) and all(SHAPES[t.shape].kind == "sugeno" or t.shape == "singleton"
                               for t in terms)


def kind_default(sugeno: bool) -> str:
    """The defuzzifier an output of that kind takes when neither it nor the ruleset names one."""
    return SUGENO_DEFUZZIFIERS[0] if sugeno else MAMDANI_DEFUZZIFIERS[0]


def agreed(key: str, choices: list[Choice], what: str) -> Choice | None:
    """The one value all choices that say something agree on (None if none says anything)."""
    said = [c for c in choices if c.value is not None]
    for c in said[1:]:
        if c.value != said[0].value:
            raise fail("unsupported-operators", f"{what} {c.value} differs from {said[0].value} "
                       f"(line {said[0].span.line}): digfuzz has one '{key}' per ruleset", c.span)
    return said[0] if said else None


def aggregation_setting(mamdani: list[Choice], sugeno: list[Choice]) -> Choice | None:
    """The ruleset's `aggregation`: left out where Mamdani outputs take max and Sugeno outputs
    add (the defaults); otherwise the one written value both kinds then use."""
    m = agreed("aggregation", mamdani, "the aggregation")
    s = agreed("aggregation", [c for c in sugeno if c.value != SUGENO_AGGREGATION], "the aggregation")
    if s is None:  # Sugeno outputs add, as digfuzz's default does
        if m is None or m.value == OPERATOR_KEYS["aggregation"][1]:
            return None
        if not sugeno or m.value == SUGENO_AGGREGATION:
            return m
        raise fail("unsupported-operators", f"the Mamdani aggregation {m.value} and the Sugeno "
                   "sum cannot both be written: digfuzz has one aggregation per ruleset", m.span)
    if m is not None and m.value != s.value:
        raise fail("unsupported-operators", f"the Sugeno aggregation {s.value} differs from the "
                   f"Mamdani aggregation {m.value} (line {m.span.line}): digfuzz has one "
                   "aggregation per ruleset", s.span)
    return s


def operator_settings(conj: list[Choice], disj: list[Choice], impl: list[Choice],
                      mamdani_agg: list[Choice], sugeno_agg: list[Choice],
                      resolution: list[Choice], defuzzifier: Choice | None = None
                      ) -> tuple[ast.OperatorSetting, ...]:
    out = []
    for key, choices, what in (("and", conj, "the conjunction"), ("or", disj, "the disjunction"),
                               ("implication", impl, "the implication")):
        c = agreed(key, choices, what)
        if c is not None:
            out.append(ast.OperatorSetting(key, c.value, c.span))
    agg = aggregation_setting(mamdani_agg, sugeno_agg)
    if agg is not None:
        out.append(ast.OperatorSetting("aggregation", agg.value, agg.span))
    if defuzzifier is not None:
        out.append(ast.OperatorSetting("defuzzifier", defuzzifier.value, defuzzifier.span))
    res = agreed("resolution", resolution, "the resolution")
    if res is not None:
        out.append(ast.OperatorSetting("resolution", int(res.value), res.span))
    return tuple(out)
