"""The static half of the IR: the structure the kernel is traced from, as frozen nodes.

Part of the standalone core (module.py copies it verbatim): imports only the standard
library. Every node is a frozen dataclass of ints, floats, bools, vocabulary names,
tuples and other nodes, never a list or dict, so a whole `Static` is hashable and compares
by value: two lowerings of one ruleset are equal, and jit may take it as a static argument.

Premises are trees of `Is`, `IsAny`, `FactIs`, `CounterCmp`, `Not`, `And` and `Or`;
`walk` visits every node of one tree and `transform` folds it bottom-up (a visitor and
a transformer), both with an explicit stack, so a premise of any depth needs no recursion. `to_json` / `from_json` carry a `Static` as plain JSON (the standalone
module embeds it so: data, never code).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

# The kinds of output the kernel evaluates: closed-form piecewise-linear Mamdani, Mamdani
# sampled on a grid, Takagi-Sugeno.
EXACT, GRID, SUGENO = "exact", "grid", "sugeno"
OUTPUT_KINDS = (EXACT, GRID, SUGENO)
# How an output's conclusions combine into its set (lower.COMBINE decides which).
COMBINES = ("max", "bounded_sum", "sum")


# --- premises ------------------------------------------------------------------------------
# Annotations name only classes defined above them: the standalone module evaluates them
# (a dataclass in a module run from a file cannot resolve string annotations).


class Premise:
    """A premise tree's node: one of the frozen classes below."""


@dataclass(frozen=True)
class Is(Premise):
    """`x is [hedges] T`: input term `term` (IR input term order), hedges applied in order."""

    term: int
    hedges: tuple[str, ...] = ()


@dataclass(frozen=True)
class IsAny(Premise):
    """`x is [hedges] any`: degree 1, hedged."""

    hedges: tuple[str, ...] = ()


@dataclass(frozen=True)
class FactIs(Premise):
    """A fact's degree in this tick."""

    fact: int


@dataclass(frozen=True)
class CounterCmp(Premise):
    """`counter op value`, 1 or 0."""

    counter: int
    op: str
    value: int


@dataclass(frozen=True)
class Not(Premise):
    operand: Premise


@dataclass(frozen=True)
class And(Premise):
    operands: tuple[Premise, ...]


@dataclass(frozen=True)
class Or(Premise):
    operands: tuple[Premise, ...]




def children(node) -> tuple:
    """The premises directly under `node`, in order."""
    if isinstance(node, Not):
        return (node.operand,)
    if isinstance(node, (And, Or)):
        return node.operands
    return ()


def walk(node):
    """Every node of a premise tree, `node` first, depth-first in order (explicit stack)."""
    stack = [node]
    while stack:
        n = stack.pop()
        yield n
        stack.extend(reversed(children(n)))


def transform(node, visit):
    """Fold a premise tree bottom-up: `visit(n, results of n's children)` for every node,
    children first; returns the root's result (explicit stack, no recursion)."""
    stack, done = [(node, False)], []
    while stack:
        n, expanded = stack.pop()
        kids = children(n)
        if expanded or not kids:
            k = len(kids)
            args = tuple(done[len(done) - k:]) if k else ()
            del done[len(done) - k:]
            done.append(visit(n, args))
        else:
            stack.append((n, True))
            stack.extend((c, False) for c in reversed(kids))
    return done[0]


# --- the rest of the structure ----------------------------------------------------------


@dataclass(frozen=True)
class Ops:
    """The ruleset's operators, vocabulary names: `and`, `or`, implication, Mamdani
    aggregation."""

    conjunction: str
    disjunction: str
    implication: str
    aggregation: str


@dataclass(frozen=True)
class InputGroup:
    """Input terms of one shape, evaluated together; its table is params.in_terms[g]
    (len(terms), arity)."""

    shape: str  # a vocabulary shape or a membership formula key (formula_ops.FORMULA_KEY)
    terms: tuple[int, ...]  # input term ids
    inputs: tuple[int, ...]  # the input variable of each term


@dataclass(frozen=True)
class Counter:
    """A counter counts rising edges of rule `rule`; `reset` (None: never) zeroes it."""

    rule: int
    reset: Premise | None = None


@dataclass(frozen=True)
class HedgedRow:
    """A hedged conclusion's own row of strengths: `hedges` applied to rule `rule`'s
    strength where the rule triggered (semantics.md §5)."""

    rule: int
    hedges: tuple[str, ...]


