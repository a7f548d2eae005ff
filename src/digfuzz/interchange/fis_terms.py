"""One input read several times in a conjunct of a FIS row, written as terms of that input.

A FIS row has one column per input. Where a conjunct (fis_split) reads input x through
several atoms (`x is not L and x is not LT`), their min is one function of x,
g(x) = min_i f_i(x) with f_i = mu_i or 1 - mu_i. When every term is piecewise linear, so is
g; where g is a maximum of trapezoids that each reach 1 ("humps", meeting at most at their
feet), the conjunct is the max over the humps h of the same conjunct with `x is h`, since
min distributes over max. Each hump is written as a term of x with the same corners where x
has one, else as a new term added to x's membership functions (`trimf`, `trapmf`). That is
exact in real arithmetic; in floats a hump's own formula rounds differently from
min(1 - mu_L, ...) by a few steps of 1 (docs/interchange.md). A g that is 0 all over the
universe drops the conjunct (a max with 0); any other g (a peak below 1, a bend at a degree
between 0 and 1, a jump inside the universe, a term that is not piecewise linear) is refused
with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from itertools import combinations, pairwise

from ..compiler.reference_math import knot_values, knots
from ..dsl import ast
from ..errors import Diagnostic
from .common import spell

TOL = 1e-12  # degrees (and degree x length for collinearity): what reads as 0, 1 or straight


class NotTrapezoids(ValueError):
    """The conjunct's degree of one input is no maximum of trapezoids; the message says why."""


def _functions(var: ast.InputVar, atoms) -> list[tuple[list, bool]]:
    """(knots, negated) of each atom: its term as piecewise-linear knots."""
    terms = {t.name: t for t in var.terms}
    out = []
    for a in atoms:
        t = terms[a.term]
        try:
            kn = knots(t.shape, t.params)
        except ValueError:
            raise NotTrapezoids(f"'{t.name}' is a {t.shape}, not piecewise linear") from None
        out.append((kn, a.hedges == ("not",)))
    return out


def _ends(fns, p: float, q: float) -> list[tuple[float, float]]:
    """Each function's one-sided values at p+ and q- on (p, q), which holds no knot."""
    out = []
    for kn, negated in fns:
        vp, vq = knot_values(kn, p, q)
        out.append((1.0 - vp, 1.0 - vq) if negated else (vp, vq))
    return out


def _points(fns, lo: float, hi: float) -> list[float]:
    """The universe's ends, every knot inside it, and where two functions cross between."""
    xs = [x for kn, _ in fns for x, _ in kn]
    inside = sorted({lo, hi} | {x for x in xs if lo < x < hi})
    for kn, _ in fns:
        for (x0, y0), (x1, y1) in pairwise(kn):
            if x0 == x1 and y0 != y1 and lo < x0 < hi:
                raise NotTrapezoids(f"a term jumps at x = {x0:g}, inside the universe")
    crossings = set()
    for p, q in pairwise(inside):
        for (fp, fq), (gp, gq) in combinations(_ends(fns, p, q), 2):
            dp, dq = fp - gp, fq - gq
            if dp * dq < 0:
                crossings.add(p + (q - p) * dp / (dp - dq))
    return sorted(set(inside) | {x for x in crossings if lo < x < hi})


def _degree_knots(fns, lo: float, hi: float) -> list[tuple[float, float]]:
    """g as (x, degree) knots from lo to hi, straight between them, no straight-line knot
    kept inside, degrees within TOL of 0 or 1 read as 0 or 1."""
    xs = _points(fns, lo, hi)
    pieces = [_ends(fns, p, q) for p, q in pairwise(xs)]
    starts = [min(v for v, _ in ends) for ends in pieces]  # g at each piece's left end
    stops = [min(v for _, v in ends) for ends in pieces]  # ... and at its right end
    for x, before, after in zip(xs[1:], stops, starts[1:]):
        if abs(before - after) > TOL:
            raise NotTrapezoids(f"their degree jumps at x = {x:g}")
    pts = list(zip(xs, starts + stops[-1:]))
    kept = [pts[0]]
    for (x1, y1), (x2, y2) in pairwise(pts[1:]):
        x0, y0 = kept[-1]
        if abs((x1 - x0) * (y2 - y1) - (y1 - y0) * (x2 - x1)) > TOL * (x2 - x0):
            kept.append((x1, y1))
    kept.append(pts[-1])
    return [(x, 0.0 if abs(y) <= TOL else 1.0 if abs(y - 1.0) <= TOL else y) for x, y in kept]


