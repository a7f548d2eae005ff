"""Importer side: the foreign file's operator choices as one digfuzz `operators` list.

digfuzz has one `and`, `or`, `implication` and `aggregation` per ruleset; the formats set
them per rule block (FLL, FCL) or per output (FLL's aggregation, FCL's ACCU). Choices that
agree map exactly; choices that differ are an error at the second one. And what a file
allows that digfuzz spells otherwise (two terms of one name, an empty Sugeno range) comes in
as the same numbers, with a note for the import's header and warnings.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..dsl import ast
from ..dsl.vocabulary import (
    MAMDANI_DEFUZZIFIERS, OPERATOR_KEYS, SHAPES, SUGENO_AGGREGATION, SUGENO_DEFUZZIFIERS,
)
from ..errors import Diagnostic
from ..span import NO_SPAN, Span
from .common import fail, spell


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


# --- what a foreign file allows that digfuzz spells differently ------------------------------

def distinct_terms(terms: tuple[ast.Term, ...], var: str, notes: list[Diagnostic],
                   by_name: bool = True) -> tuple[ast.Term, ...]:
    """Terms that share a name come in renamed but one, with a note. fuzzylite's rules find
    a term by name in a table where the last of a name wins (juggler names all nine of its
    output's terms out1mf, and its recorded outputs are the ninth's), so with by_name the
    last keeps the name and the earlier ones, which no rule can reach, are renamed;
    MATLAB's rules give an index, which keeps meaning the same term under a new name, so
    there the later ones are renamed."""
    taken = {t.name for t in terms}
    seen: set[str] = set()
    out, mine = [], []
    for t in reversed(terms) if by_name else terms:
        if t.name in seen:
            k = 2
            while f"{t.name}_{k}" in taken:
                k += 1
            new = f"{t.name}_{k}"
            taken.add(new)
            reach = (", which no rule can reach (rules mean the last of a name)" if by_name
                     else "")
            mine.append(Diagnostic("warning", f"'{var}' has another term named "
                                    f"'{t.name}'{reach}: renamed to '{new}'", t.span, None,
                                    "import-duplicate-term"))
            t = replace(t, name=new)
        seen.add(t.name)
        out.append(t)
    if by_name:  # back to source order
        out.reverse()
        mine.reverse()
    notes += mine
    return tuple(out)


def term_value_range(term: ast.Term, inputs: list[ast.InputVar]) -> tuple[float, float] | None:
    """The least and greatest value a constant or linear Sugeno term takes over the box of
    the inputs' universes (None: another shape, or coefficients that do not fit)."""
    p = term.params
    if term.shape in ("constant", "singleton"):
        return p[0], p[0]
    if term.shape != "linear" or len(p) != len(inputs) + 1:
        return None
    ends = [(c * v.universe.lo, c * v.universe.hi) for c, v in zip(p[1:], inputs)]
    return p[0] + sum(min(e) for e in ends), p[0] + sum(max(e) for e in ends)


def widen_empty_range(var: ast.OutputVar, inputs: list[ast.InputVar], locked: bool,
                      notes: list[Diagnostic]) -> ast.OutputVar:
    """An empty range (lo = hi) on an unlocked weighted-average Sugeno output (MATLAB's
    juggler): neither tool clamps that average, so the range bounds nothing it computes.
    It comes in as the smallest range holding lo, the default and every value the terms
    take over the input box, where each weighted average lies; the same numbers, with a
    note. Anything else keeps its range (and the checker's `empty-universe`)."""
    u = var.universe
    own = var.defuzzifier
    if u.lo != u.hi or locked or not is_sugeno(var.terms) or own not in (None, "weighted_average"):
        return var
    spans = [term_value_range(t, inputs) for t in var.terms]
    if any(s is None for s in spans):
        return var
    values = [u.lo] + [v for s in spans for v in s]
    if isinstance(var.default, float):
        values.append(var.default)
    lo, hi = min(values), max(values)
    if not lo < hi:
        return var
    notes.append(Diagnostic(
        "warning", f"the range [{spell(u.lo)}, {spell(u.hi)}] of '{var.name}' is empty: it "
        f"comes in as [{spell(lo)}, {spell(hi)}], which holds every value its terms take over "
        "the inputs' ranges (a weighted average is not clamped to its range, so its values "
        "are the same)", u.span, None, "import-widened-range"))
    return replace(var, universe=ast.Range(lo, hi, u.span))
