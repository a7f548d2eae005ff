"""The checked AST of a ruleset: frozen dataclasses, every node with a source span.

Spans never take part in equality (``compare=False``), so ``parse(format(ast)) == ast``
is a meaningful round trip. Numbers are Python floats (ints where the language
says "count"). Names are strings as written, in NFC (never NFKC: see names.py).

Declarations are grouped by kind in ``RuleSet``; within a kind they keep source
order. The formatter prints the kinds in the order of the fields below, but the machine
line right under the header and the roles before the blocks.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union

from ..span import NO_SPAN, Span


def _span() -> Span:
    return field(default=NO_SPAN, compare=False, repr=False)


# --- membership functions and term sets -------------------------------------------------


@dataclass(frozen=True)
class Term:
    """``name = shape(p1, p2, ...)``. For ``points`` the params are x0, y0, x1, y1, ...

    Shapes and their parameter counts are listed in ``dsl.vocabulary.SHAPES``.
    """

    name: str
    shape: str
    params: tuple[float, ...]
    span: Span = _span()
    formula: str | None = None  # ``function("...")``: the formula text (dsl/formula.py)
    formula_span: Span = _span()  # the formula's string literal, quotes included


@dataclass(frozen=True)
class UniformPartition:
    """``uniform A B C ...``: N triangles with peaks evenly spaced over the universe of
    the variable that uses it; the first and last are half-triangles (shoulders)."""

    labels: tuple[str, ...]
    span: Span = _span()


@dataclass(frozen=True)
class TermSet:
    """``terms NAME = uniform ...`` or ``terms NAME { term... }``: shared by several variables."""

    name: str
    partition: UniformPartition | None
    terms: tuple[Term, ...]
    span: Span = _span()


# --- variables, facts, events, counters --------------------------------------------------


@dataclass(frozen=True)
class Range:
    lo: float
    hi: float
    span: Span = _span()


@dataclass(frozen=True)
class InputVar:
    """``input NAME "description" in [lo, hi] from [s0, s1] UNIT sensor SIGNAL uses SET
    { terms }``.

    ``scale`` maps sensor units linearly onto the universe (s0 -> lo, s1 -> hi);
    ``sensor`` names the machine profile's signal it reads (``arm.p_head``).
    """

    name: str
    universe: Range
    description: str | None = None
    scale: Range | None = None
    unit: str | None = None
    uses: tuple[str, ...] = ()
    terms: tuple[Term, ...] = ()
    span: Span = _span()
    sensor: str | None = None
    sensor_span: Span = _span()  # the signal name after `sensor`
    unit_span: Span = _span()  # the unit after `from [s0, s1]`


HOLD = "hold"
NAN = "nan"  # `default nan`: no value (NaN) where no rule fired


@dataclass(frozen=True)
class OutputVar:
    """Like InputVar, plus ``default NUMBER | default hold`` and an optional per-output
    ``defuzzifier NAME``. ``default`` is None only when the text omitted it (an error).
    ``drives`` names the machine profile's actuation channel (``tip.dz``) in place of
    ``sensor``."""

    name: str
    universe: Range
    description: str | None = None
    scale: Range | None = None
    unit: str | None = None
    default: float | str | None = None  # a number, HOLD, NAN, or None when omitted
    defuzzifier: str | None = None
    uses: tuple[str, ...] = ()
    terms: tuple[Term, ...] = ()
    span: Span = _span()
    drives: str | None = None
    drives_span: Span = _span()  # the channel name after `drives`
    unit_span: Span = _span()
    # `defuzzifier NAME N`: integrate on N grid midpoints even where the set is piecewise
    # linear (semantics.md §5.1); None: the closed form where there is one
    grid: int | None = None


@dataclass(frozen=True)
class FactDecl:
    """``fact NAME "description"``: an intermediate degree in [0, 1] that rules conclude."""

    name: str
    description: str | None = None
    span: Span = _span()


@dataclass(frozen=True)
class EventDecl:
    """``event NAME above 0.5``: a discrete event, raised in a tick when the aggregated
    degree of the rules concluding it reaches the threshold."""

    name: str
    threshold: float = 0.5
    description: str | None = None
    span: Span = _span()


@dataclass(frozen=True)
class CounterDecl:
    """``counter NAME counts rule REF above T rearm below R gap N ticks repeat M ticks
    reset when EXPR``.

    Counts rule REF's firing degree reaching T while armed; it re-arms once the degree
    falls below R (``rearm`` None: R = T, i.e. rising edges, previous tick < T <= this
    tick). An edge less than N ticks after the last count is consumed uncounted (``gap``
    None: N = 0). Set to 0 in a tick where EXPR's degree is >= 0.5, which also ends the
    gap. A rule held at T or above without re-arming counts again M ticks after the last
    count (``repeat`` None: never). ``rule`` is the rule's number (int) or name (str).
    ``gap`` and ``repeat`` are ints; a float only when the text wrote one (``gap 1.5
    ticks``), which the checker refuses.
    """

    name: str
    rule: int | str
    threshold: float = 0.5
    reset: Expr | None = None
    span: Span = _span()
    rearm: float | None = None
    gap: int | float | None = None
    gap_span: Span = _span()  # the number after `gap`, for its diagnostics
    repeat: int | float | None = None
    repeat_span: Span = _span()  # the number after `repeat`


@dataclass(frozen=True)
class MachineDecl:
    """``machine NAME``: the machine profile this ruleset is written for (contract/profiles)."""

    name: str
    span: Span = _span()


@dataclass(frozen=True)
class RoleDecl:
    """``role ROLE = NAME``: binds one of the profile's roles (give_up, tries, obstacle) to
    an event, counter or fact of this ruleset."""

    role: str
    target: str
    span: Span = _span()
    target_span: Span = _span()
    role_span: Span = _span()  # the role's name after `role`


# --- expressions -------------------------------------------------------------------------

@dataclass(frozen=True)
class Is:
    """``var is [hedge...] term``; ``term`` None means ``var is [hedge...] any``.

    Hedges apply right to left: ``x is not very L`` = not(very(mu_L(x))).
    """

    var: str
    term: str | None
    hedges: tuple[str, ...] = ()
    span: Span = _span()


@dataclass(frozen=True)
class FactRef:
    """A fact used as a premise: ``if obstacle and ...``."""

    name: str
    span: Span = _span()


@dataclass(frozen=True)
class CounterCmp:
    """``tries >= 3``: crisp (degree 1 or 0), reads the counter as of the previous tick."""

    counter: str
    op: str  # one of ">=", ">", "<=", "<", "=="
    value: int
    span: Span = _span()


@dataclass(frozen=True)
class Not:
    operand: Expr
    span: Span = _span()


@dataclass(frozen=True)
class And:
    """n-ary; the parser builds ``a and b and c`` as one And of three operands."""

    operands: tuple[Expr, ...]
    span: Span = _span()


@dataclass(frozen=True)
class Or:
    operands: tuple[Expr, ...]
    span: Span = _span()


Expr = Union[Is, FactRef, CounterCmp, Not, And, Or]


def walk(expr: Expr):
    """Every node of an expression, parents before children in source order, iteratively
    (premises are deep enough to exhaust Python's recursion: docs/language.md, limits)."""
    stack = [expr]
    while stack:
        node = stack.pop()
        yield node
        if isinstance(node, Not):
            stack.append(node.operand)
        elif isinstance(node, (And, Or)):
            stack.extend(reversed(node.operands))


def facts_read(expr: Expr) -> set[str]:
    """The fact and event names an expression reads."""
    return {node.name for node in walk(expr) if isinstance(node, FactRef)}


# --- rules, blocks, operators, the ruleset -------------------------------------------------


@dataclass(frozen=True)
class Conclusion:
    """``output is [hedge...] term``, or a bare fact/event name (``term`` None).

    Hedges apply right to left to the rule's strength for this conclusion (after the
    weight): ``y is very z`` with strength α concludes z at very(α) (semantics.md §5).
    """

    target: str
    term: str | None = None
    span: Span = _span()
    hedges: tuple[str, ...] = ()


@dataclass(frozen=True)
class Rule:
    """``rule [NUMBER] [NAME]: if EXPR then C [and C...] [with WEIGHT]``."""

    premise: Expr
    conclusions: tuple[Conclusion, ...]
    number: int | None = None
    name: str | None = None
    weight: float | None = None
    span: Span = _span()

    @property
    def label(self) -> str:
        """How diagnostics and traces name the rule."""
        parts = [str(self.number)] if self.number is not None else []
        if self.name:
            parts.append(self.name)
        return " ".join(parts) if parts else "<unnamed>"


@dataclass(frozen=True)
class Activation:
    """``activation METHOD [N] [above T]`` or ``activation threshold CMP V`` on a block
    header: which of its rules are triggered (fuzzylite's activation methods, semantics.md
    §4.1). Fields the text leaves out are None (``dsl.vocabulary.ACTIVATION_DEFAULTS``)."""

    method: str  # one of dsl.vocabulary.ACTIVATIONS
    count: int | float | None = None  # first/last/highest/lowest: at most this many rules
    above: float | None = None  # first/last: the least strength triggered
    comparison: str | None = None  # threshold: <, <=, ==, !=, >=, >
    value: float | None = None  # threshold: what strengths are compared with
    span: Span = _span()


@dataclass(frozen=True)
class Block:
    """``block NAME [activation ...] { rules }``; every block is evaluated each tick."""

    name: str
    rules: tuple[Rule, ...]
    span: Span = _span()
    activation: Activation | None = None  # None: general, every rule triggered


@dataclass(frozen=True)
class OperatorSetting:
    """One line of ``operators { key = value }``: and, or, implication, aggregation,
    defuzzifier (names), resolution (an int, grid points for non-linear outputs)."""

    key: str
    value: str | int
    span: Span = _span()


@dataclass(frozen=True)
class Include:
    """``include "path.fz"``: term sets of another file, resolved relative to this one."""

    path: str
    span: Span = _span()


# --- properties (digfuzz test) ---------------------------------------------------------

EXPECT_KINDS = ("bound", "range", "monotone", "slope", "never", "after")


@dataclass(frozen=True)
class Expect:
    """``expect [NAME:] CLAIM``: a property of the ruleset's semantics, checked by
    ``digfuzz test`` (docs/testing.md). ``kind`` says which claim, and which fields count:

    - ``bound``: ``[when P then] target op value`` (an output against a number);
    - ``range``: ``[when P then] target in [lo, hi]``;
    - ``monotone``: ``target increasing|decreasing in wrt [where P]``;
    - ``slope``: ``|d target / d wrt| op value [where P]`` (a Lipschitz bound);
    - ``never``: ``no target while P`` (an event not raised);
    - ``after``: ``after count counter within ticks ticks: target`` (an event raised).

    ``premise`` is P (None: everywhere); a point satisfies it where its degree is >= 0.5.
    """

    kind: str
    target: str
    name: str | None = None
    premise: Expr | None = None
    op: str | None = None
    value: float | None = None
    range: Range | None = None
    wrt: str | None = None
    direction: str | None = None  # "increasing" | "decreasing"
    counter: str | None = None
    count: int | None = None
    ticks: int | None = None
    span: Span = _span()
    target_span: Span = _span()
    wrt_span: Span = _span()
    counter_span: Span = _span()

    @property
    def label(self) -> str:
        """How reports name the property: its name, else its line."""
        return self.name if self.name else f"line {self.span.line}"


@dataclass(frozen=True)
class RuleSet:
    name: str
    description: str | None = None
    includes: tuple[Include, ...] = ()
    operators: tuple[OperatorSetting, ...] = ()
    termsets: tuple[TermSet, ...] = ()
    inputs: tuple[InputVar, ...] = ()
    outputs: tuple[OutputVar, ...] = ()
    facts: tuple[FactDecl, ...] = ()
    events: tuple[EventDecl, ...] = ()
    counters: tuple[CounterDecl, ...] = ()
    blocks: tuple[Block, ...] = ()
    span: Span = _span()
    machine: MachineDecl | None = None
    roles: tuple[RoleDecl, ...] = ()
    expects: tuple[Expect, ...] = ()
    # `properties for "FILE"`: a property file of the ruleset FILE (the loader merges them)
    properties_for: Include | None = None
    # SHA-256 of the top-level file's text, set by the loader (provenance, not meaning)
    source_sha256: str | None = field(default=None, compare=False, repr=False)

    @property
    def rules(self) -> tuple[Rule, ...]:
        return tuple(r for b in self.blocks for r in b.rules)


Node = Union[
    Term, UniformPartition, TermSet, Range, InputVar, OutputVar, FactDecl, EventDecl,
    CounterDecl, MachineDecl, RoleDecl, Is, FactRef, CounterCmp, Not, And, Or, Conclusion, Rule, Block,
    Activation,
    OperatorSetting, Include, Expect, RuleSet,
]