def humps(var: ast.InputVar, atoms) -> list[tuple[str, tuple[float, ...]]]:
    """The humps of the atoms' min on var's universe as (shape, params) terms, left to
    right: [] when the min is 0 everywhere; NotTrapezoids when it is no such maximum."""
    lo, hi = var.universe.lo, var.universe.hi
    pts = _degree_knots(_functions(var, atoms), lo, hi)
    for x, y in pts:
        if y not in (0.0, 1.0):
            raise NotTrapezoids(f"their degree turns at {y:.6g} (x = {x:g}), not at 0 or 1, "
                                "so it is no trapezoid reaching 1")
    out = []
    k = 0
    while k < len(pts):
        if pts[k][1] == 0.0:
            k += 1
            continue
        first = k
        while k + 1 < len(pts) and pts[k + 1][1] == 1.0:
            k += 1
        a = pts[first - 1][0] if first > 0 else pts[first][0]
        b, c = pts[first][0], pts[k][0]
        d = pts[k + 1][0] if k + 1 < len(pts) else c
        out.append(("triangle", (a, b, d)) if b == c else ("trapezoid", (a, b, c, d)))
        k += 1
    return out


def _corners(shape: str, params) -> tuple[float, ...] | None:
    if shape == "triangle":
        a, b, c = params
        return (a, b, b, c)
    return tuple(params) if shape == "trapezoid" else None


@dataclass
class DerivedTerms:
    """The terms a FIS export adds to its inputs (per input name, in the order made)."""

    inputs: dict[str, ast.InputVar]
    added: dict[str, list[ast.Term]] = field(default_factory=dict)
    readers: dict[tuple[str, str], list[str]] = field(default_factory=dict)  # rule labels

    def name_for(self, var: str, shape: str, params: tuple[float, ...], base: str,
                 rule: str) -> str:
        """The name of var's term with these corners: an existing one, else a new term
        named ``base`` (numbered if that name is taken), read by rule ``rule``."""
        own = self.inputs[var].terms + tuple(self.added.get(var, ()))
        want = _corners(shape, params)
        for t in own:
            if _corners(t.shape, t.params) == want:
                if (var, t.name) in self.readers and rule not in self.readers[var, t.name]:
                    self.readers[var, t.name].append(rule)
                return t.name
        taken = {t.name for t in own}
        name, k = base, 1
        while name in taken:
            k += 1
            name = f"{base}_{k}"
        self.added.setdefault(var, []).append(ast.Term(name, shape, tuple(params)))
        self.readers[var, name] = [rule]
        return name

    def notes(self) -> list[Diagnostic]:
        """A warning per added term, at its input: what it stands for and who reads it."""
        out = []
        for var, terms in self.added.items():
            v = self.inputs[var]
            for t in terms:
                readers = self.readers[var, t.name]
                rules = ("rules " if len(readers) > 1 else "rule ") + ", ".join(readers)
                corners = ", ".join(spell(p) for p in t.params)
                out.append(Diagnostic(
                    "warning", f"FIS: input '{var}' gets the term '{t.name}' = {t.shape}"
                    f"({corners}), one piece of a conjunct that reads '{var}' through several "
                    f"terms ({rules}): exact in real arithmetic, its degrees within two "
                    "steps of 1", v.span, None, "fis-added-term"))
        return out

    def extended(self, v: ast.InputVar) -> ast.InputVar:
        """Input v with the terms added to it after its own."""
        added = tuple(self.added.get(v.name, ()))
        return replace(v, terms=v.terms + added) if added else v


def base_name(atoms) -> str:
    """A new term's name from the atoms it stands for: `not L`, `not LT` -> not_L_not_LT."""
    return "_".join(("not_" if a.hedges else "") + a.term for a in atoms)
