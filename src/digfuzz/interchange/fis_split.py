"""A rule FIS cannot write as one row (a nested premise, one input read twice) written as
several rows, where that is exact: the premise in disjunctive normal form, one row per
conjunct, each concluding what the rule concludes with the rule's weight.

Exact, bit for bit in each degree, when (all checked, each refusal named):
* every output is Mamdani and aggregates with max: rows then meet in a max, and
  max_i I(w d_i, mu) = I(w max_i d_i, mu) for a monotone implication (min, product) and a
  weight w >= 0 (IEEE rounding is monotone); a Sugeno system adds its rows;
* `and` is min and `or` is max: distributing min over max is exact on floats (both only
  select), and premises reach here in negation normal form, `not` on terms only (portable.py:
  De Morgan on min/max, 1 - x);
* within a conjunct each input is read once, up to repeats of one atom (min(a, a) = a)
  and `x is any` (1, which min leaves alone).
A conjunct that reads one input through several terms (`p3 is not L and p3 is not LT`) is
written with their min as terms of that input where it is a maximum of trapezoids reaching 1
(fis_terms: one row per such term, each an existing term or one the export adds). That is
exact in real arithmetic and within a few rounding steps of 1 in each degree, not bit for bit.
What a FIS row cannot say in a conjunct (terms of one input whose min is no such maximum, a
hedge other than `not`) stays an error naming it.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product

from ..dsl import ast
from .common import fail
from .fis_terms import DerivedTerms, NotTrapezoids, base_name, humps

MAX_ROWS_PER_RULE = 256  # conjuncts one rule may expand to (a product of or-widths)
EXACT_OPERATORS = {"and": ("min",), "or": ("max",), "aggregation": ("max",),
                   "implication": ("min", "product")}


@dataclass(frozen=True)
class Row:
    """One FIS row: its atoms, joined by `and` (FIS 1) or `or` (FIS 2)."""

    atoms: tuple[ast.Is, ...]
    join: int


def flat_atoms(expr: ast.Expr) -> tuple[tuple[ast.Expr, ...], int]:
    """The premise as one row's operands and join, if it has that form at the top."""
    if isinstance(expr, (ast.And, ast.Or)):
        return expr.operands, 1 if isinstance(expr, ast.And) else 2
    return (expr,), 1


def one_row(expr: ast.Expr) -> Row | None:
    """The premise as it stands, if it is one `and` or one `or` of terms of distinct inputs."""
    parts, join = flat_atoms(expr)
    if not all(isinstance(a, ast.Is) for a in parts):
        return None
    if len({a.var for a in parts}) != len(parts):
        return None
    return Row(tuple(parts), join)


def conjuncts(expr: ast.Expr) -> list[tuple[ast.Is, ...]]:
    """The disjunctive normal form: a list of conjunctions of atoms (source order kept)."""
    if isinstance(expr, ast.Is):
        return [(expr,)]
    if isinstance(expr, ast.Or):
        return [c for e in expr.operands for c in conjuncts(e)]
    if isinstance(expr, ast.And):
        return [tuple(a for part in combo for a in part)
                for combo in product(*(conjuncts(e) for e in expr.operands))]
    raise fail("export-unsupported", f"FIS cannot write the premise {type(expr).__name__}",
               expr.span)


def _refuse_inexact(r: ast.Rule, rs: ast.RuleSet, ops: dict, why: str) -> None:
    from .build import is_sugeno

    if any(is_sugeno(v.terms) for v in rs.outputs):
        raise fail("export-unsupported", f"rule {r.label} {why}: as several FIS rows it would "
                   "count more than once, since MATLAB adds a Sugeno system's rows", r.span)
    for key, allowed in EXACT_OPERATORS.items():
        if ops[key] not in allowed:
            raise fail("export-unsupported", f"rule {r.label} {why}: as several FIS rows it is "
                       f"exact only with {key} = {' or '.join(allowed)} (here {ops[key]})",
                       r.span)


def split_rows(r: ast.Rule, rs: ast.RuleSet, ops: dict, derived: DerivedTerms) -> list[Row]:
    """The FIS rows of rule r: the premise as one row where it is one, else one row per
    conjunct of its disjunctive normal form where that is exact (module docstring); terms
    made for an input read twice go into ``derived``."""
    row = one_row(r.premise)
    if row is not None:
        return [row]
    nested = any(not isinstance(a, ast.Is) for a in flat_atoms(r.premise)[0])
    why = "nests 'and' and 'or'" if nested else "reads an input twice"
    _refuse_inexact(r, rs, ops, why)
    found = conjuncts(r.premise)
    if len(found) > MAX_ROWS_PER_RULE:
        raise fail("export-unsupported", f"rule {r.label} {why}: its disjunctive normal form "
                   f"has {len(found)} conjuncts, more than {MAX_ROWS_PER_RULE} FIS rows",
                   r.span)
    rows: list[Row] = []
    seen: set[tuple] = set()
    for atoms in found:
        atoms = tuple(a for a in atoms if a.term is not None or a.hedges) or atoms  # min(d, 1) = d
        distinct = tuple(dict.fromkeys((a.var, a.term, a.hedges) for a in atoms))
        kept = tuple(next(a for a in atoms if (a.var, a.term, a.hedges) == key)
                     for key in distinct)
        by_var: dict[str, list[ast.Is]] = {}
        for a in kept:
            by_var.setdefault(a.var, []).append(a)
        choices = [[read[0]] if len(read) == 1 else _as_terms(r, kept, read, rs, derived)
                   for read in by_var.values()]
        for combo in product(*choices):  # none when an input's min is 0 everywhere
            key = tuple((a.var, a.term, a.hedges) for a in combo)
            if key not in seen:  # max(a, a) = a
                seen.add(key)
                rows.append(Row(tuple(combo), 1))
    if len(rows) > MAX_ROWS_PER_RULE:
        raise fail("export-unsupported", f"rule {r.label} {why}: with terms for the inputs it "
                   f"reads twice it has {len(rows)} rows, more than {MAX_ROWS_PER_RULE} FIS rows",
                   r.span)
    return rows


def _as_terms(r: ast.Rule, conjunct, read: list[ast.Is], rs: ast.RuleSet,
              derived: DerivedTerms) -> list[ast.Is]:
    """One input's atoms in a conjunct as alternatives `x is h`, one per hump of their min
    (fis_terms), or the error naming the conjunct and why."""
    first, second = read[0], read[1]
    why = (f"rule {r.label}: the conjunct '{_words(conjunct)}' of its premise (disjunctive "
           f"normal form) reads '{first.var}' twice ('{_words((first,))}', "
           f"'{_words((second,))}'): a FIS row has one column per input")
    bad = next((a for a in read if a.term is None or a.hedges not in ((), ("not",))), None)
    if bad is not None:
        raise fail("export-unsupported", f"{why}, and '{_words((bad,))}' is no FIS term",
                   r.span)
    var = next(v for v in rs.inputs if v.name == first.var)
    try:
        found = humps(var, read)
    except NotTrapezoids as e:
        raise fail("export-unsupported", f"{why}, and as terms of '{first.var}' {e}",
                   r.span) from None
    base = base_name(read)
    return [ast.Is(var.name, derived.name_for(var.name, shape, params, base, r.label), (),
                   first.span) for shape, params in found]


def _words(atoms: tuple[ast.Is, ...]) -> str:
    return " and ".join(" ".join((a.var, "is", *a.hedges, a.term or "any")) for a in atoms)