@dataclass(frozen=True)
class ActivationBlock:
    """A block whose activation method is not general (semantics.md §4.1); its threshold
    is params.activation_thr[k]."""

    method: str
    rules: tuple[int, ...]
    count: int
    comparison: str


@dataclass(frozen=True)
class TermGroup:
    """Grid output terms of one shape; its table is params.outputs[i].groups[g]
    (len(terms), arity)."""

    shape: str
    terms: tuple[int, ...]


@dataclass(frozen=True)
class Formula:
    """A Sugeno `function` term's value: the encoded tree of formula_ops.py."""

    term: int
    tree: tuple  # (op, value, (args...))


@dataclass(frozen=True)
class CellLayout:
    """The max-aggregation fast path's cells (lower.cell_layout, exact.cell_intervals):
    per cell its bound sources, active terms and their lines (padded); `monotone` when
    every cell has one falling line (slot 0) and one rising."""

    lo: tuple[int, ...]
    hi: tuple[int, ...]
    terms: tuple[tuple[int, ...], ...]
    lines: tuple[tuple[int, ...], ...]
    monotone: bool = False


@dataclass(frozen=True)
class Output:
    """One output: how its conclusions become a value.

    conclusions: (row, term) pairs, row a rule or n_rules + k for hedged row k.
    aggregation: the S-norm over rules sharing a term (Sugeno: the ruleset's Sugeno
    aggregation; Mamdani: Ops.aggregation). pairs: exact outputs' overlapping term pairs
    (the crossing candidates); outer: a term is nonzero outside its breakpoints; groups:
    grid outputs' term groups (a `tsukamoto` grid output inverts them); formulas: Sugeno
    `function` terms; cells: exact max outputs on the per-cell fast path, else None."""

    kind: str
    defuzzifier: str
    hold: bool
    nan: bool
    resolution: int
    n_terms: int
    conclusions: tuple[tuple[int, int], ...]
    combine: str
    aggregation: str
    pairs: tuple[tuple[int, int], ...] = ()
    outer: bool = False
    groups: tuple[TermGroup, ...] = ()
    formulas: tuple[Formula, ...] = ()
    cells: CellLayout | None = None


@dataclass(frozen=True)
class Static:
    """The kernel's whole structure. premises: one per rule; order: a topological rule
    order; levels: rule ids by level, facts_after[l]: facts ready after level l;
    fact_rules / event_rules: the rules concluding each."""

    ops: Ops
    in_groups: tuple[InputGroup, ...]
    premises: tuple[Premise, ...]
    order: tuple[int, ...]
    levels: tuple[tuple[int, ...], ...]
    facts_after: tuple[tuple[int, ...], ...]
    fact_rules: tuple[tuple[int, ...], ...]
    event_rules: tuple[tuple[int, ...], ...]
    counters: tuple[Counter, ...]
    hedged_rows: tuple[HedgedRow, ...]
    activations: tuple[ActivationBlock, ...]
    outputs: tuple[Output, ...]

    @property
    def n_rules(self) -> int:
        return len(self.premises)

    def facts_used(self, rule: int) -> set[int]:
        """Fact ids rule `rule`'s premise reads."""
        return facts_read(self.premises[rule])


def facts_read(premise) -> set[int]:
    """Fact ids a premise reads."""
    return {n.fact for n in walk(premise) if isinstance(n, FactIs)}


# --- as JSON --------------------------------------------------------------------------------

NODE_TYPES = {cls.__name__: cls for cls in (
    Is, IsAny, FactIs, CounterCmp, Not, And, Or, Ops, InputGroup, Counter, HedgedRow,
    ActivationBlock, TermGroup, Formula, CellLayout, Output, Static)}
NODE_KEY = "node"  # a JSON object's node type


def to_json(value):
    """Plain JSON data: a node as an object naming its type, a tuple as a list."""
    if dataclasses.is_dataclass(value):
        data = {f.name: to_json(getattr(value, f.name)) for f in dataclasses.fields(value)}
        return {NODE_KEY: type(value).__name__, **data}
    if isinstance(value, tuple):
        return [to_json(v) for v in value]
    return value


def from_json(data):
    """The node or value `to_json` wrote (lists back as tuples)."""
    if isinstance(data, dict):
        fields = {k: from_json(v) for k, v in data.items() if k != NODE_KEY}
        return NODE_TYPES[data[NODE_KEY]](**fields)
    if isinstance(data, list):
        return tuple(from_json(v) for v in data)
    return data
