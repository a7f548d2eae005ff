"""The unit vocabulary of the language: every unit a ``from [s0, s1] UNIT`` scale may name,
its physical dimension and its value in SI. One table; the checker, the compiler and the
runtime all read it (a unit not in it is a positioned error at ``check`` time).
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass


@dataclass(frozen=True)
class Unit:
    symbol: str
    dimension: str  # one of DIMENSIONS
    si: float  # the SI value of one of this unit (1 MPa = 1e6 Pa)


DIMENSIONS = ("pressure", "angle", "length", "time", "speed", "angular speed", "force",
              "torque", "fraction")

# the SI unit of each dimension, in which sensors report and channels are consumed
SI_UNIT = {"pressure": "Pa", "angle": "rad", "length": "m", "time": "s", "speed": "m/s",
           "angular speed": "rad/s", "force": "N", "torque": "N m", "fraction": "1"}

UNITS: dict[str, Unit] = {u.symbol: u for u in (
    Unit("Pa", "pressure", 1.0), Unit("kPa", "pressure", 1e3), Unit("MPa", "pressure", 1e6),
    Unit("bar", "pressure", 1e5), Unit("psi", "pressure", 6894.757293168361),
    Unit("rad", "angle", 1.0), Unit("deg", "angle", math.pi / 180.0),
    Unit("m", "length", 1.0), Unit("cm", "length", 1e-2), Unit("mm", "length", 1e-3),
    Unit("s", "time", 1.0), Unit("ms", "time", 1e-3),
    Unit("m/s", "speed", 1.0), Unit("mm/s", "speed", 1e-3), Unit("cm/s", "speed", 1e-2),
    Unit("rad/s", "angular speed", 1.0), Unit("deg/s", "angular speed", math.pi / 180.0),
    Unit("N", "force", 1.0), Unit("kN", "force", 1e3),
    Unit("N m", "torque", 1.0), Unit("kN m", "torque", 1e3),
    Unit("1", "fraction", 1.0), Unit("%", "fraction", 1e-2),
)}


def lookup(symbol: str | None) -> Unit | None:
    """The unit named ``symbol`` (None for None or an unknown symbol)."""
    return None if symbol is None else UNITS.get(symbol)


def si_factor(symbol: str | None) -> float:
    """SI value of one ``symbol``; 1 for no unit. KeyError for a symbol not in UNITS (the
    checker refuses those first, so only a hand-built IR can get here)."""
    if symbol is None or symbol == "":
        return 1.0
    return UNITS[symbol].si


def markdown_table() -> str:
    """The vocabulary as Markdown (docs/language.md embeds it; a test keeps the two equal).
    A unit that is no name (`m/s`, `N m`, `1`) is written as a string in a ruleset."""
    rows = ["| unit | written | dimension | in SI |", "|---|---|---|---|"]
    for u in UNITS.values():
        si = SI_UNIT[u.dimension]
        written = u.symbol if re.fullmatch(r"[^\W\d]\w*", u.symbol) else f'"{u.symbol}"'
        rows.append(f"| {u.symbol} | `{written}` | {u.dimension} | "
                    f"{u.si:.6g}{'' if si == '1' else ' ' + si} |")
    return "\n".join(rows)


def suggest(symbol: str) -> str | None:
    """The known unit a typo most likely meant: same letters in another case first
    ('Mpa' -> 'MPa'), else the closest spelling."""
    folded = [u for u in UNITS if u.lower() == symbol.lower()]
    if folded:
        return folded[0]
    close = difflib.get_close_matches(symbol, list(UNITS), n=1, cutoff=0.6)
    return close[0] if close else None
