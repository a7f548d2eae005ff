"""What the three formats share: the error type, number and name spelling, and the
positioned failure helpers."""

from __future__ import annotations

import math
import re

from ..dsl import ast
from ..dsl.limits import MAX_FILE_BYTES, MAX_NAME_LENGTH, MAX_RULES
from ..dsl.vocabulary import (
    KEYWORDS, MAMDANI_DEFUZZIFIERS, SHAPES, SUGENO_DEFUZZIFIERS, operator_defaults,
    sugeno_aggregation,
)
from ..errors import Diagnostic, DslError
from ..span import NO_SPAN, Span

_IDENTIFIER = re.compile(r"[^\W\d]\w*\Z")


class InterchangeError(DslError):
    """A file another tool wrote that digfuzz cannot read as it is meant (or a ruleset a
    format cannot hold): every problem positioned, the construct named."""


def fail(code: str, message: str, span: Span = NO_SPAN, hint: str | None = None,
         source: str | None = None) -> InterchangeError:
    return InterchangeError(Diagnostic("error", message, span, hint, code), source)


def span_at(file: str, line: int, col: int = 1, width: int = 1) -> Span:
    return Span(file, line, col, line, col + max(1, width))


def check_size(text: str, filename: str) -> None:
    """The .fz loader's size limit holds for every format."""
    size = len(text.encode("utf-8", "surrogatepass"))
    if size > MAX_FILE_BYTES:
        raise fail("limit-size", f"file is {size} bytes, over the limit of {MAX_FILE_BYTES}",
                   span_at(filename, 1))


def check_rule_count(n: int, span: Span) -> None:
    if n > MAX_RULES:
        raise fail("limit-rules", f"more than {MAX_RULES} rules in one file", span)


def check_name(name: str, what: str, span: Span, source: str | None = None,
               renames: dict[str, str] | None = None) -> str:
    """A foreign name as a digfuzz name: an identifier, not too long; a digfuzz keyword gets
    a trailing '_' (recorded in `renames`, which the import's header comment lists)."""
    if len(name) > MAX_NAME_LENGTH:
        raise fail("limit-name", f"{what} name is {len(name)} characters long, over the limit "
                   f"of {MAX_NAME_LENGTH}", span, source=source)
    if not _IDENTIFIER.match(name):
        raise fail("unsupported-name", f"{what} name '{name}' is not a digfuzz name (a letter "
                   "or '_', then letters, digits or '_')", span, "rename it in the source file",
                   source)
    if name in KEYWORDS:
        if renames is None:
            raise fail("unsupported-name", f"{what} name '{name}' is a digfuzz keyword", span,
                       "rename it in the source file", source)
        new = name + "_"
        while new in KEYWORDS:
            new += "_"
        renames[name] = new
        return new
    return name


def number(text: str, what: str, span: Span, source: str | None = None) -> float:
    """A finite float, or a positioned error (nan and inf included)."""
    try:
        value = float(text)
    except ValueError:
        raise fail("bad-number", f"{what}: '{text}' is not a number", span, source=source) from None
    if not math.isfinite(value):
        raise fail("non-finite", f"{what}: '{text}' is not a finite number", span, source=source)
    return value


def spell(value: float) -> str:
    """A float as text that reads back to the same float (whole numbers without '.0')."""
    if value == int(value) and abs(value) < 1e16:
        return str(int(value)) if value != 0 or math.copysign(1, value) > 0 else "-0.0"
    return repr(value)


def effective_operators(rs: ast.RuleSet) -> dict[str, str | int]:
    """Every operator the ruleset computes with, written or default, and its Sugeno outputs'
    aggregation ("sugeno_aggregation"), as semantics.md §5 reads them."""
    written = {s.key: s.value for s in rs.operators}
    ops = operator_defaults() | written
    ops["sugeno_aggregation"] = sugeno_aggregation(written)
    return ops


def sugeno_output(v: ast.OutputVar) -> bool:
    return bool(v.terms) and all(SHAPES[t.shape].kind == "sugeno" or t.shape == "singleton"
                                 for t in v.terms)


def effective_defuzzifier(v: ast.OutputVar, ops: dict) -> str:
    """semantics.md §9: the output's own, else the ruleset's if it fits, else the kind's."""
    fits = SUGENO_DEFUZZIFIERS if sugeno_output(v) else MAMDANI_DEFUZZIFIERS
    if v.defuzzifier is not None:
        return v.defuzzifier
    return str(ops["defuzzifier"]) if ops["defuzzifier"] in fits else fits[0]
