"""Hypothesis strategies for valid (checker-clean) rulesets and their input rows.

``rulesets()`` builds ``digfuzz.dsl.ast.RuleSet`` values directly, not text, so the
same values drive the parse/format round trip, the reference interpreter and the
kernel. Every field is something the text language can express: finite floats,
printable descriptions without quotes, identifiers that are not keywords.

Construction order keeps the result valid by design rather than by filtering:
names first (globally unique), then universes, term sets, variables, facts in
layers (a rule concluding a fact of layer L only reads facts of layers < L, so the
fact graph is acyclic whatever the source order), then rules, then coverage rules
for any output/fact/event no rule concluded yet, then counters over numbered or
named rules. ``bindings`` adds what a ruleset binds on a machine: any syntax
(``"any"``: for the round trip), or bindings that pass the contract with a shipped
profile (its name: every input reads a signal through a scale of its dimension that
covers its range, every output drives a channel of its own, every role is bound).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import unicodedata
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

from hypothesis import strategies as st

from digfuzz.compiler import reference_math as rm
from digfuzz.contract import load_profile
from digfuzz.contract import units as contract_units
from digfuzz.dsl import vocabulary as voc
from digfuzz.dsl.ast import (
    HOLD, And, Block, Conclusion, CounterCmp, CounterDecl, EventDecl, Expect, FactDecl, FactRef,
    InputVar, Is, MachineDecl, Not, OperatorSetting, Or, OutputVar, Range, RoleDecl, Rule,
    RuleSet, Term, TermSet, UniformPartition,
)
from digfuzz.dsl.expand import expand_variable

KEYWORDS = voc.KEYWORDS
# Vocabulary words and number-like words are legal identifiers in principle, but a
# generator gains nothing from them and they make failures harder to read.
RESERVED = KEYWORDS | set(voc.SHAPES) | set(voc.T_NORMS) | set(voc.S_NORMS) | set(
    voc.DEFUZZIFIERS) | set(voc.OPERATOR_KEYS) | {"inf", "nan", "infinity", "true", "false"}

_FIRST = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZαβγδθλμξρστφωΔΘΛΣΦΩ"
_REST = _FIRST + "0123456789_"
_DESC_ALPHABET = (
    "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789 .,;:-+()/%°αβΔθ"
)
UNITS = tuple(contract_units.UNITS)  # the vocabulary: any other unit is a checker error

PIECEWISE_INPUT_SHAPES = ("triangle", "trapezoid", "left_shoulder", "right_shoulder",
                          "points", "singleton")
SMOOTH_SHAPES = ("gaussian", "bell", "sigmoid", "s_shape", "z_shape", "pi_shape")
# fuzzylite's further families (docs/language.md §2), drawn by their own tests
# (tests/compiler/test_extended_shapes.py, tests/interchange) and not by the shared ruleset
# draws: the float32 bound of those (docs/semantics.md §5.3) assumes memberships without
# steps, and binary and rectangle jump by 1 where a float32 input crosses an edge
EXTENDED_SHAPES = ("ramp", "rectangle", "binary", "cosine", "concave", "spike", "semi_ellipse",
                   "arc", "gaussian_product", "sigmoid_difference", "sigmoid_product")
PIECEWISE_MAMDANI_SHAPES = ("triangle", "trapezoid", "left_shoulder", "right_shoulder", "points")
SUGENO_SHAPES = ("constant", "linear", "singleton")

# Breakpoints mostly on a coarse grid (ties and shared breakpoints are the edge cases
# worth hitting), sometimes anywhere.
_GRID = tuple(k / 16 for k in range(17))


@st.composite
def _expects(draw, ctx: _Ctx, events: list[str], counters: list[str], names: list[str]):
    """0-3 checker-clean properties (`expect` lines) of every kind the ruleset allows."""
    kinds = ["bound", "range", "monotone", "slope"] + ["never"] * bool(events) + \
        ["after"] * bool(events and counters)
    out = []
    for k in range(draw(st.integers(0, 3))):
        kind = _pick(draw, kinds)
        name = names[k] if draw(st.booleans()) else None
        premise = draw(st.none() | _exprs(ctx, 99, True, 1))
        out_var = _pick(draw, ctx.outputs)
        u = out_var.universe
        if kind == "bound":
            out.append(Expect("bound", out_var.name, name, premise,
                              draw(st.sampled_from(("<", "<=", ">", ">="))),
                              draw(_floats(u.lo, u.hi))))
        elif kind == "range":
            lo, hi = sorted(draw(st.lists(_floats(u.lo, u.hi), min_size=2, max_size=2)))
            out.append(Expect("range", out_var.name, name, premise, range=Range(lo, hi)))
        elif kind == "monotone":
            out.append(Expect("monotone", out_var.name, name, premise,
                              wrt=_pick(draw, ctx.inputs).name,
                              direction=draw(st.sampled_from(("increasing", "decreasing")))))
        elif kind == "slope":
            wrt = _pick(draw, ctx.inputs).name
            if ("d" + out_var.name).lower() in RESERVED or ("d" + wrt).lower() in RESERVED:
                continue
            out.append(Expect("slope", out_var.name, name, premise,
                              draw(st.sampled_from(("<=", "<"))), draw(_floats(0.0, 100.0)),
                              wrt=wrt))
        elif kind == "never":
            out.append(Expect("never", _pick(draw, events), name,
                              premise if premise is not None else draw(_exprs(ctx, 99, True, 1))))
        else:
            out.append(Expect("after", _pick(draw, events), name, counter=_pick(draw, counters),
                              count=draw(st.integers(1, 10)), ticks=draw(st.integers(1, 1000))))
    return out


def identifiers() -> st.SearchStrategy[str]:
    return _IDENTIFIERS


def _identifiers() -> st.SearchStrategy[str]:
    name = st.builds(
        lambda a, b: a + b,
        st.sampled_from(_FIRST),
        st.text(alphabet=_REST, max_size=5),
    )
    return name.filter(lambda s: s.lower() not in RESERVED and unicodedata.is_normalized("NFKC", s))


_IDENTIFIERS = _identifiers()


def descriptions() -> st.SearchStrategy[str | None]:
    text = st.text(alphabet=_DESC_ALPHABET, min_size=1, max_size=24).map(str.strip).filter(bool)
    return st.none() | text


def _floats(lo: float, hi: float) -> st.SearchStrategy[float]:
    # No subnormals: XLA on CPU flushes them to zero, a platform detail, not a semantic one.
    return st.floats(lo, hi, allow_subnormal=False)


def _pick(draw, seq):
    """draw(st.sampled_from(seq)) without building a new strategy per call (much faster)."""
    return seq[draw(st.integers(0, len(seq) - 1))]


def _unit_fractions() -> st.SearchStrategy[float]:
    return st.sampled_from(_GRID) | _floats(0.0, 1.0)


def universes() -> st.SearchStrategy[Range]:
    """A few shared universes (so term sets with explicit terms can be shared) and some arbitrary ones."""
    common = st.sampled_from(((0.0, 1.0), (-1.0, 1.0), (0.0, 10.0), (-5.0, 20.0), (0.0, 100.0)))
    lo = st.integers(-50, 50).map(float) | _floats(-100.0, 100.0)
    width = st.sampled_from((1.0, 2.0, 4.0, 10.0, 50.0)) | _floats(0.5, 200.0)
    arbitrary = st.tuples(lo, width).map(lambda t: (t[0], t[0] + t[1]))
    return (common | arbitrary).map(lambda t: Range(t[0], t[1]))


def _at(u: Range, frac: float) -> float:
    # Exact end points: lo + 1.0 * (hi - lo) need not round to hi.
    if frac <= 0.0:
        return u.lo
    if frac >= 1.0:
        return u.hi
    return u.lo + frac * (u.hi - u.lo)


@st.composite
def _sorted_points(draw, u: Range, n: int, strict: bool = False):
    """n non-decreasing breakpoints inside u with distinct ends (strictly increasing when
    strict). A draw that breaks this falls back to evenly spaced points rather than
    being filtered, which keeps generation fast."""
    xs = [_at(u, f) for f in sorted(draw(st.lists(_unit_fractions(), min_size=n, max_size=n)))]
    bad = xs[-1] <= xs[0] or (strict and any(b <= a for a, b in zip(xs, xs[1:])))
    return [_at(u, k / (n - 1)) for k in range(n)] if bad else xs


@st.composite
def membership_terms(draw, name: str, u: Range, shape: str) -> Term:
    """A membership-function term with valid parameters inside universe u."""
    span = u.hi - u.lo
    if shape == "triangle":
        p = draw(_sorted_points(u, 3))
    elif shape == "trapezoid":
        p = draw(_sorted_points(u, 4))
    elif shape in ("left_shoulder", "right_shoulder", "s_shape", "z_shape"):
        p = draw(_sorted_points(u, 2, strict=True))
    elif shape == "points":
        n = draw(st.integers(2, 5))
        xs = draw(_sorted_points(u, n, strict=True))
        ys = draw(st.lists(st.sampled_from((0.0, 0.25, 0.5, 1.0)) | _floats(0.0, 1.0),
                           min_size=n, max_size=n))
        if max(ys) == 0.0:
            ys[draw(st.integers(0, n - 1))] = 1.0  # a term that is never true is a checker warning
        p = [v for xy in zip(xs, ys) for v in xy]
    elif shape == "singleton":
        p = [_at(u, draw(_unit_fractions()))]
    elif shape == "gaussian":
        p = [_at(u, draw(_unit_fractions())), span * draw(_floats(0.02, 0.5))]
    elif shape == "bell":
        p = [span * draw(_floats(0.02, 0.5)), draw(st.sampled_from((0.5, 1.0, 2.0, 3.0))),
             _at(u, draw(_unit_fractions()))]
    elif shape == "sigmoid":
        slope = draw(_floats(0.5, 20.0)) / span * draw(st.sampled_from((-1.0, 1.0)))
        p = [slope, _at(u, draw(_unit_fractions()))]
    elif shape == "pi_shape":
        p = draw(_sorted_points(u, 4))
        if p[1] <= p[0] or p[3] <= p[2]:
            p = [_at(u, f) for f in (0.0, 0.25, 0.75, 1.0)]
    elif shape in EXTENDED_SHAPES:
        p = draw(_extended_params(u, shape))
    else:
        raise ValueError(f"not a membership shape: {shape}")
    return Term(name, shape, tuple(float(v) for v in p))


@st.composite
def _extended_params(draw, u: Range, shape: str) -> list[float]:
    """Valid parameters of one of EXTENDED_SHAPES, its positions inside u."""
    span = u.hi - u.lo
    a, b = draw(_sorted_points(u, 2, strict=True))
    if draw(st.booleans()) and shape not in ("gaussian_product", "sigmoid_product"):
        a, b = b, a  # the falling (or mirrored) form
    at = _at(u, draw(_unit_fractions()))
    width = span * draw(_floats(0.05, 1.0))
    slope = draw(_floats(2.0, 40.0)) / span
    if shape in ("cosine", "spike"):
        return [at, width]
    if shape == "binary":
        return [at, draw(st.sampled_from((1.0, -1.0)))]
    if shape == "gaussian_product":
        return [a, width / 4, b, span * draw(_floats(0.02, 0.5))]
    # two sigmoids a quarter of the universe apart at least: closer ones cancel to 0
    left = _at(u, draw(_floats(0.0, 0.4)))
    right = left + span * draw(_floats(0.25, 0.6))
    if shape == "sigmoid_difference":
        return [left, slope, slope * draw(st.sampled_from((1.0, 2.0))), right]
    if shape == "sigmoid_product":
        return [left, slope, -slope, right]
    return [a, b]  # ramp, rectangle, concave, semi_ellipse, arc


@st.composite
def sugeno_terms(draw, name: str, u: Range, input_universes: Sequence[Range]) -> Term:
    """constant / singleton inside u; linear whose value over the whole input box stays in u."""
    shape = draw(st.sampled_from(SUGENO_SHAPES))
    if shape in ("constant", "singleton"):
        return Term(name, shape, (_at(u, draw(_unit_fractions())),))
    n = len(input_universes)
    share = (u.hi - u.lo) / max(n, 1)
    coefs = []
    for iu in input_universes:
        s = draw(st.sampled_from((0.0, 0.5, -0.5, 1.0, -1.0)) | _floats(-1.0, 1.0))
        coefs.append(s * share / (iu.hi - iu.lo))
    # The extremes of c0 + sum(c_i x_i) over the box, then a c0 that keeps them in u.
    lo_sum = sum(min(c * iu.lo, c * iu.hi) for c, iu in zip(coefs, input_universes))
    hi_sum = sum(max(c * iu.lo, c * iu.hi) for c, iu in zip(coefs, input_universes))
    slack = (u.hi - u.lo) - (hi_sum - lo_sum)
    c0 = u.lo - lo_sum + max(slack, 0.0) * draw(_floats(0.05, 0.95))
    return Term(name, "linear", (c0, *coefs))


# --- the ruleset -------------------------------------------------------------------------


@dataclass
class _Ctx:
    """What later draws need to know about earlier ones."""

    inputs: list[InputVar] = field(default_factory=list)
    outputs: list[OutputVar] = field(default_factory=list)
    term_names: dict[str, list[str]] = field(default_factory=dict)  # expanded, per variable
    terms: dict[str, dict[str, Term]] = field(default_factory=dict)  # expanded inputs' terms
    axis: dict[str, list[float]] = field(default_factory=dict)  # inputs' checker grid points
    fact_layer: dict[str, int] = field(default_factory=dict)
    events: list[str] = field(default_factory=list)
    counters: list[str] = field(default_factory=list)


def _termset_labels(ts: TermSet) -> list[str]:
    return list(ts.partition.labels if ts.partition else ()) + [t.name for t in ts.terms]


@st.composite
def _termsets(draw, names, piecewise_only: bool):
    """Term sets: uniform-only ones fit any variable; ones with explicit terms carry the
    universe their terms were drawn for and are only used by variables of that universe."""
    out = []
    for tsname in names:
        labels = draw(st.lists(identifiers(), min_size=2, max_size=4, unique=True))
        n_uniform = draw(st.sampled_from((len(labels), len(labels), 0, max(len(labels) - 1, 2))))
        partition = UniformPartition(tuple(labels[:n_uniform])) if n_uniform >= 2 else None
        rest = labels[n_uniform:] if partition else labels
        home = draw(universes()) if rest else None
        shapes = PIECEWISE_MAMDANI_SHAPES if piecewise_only else PIECEWISE_MAMDANI_SHAPES + SMOOTH_SHAPES
        terms = tuple(draw(membership_terms(lb, home, _pick(draw, shapes))) for lb in rest)
        if partition is None and not terms:
            continue
        out.append((TermSet(tsname, partition, terms), home))
    return out


@st.composite
def _variable_terms(draw, u: Range, termsets, shapes, own_min: int, sugeno_inputs=None):
    """(uses, own terms, expanded term names) for a variable of universe u."""
    fitting = [ts for ts, home in termsets if home is None or home == u]
    uses = draw(st.lists(st.sampled_from(fitting), max_size=2, unique_by=lambda t: t.name)) if (
        fitting and sugeno_inputs is None) else []
    taken = [lb for ts in uses for lb in _termset_labels(ts)]
    if len(set(taken)) != len(taken):  # two term sets sharing a label: keep the first only
        uses, taken = uses[:1], _termset_labels(uses[0])
    n_own = draw(st.integers(own_min if not uses else 0, 4))
    names = draw(st.lists(identifiers().filter(lambda s: s not in taken), min_size=n_own,
                          max_size=n_own, unique=True))
    if sugeno_inputs is not None:
        terms = [draw(sugeno_terms(nm, u, sugeno_inputs)) for nm in names]
    else:
        terms = [draw(membership_terms(nm, u, _pick(draw, shapes))) for nm in names]
    return tuple(ts.name for ts in uses), tuple(terms), taken + names


@st.composite
def _var_common(draw, u: Range):
    scale = None
    unit = None
    if draw(st.booleans()):
        s0 = draw(st.integers(-1000, 1000).map(float) | _floats(-1e4, 1e4))
        s1 = s0 + draw(st.sampled_from((1.0, 10.0, 100.0)) | _floats(0.01, 1e4)) * draw(
            st.sampled_from((1.0, -1.0)))
        if s1 != s0:
            scale = Range(s0, s1)
            unit = draw(st.none() | st.sampled_from(UNITS))
    return draw(descriptions()), scale, unit


_NUMBER = _floats(0.0, 1.0) | st.sampled_from(_GRID)


@st.composite
def _operators(draw, options: Mapping[str, Sequence] | None, defuzz_choices: Sequence[str]):
    """OperatorSetting lines. options maps a key to the values allowed for it; a key
    with one allowed value is always written."""
    settings = []
    for key, (allowed, _default) in voc.OPERATOR_KEYS.items():
        if key == "defuzzifier":
            allowed = tuple(defuzz_choices)
        elif key == "resolution":
            allowed = (51, 101, 201, 1001)
        elif key == "implication":
            # the closed-form ones; the others (on the grid) are drawn by their own tests
            allowed = tuple(voc.EXACT_IMPLICATIONS)
        if options and key in options:
            allowed = tuple(options[key])
            if len(allowed) == 1:
                settings.append(OperatorSetting(key, allowed[0]))
                continue
        if allowed and draw(st.booleans()):
            settings.append(OperatorSetting(key, _pick(draw, allowed)))
    return tuple(settings)


@st.composite
def _exprs(draw, ctx: _Ctx, max_fact_layer: int, stateful: bool, depth: int):
    """An expression over inputs, facts of layer < max_fact_layer and (stateful) counters.

    Drawn imperatively: building a fresh strategy tree per rule is what made
    generation slow."""
    facts = [f for f, layer in ctx.fact_layer.items() if layer < max_fact_layer]
    counters = ctx.counters if stateful else []
    kinds = ["is", "is", "is"] + ["fact"] * bool(facts) + ["counter"] * bool(counters)
    if depth > 0:
        kinds += ["not", "and", "and", "or", "or"]
    kind = _pick(draw, kinds)
    if kind == "is":
        var = _pick(draw, ctx.inputs)
        hedges = tuple(draw(st.lists(st.sampled_from(voc.HEDGES), max_size=2)))
        term = None if draw(st.integers(0, 9)) == 0 else _pick(draw, ctx.term_names[var.name])
        return Is(var.name, term, hedges)
    if kind == "fact":
        return FactRef(_pick(draw, facts))
    if kind == "counter":
        return CounterCmp(_pick(draw, counters), draw(st.sampled_from(voc.COUNTER_OPS)),
                          draw(st.integers(0, 3)))
    if kind == "not":
        return Not(draw(_exprs(ctx, max_fact_layer, stateful, depth - 1)))
    n = draw(st.integers(2, 3))
    ops = tuple(draw(_exprs(ctx, max_fact_layer, stateful, depth - 1)) for _ in range(n))
    return And(ops) if kind == "and" else Or(ops)


def _targets(ctx: _Ctx):
    """Every (target, term, fact layer) a conclusion can name; layer 99 for non-facts."""
    out = [(o.name, t, 99) for o in ctx.outputs for t in ctx.term_names[o.name]]
    out += [(f, None, layer) for f, layer in ctx.fact_layer.items()]
    out += [(e, None, 99) for e in ctx.events]
    return out


def _axis_points(var: InputVar, terms: Sequence[Term]) -> list[float]:
    """Universe ends, term parameters inside it and the midpoints between: where the
    checker looks for a firing (its grid), so a witness taken here is one it sees."""
    lo, hi = var.universe.lo, var.universe.hi
    marks = sorted({lo, hi, *(v for t in terms for v in t.params if lo <= v <= hi)})
    return sorted(set(marks) | {(a + b) / 2 for a, b in zip(marks, marks[1:])})


def _bounds(e, ctx: _Ctx, w: Mapping[str, float]) -> tuple[float, float]:
    """(lowest, highest) degree of e at input point w when facts may be anything in
    [0, 1] and counters any count >= 0."""
    if isinstance(e, Is):
        if e.term is None:
            mu = 1.0
        else:
            t = ctx.terms[e.var][e.term]
            mu = rm.membership(t.shape, t.params, w[e.var])
        return (rm.apply_hedges(e.hedges, mu),) * 2
    if isinstance(e, FactRef):
        return 0.0, 1.0
    if isinstance(e, CounterCmp):
        v = e.value
        always = {">=": v <= 0, ">": v < 0, "<=": False, "<": False, "==": False}[e.op]
        some = {">=": True, ">": True, "<=": v >= 0, "<": v > 0, "==": v >= 0}[e.op]
        return float(always), float(some)
    if isinstance(e, Not):
        lo, hi = _bounds(e.operand, ctx, w)
        return 1.0 - hi, 1.0 - lo
    parts = [_bounds(o, ctx, w) for o in e.operands]
    pick = min if isinstance(e, And) else max
    return pick(p[0] for p in parts), pick(p[1] for p in parts)


@st.composite
def _fireable_premise(draw, ctx: _Ctx, layer: int, stateful: bool, depth: int):
    """A premise that is > 0 somewhere on the checker's grid (a rule that can never fire
    is an error). Tries a few random premises at a random grid point, then falls back
    to ``x is T`` at a point where T is positive (every term has one on the grid)."""
    for _ in range(4):
        w = {v.name: _pick(draw, ctx.axis[v.name]) for v in ctx.inputs}
        premise = draw(_exprs(ctx, layer, stateful, depth))
        if _bounds(premise, ctx, w)[1] > 0.0:
            return premise
    var = _pick(draw, ctx.inputs)
    return Is(var.name, _pick(draw, ctx.term_names[var.name]))


@st.composite
def _rule(draw, ctx: _Ctx, conclusions, stateful: bool, max_depth: int) -> Rule:
    layer = min(layer for _, _, layer in conclusions)
    premise = draw(_fireable_premise(ctx, layer, stateful, max_depth))
    weight = draw(st.none() | st.none() | _NUMBER)
    return Rule(premise, tuple(Conclusion(t, term) for t, term, _ in conclusions), weight=weight)


@st.composite
def _rules(draw, ctx: _Ctx, n_rules: int, stateful: bool, max_depth: int) -> list[Rule]:
    targets = _targets(ctx)
    rules = []
    for _ in range(n_rules):
        k = draw(st.integers(1, 3))
        picks = list({c[0]: c for c in (_pick(draw, targets) for _ in range(k))}.values())
        rules.append(draw(_rule(ctx, picks, stateful, max_depth)))
    # Coverage: an output, fact or event no rule concludes draws a checker warning.
    concluded = {c.target for r in rules for c in r.conclusions}
    for var in [o.name for o in ctx.outputs] + list(ctx.fact_layer) + ctx.events:
        if var not in concluded:
            pick = _pick(draw, [t for t in targets if t[0] == var])
            rules.append(draw(_rule(ctx, [pick], stateful, max_depth)))
    # A fact nobody reads is dead code (a warning): let an output rule read it.
    used = set()
    for r in rules:
        used |= _fact_refs(r.premise)
    outputs = [t for t in targets if t[2] == 99]
    for f in ctx.fact_layer:
        if f not in used:
            r = draw(_rule(ctx, [_pick(draw, outputs)], stateful, max_depth - 1))
            premise = FactRef(f) if draw(st.booleans()) else And((FactRef(f), r.premise))
            rules.append(Rule(premise, r.conclusions, weight=r.weight))
    return rules


def _fact_refs(e) -> set[str]:
    if isinstance(e, FactRef):
        return {e.name}
    if isinstance(e, Not):
        return _fact_refs(e.operand)
    if isinstance(e, (And, Or)):
        return set().union(*(_fact_refs(o) for o in e.operands))
    return set()


@st.composite
def _label_rules(draw, rules: list[Rule]) -> list[Rule]:
    """Unique optional numbers and names; at least one labelled so counters have something to count."""
    numbers = draw(st.lists(st.integers(1, 99), min_size=len(rules), max_size=len(rules), unique=True))
    names = draw(st.lists(identifiers(), min_size=len(rules), max_size=len(rules), unique=True))
    out = []
    for k, (r, num, nm) in enumerate(zip(rules, numbers, names)):
        how = draw(st.sampled_from(("number", "name", "both", "none")))
        if k == 0 and how == "none":
            how = "number"
        out.append(Rule(r.premise, r.conclusions,
                        number=num if how in ("number", "both") else None,
                        name=nm if how in ("name", "both") else None, weight=r.weight))
    return out


def _counter_gaps(gaps: tuple[int, int] | None) -> st.SearchStrategy[int | None]:
    """``gap N ticks``: within ``gaps`` when given; else sometimes none, sometimes the
    edge values (0, 1 and 2 change nothing: edges are at least two ticks apart), sometimes
    anything up to the limit."""
    if gaps is not None:
        return st.integers(*gaps)
    return st.none() | st.sampled_from((0, 1, 2, 3, voc.MAX_GAP_TICKS)) | st.integers(
        0, voc.MAX_GAP_TICKS)


@st.composite
def rulesets(
    draw,
    *,
    min_inputs: int = 1, max_inputs: int = 4,
    min_outputs: int = 1, max_outputs: int = 3,
    min_rules: int = 1, max_rules: int = 8,
    mamdani_only: bool = False,
    sugeno_only: bool = False,
    piecewise_linear_only: bool = False,
    operators: Mapping[str, Sequence] | None = None,
    stateful: bool = True,
    min_counters: int = 0,
    gaps: tuple[int, int] | None = None,
    facts: bool = True,
    events: bool = True,
    termsets: bool = True,
    max_depth: int = 2,
    bindings: str | None = None,
    properties: bool = True,
) -> RuleSet:
    """A checker-clean RuleSet. ``operators`` maps operator keys to the values allowed
    (one value: always set). ``stateful=False``: no counters and no ``default hold``.
    ``gaps=(lo, hi)``: every counter gets a ``gap N ticks`` with lo <= N <= hi (default:
    sometimes one, of any valid size). ``bindings``: None, "any" or a profile name (see
    the module's doc; a profile needs facts, events and counters for its roles)."""
    profile = load_profile(bindings) if bindings not in (None, "any") else None
    if profile is not None and not (facts and events and stateful):
        raise ValueError("a ruleset bound to a machine needs facts, events and counters")
    n_in = draw(st.integers(min_inputs, max_inputs))
    n_out = draw(st.integers(min_outputs, max_outputs))
    n_fact = draw(st.integers(0, 3)) if facts else 0
    n_event = draw(st.integers(0, 2)) if events else 0
    n_counter = draw(st.integers(min(min_counters, 2), 2)) if stateful else 0
    if profile is not None:  # one of each kind for the roles, one channel per output
        n_fact, n_event, n_counter = max(n_fact, 1), max(n_event, 1), max(n_counter, 1)
        n_out = min(n_out, len(profile.channels))
    n_ts = draw(st.integers(0, 2)) if termsets else 0
    total = 1 + n_in + n_out + n_fact + n_event + n_counter + n_ts + 3 + 3  # 3 for properties
    names = draw(st.lists(identifiers(), min_size=total, max_size=total, unique=True))
    take = iter(names)

    def next_names(k):
        return [next(take) for _ in range(k)]

    rs_name = next(take)
    ctx = _Ctx()
    tsets = draw(_termsets(next_names(n_ts), piecewise_linear_only))
    in_shapes = PIECEWISE_INPUT_SHAPES + (() if piecewise_linear_only else SMOOTH_SHAPES)
    for nm in next_names(n_in):
        u = draw(universes())
        uses, terms, tnames = draw(_variable_terms(u, tsets, in_shapes, 1))
        desc, scale, unit = draw(_var_common(u))
        var = InputVar(nm, u, desc, scale, unit, uses, terms)
        ctx.inputs.append(var)
        ctx.term_names[nm] = tnames
        expanded = expand_variable(var, {ts.name: ts for ts, _ in tsets}).terms
        ctx.terms[nm] = {t.name: t for t in expanded}
        ctx.axis[nm] = _axis_points(var, expanded)

    kinds = ["mamdani"] if mamdani_only else ["sugeno"] if sugeno_only else ["mamdani", "sugeno"]
    out_shapes = PIECEWISE_MAMDANI_SHAPES + (() if piecewise_linear_only else SMOOTH_SHAPES)
    out_kinds = []
    for nm in next_names(n_out):
        kind = _pick(draw, kinds)
        u = draw(universes())
        sugeno_inputs = [v.universe for v in ctx.inputs] if kind == "sugeno" else None
        uses, terms, tnames = draw(_variable_terms(u, tsets, out_shapes, 1, sugeno_inputs))
        desc, scale, unit = draw(_var_common(u))
        defaults = [_floats(0.0, 1.0).map(lambda f, u=u: _at(u, f))]
        if stateful:
            defaults.append(st.just(HOLD))
        default = draw(st.one_of(defaults))
        out_kinds.append(kind)
        ctx.outputs.append(OutputVar(nm, u, desc, scale, unit, default, None, uses, terms))
        ctx.term_names[nm] = tnames

    # A ruleset-wide defuzzifier must suit every output that does not name its own.
    present = set(out_kinds)
    global_choices = (voc.MAMDANI_DEFUZZIFIERS if present == {"mamdani"} else
                      voc.SUGENO_DEFUZZIFIERS if present == {"sugeno"} else voc.DEFUZZIFIERS)
    ops = draw(_operators(operators, global_choices))
    global_defuzz = next((s.value for s in ops if s.key == "defuzzifier"), None)
    outs = []
    for var, kind in zip(ctx.outputs, out_kinds):
        own = voc.MAMDANI_DEFUZZIFIERS if kind == "mamdani" else voc.SUGENO_DEFUZZIFIERS
        if global_defuzz is not None and global_defuzz not in own:
            defuzz = _pick(draw, own)
        else:
            defuzz = None if draw(st.integers(0, 2)) else _pick(draw, own)
        outs.append(OutputVar(var.name, var.universe, var.description, var.scale, var.unit,
                              var.default, defuzz, var.uses, var.terms))
    ctx.outputs = outs

    fact_decls = [FactDecl(nm, draw(descriptions())) for nm in next_names(n_fact)]
    for k, f in enumerate(fact_decls):
        ctx.fact_layer[f.name] = draw(st.integers(1, k + 1))
    event_decls = [EventDecl(nm, draw(st.sampled_from((0.5, 0.25, 1.0)) | _floats(0.05, 1.0)),
                             draw(descriptions())) for nm in next_names(n_event)]
    ctx.events = [e.name for e in event_decls]
    counter_names = next_names(n_counter)
    ctx.counters = counter_names

    n_rules = draw(st.integers(min_rules, max_rules))
    rules = draw(_label_rules(draw(_rules(ctx, n_rules, stateful, max_depth))))
    rules = draw(st.permutations(rules))

    counters = []
    labelled = [r for r in rules if r.number is not None or r.name is not None]
    for nm in counter_names:
        r = _pick(draw, labelled)
        ref = r.number if r.number is not None and (r.name is None or draw(st.booleans())) else r.name
        reset = draw(st.none() | _exprs(ctx, 99, True, 1))
        threshold = draw(st.sampled_from((0.5, 0.3, 0.9)) | _floats(0.05, 1.0))
        # sometimes a re-arm level: 0, equal to T, or anywhere in [0, T]
        rearm = draw(st.none() | st.sampled_from((0.0, threshold)) | _floats(0.0, threshold))
        # sometimes a repeat: every tick, a few ticks, or anything up to the limit
        repeat = draw(st.none() | st.sampled_from((1, 2, 3)) | st.integers(1, voc.MAX_GAP_TICKS))
        counters.append(CounterDecl(nm, ref, threshold, reset, rearm=rearm,
                                    gap=draw(_counter_gaps(gaps)), repeat=repeat))

    block_names = next_names(3)
    n_blocks = draw(st.integers(1, min(3, len(rules))))
    cuts = sorted(draw(st.lists(st.integers(1, len(rules) - 1), min_size=n_blocks - 1,
                                max_size=n_blocks - 1, unique=True))) if n_blocks > 1 else []
    bounds = [0, *cuts, len(rules)]
    blocks = tuple(Block(block_names[k], tuple(rules[bounds[k]:bounds[k + 1]]))
                   for k in range(len(bounds) - 1))

    used_sets = {u for v in (*ctx.inputs, *ctx.outputs) for u in v.uses}  # unused: a warning
    ruleset = RuleSet(
        name=rs_name, description=draw(descriptions()), operators=ops,
        termsets=tuple(ts for ts, _ in tsets if ts.name in used_sets), inputs=tuple(ctx.inputs), outputs=tuple(ctx.outputs),
        facts=tuple(fact_decls), events=tuple(event_decls), counters=tuple(counters), blocks=blocks,
    )
    if properties:
        ruleset = replace(ruleset, expects=tuple(draw(_expects(
            ctx, [e.name for e in event_decls], [c.name for c in counters], next_names(3)))))
    if bindings == "any":
        ruleset = draw(_any_bindings(ruleset))
    elif profile is not None:
        ruleset = draw(_profile_bindings(ruleset, profile))
    return without_subnormals(ruleset)


def _dotted() -> st.SearchStrategy[str]:
    return st.builds(lambda a, b: f"{a}.{b}", identifiers(), identifiers())


@st.composite
def _any_bindings(draw, ruleset: RuleSet) -> RuleSet:
    """Whatever the syntax allows: a machine line or none, some inputs and outputs bound,
    role lines naming anything (not checker-clean; for the round trip)."""
    machine = draw(st.none() | st.sampled_from(("lab", "20t", "x1")).map(MachineDecl)
                   | identifiers().map(MachineDecl))
    maybe = st.none() | _dotted()
    inputs = tuple(dataclasses.replace(v, sensor=draw(maybe)) for v in ruleset.inputs)
    outputs = tuple(dataclasses.replace(v, drives=draw(maybe)) for v in ruleset.outputs)
    declared = [d.name for d in (*ruleset.facts, *ruleset.events, *ruleset.counters,
                                 *ruleset.inputs)]
    target = st.sampled_from(declared) | identifiers() if declared else identifiers()
    roles = tuple(draw(st.lists(st.builds(RoleDecl, identifiers(), target), max_size=3)))
    return dataclasses.replace(ruleset, machine=machine, inputs=inputs, outputs=outputs,
                               roles=roles)


def _units_of(dimension: str) -> list[str | None]:
    found: list[str | None] = [u.symbol for u in contract_units.UNITS.values()
                               if u.dimension == dimension]
    return found + [None] if dimension == "fraction" else found  # no unit: a plain number


@st.composite
def _profile_bindings(draw, ruleset: RuleSet, profile) -> RuleSet:
    """Bindings that pass the contract with ``profile``."""
    inputs = []
    for var in ruleset.inputs:
        signal = _pick(draw, profile.signals)
        unit = _pick(draw, _units_of(signal.dimension))
        factor = contract_units.si_factor(unit)
        lo, hi = signal.lo / factor, signal.hi / factor
        wider = draw(st.sampled_from((0.0, 0.0, 0.1)) | _floats(0.0, 0.5)) * (hi - lo)
        s0, s1 = lo - wider * draw(_unit_fractions()), hi + wider * draw(_unit_fractions())
        if draw(st.booleans()):
            s0, s1 = s1, s0  # a falling scale: s0 -> lo of the universe
        inputs.append(dataclasses.replace(var, sensor=signal.name, scale=Range(s0, s1),
                                          unit=unit))
    outputs = []
    channels = draw(st.permutations(profile.channels))
    for var, channel in zip(ruleset.outputs, channels):
        scale, unit = var.scale, var.unit
        if scale is not None or draw(st.booleans()):
            scale = scale or Range(-1.0, 1.0)
            unit = _pick(draw, _units_of(channel.dimension))
        outputs.append(dataclasses.replace(var, drives=channel.name, scale=scale, unit=unit))
    kinds = {"fact": ruleset.facts, "event": ruleset.events, "counter": ruleset.counters}
    roles = tuple(RoleDecl(role.name, _pick(draw, kinds[role.kind]).name)
                  for role in profile.roles)
    return dataclasses.replace(ruleset, machine=MachineDecl(profile.name), inputs=tuple(inputs),
                               outputs=tuple(outputs), roles=tuple(draw(st.permutations(roles))))


def map_floats(node, f):
    """The same AST value with every float x replaced by f(x) (tuples and dataclasses
    rebuilt, everything else kept)."""
    if isinstance(node, float):
        return f(node)
    if isinstance(node, tuple):
        return tuple(map_floats(n, f) for n in node)
    if dataclasses.is_dataclass(node) and not isinstance(node, type):
        changes = {fl.name: map_floats(getattr(node, fl.name), f)
                   for fl in dataclasses.fields(node) if fl.init}
        return dataclasses.replace(node, **changes)
    return node


def without_subnormals(node):
    """The same value with every subnormal float (a product of draws, e.g. a tiny fraction
    of a width) flushed to 0: the text language refuses such literals (number-underflow),
    and a subnormal is no edge case the kernel is meant to see (XLA flushes them)."""
    return map_floats(node, lambda x: 0.0 if 0.0 < abs(x) < sys.float_info.min else x)


# --- input rows --------------------------------------------------------------------------


def _breakpoints(var: InputVar, termsets: Mapping[str, TermSet]) -> list[float]:
    """Term parameters that are positions on the axis (where pieces meet)."""
    pts = []
    for t in expand_variable(var, dict(termsets)).terms:
        if t.shape == "points":
            pts += list(t.params[0::2])
        elif t.shape in PIECEWISE_INPUT_SHAPES or t.shape in ("s_shape", "z_shape", "pi_shape"):
            pts += list(t.params)
    return [p for p in pts if math.isfinite(p)]


def input_values(var: InputVar, termsets: Mapping[str, TermSet] | None = None,
                 allow_nonfinite: bool = False) -> st.SearchStrategy[float]:
    """One value for input var: inside, at the edges, at breakpoints, or outside its universe."""
    u = var.universe
    width = u.hi - u.lo
    choices = [
        _floats(u.lo, u.hi),
        _floats(u.lo, u.hi),
        st.sampled_from((u.lo, u.hi, 0.5 * (u.lo + u.hi))),
        _floats(u.lo - 2 * width, u.lo) | _floats(u.hi, u.hi + 2 * width),
    ]
    bps = _breakpoints(var, termsets or {})
    if bps:
        choices.append(st.sampled_from(bps))
    if allow_nonfinite:
        choices.append(st.sampled_from((math.nan, math.inf, -math.inf)))
    return st.one_of(choices)


def input_rows(ruleset: RuleSet, n: int | st.SearchStrategy[int], *,
               allow_nonfinite: bool = False) -> st.SearchStrategy[list[dict[str, float]]]:
    """A batch of n rows (dicts name -> value). Non-finite values only when allow_nonfinite."""
    termsets = {ts.name: ts for ts in ruleset.termsets}
    row = st.fixed_dictionaries({v.name: input_values(v, termsets, allow_nonfinite)
                                 for v in ruleset.inputs})
    size = n if isinstance(n, st.SearchStrategy) else st.just(n)
    return size.flatmap(lambda k: st.lists(row, min_size=k, max_size=k))


def rows_to_array(ruleset: RuleSet, rows: Sequence[Mapping[str, float]]):
    """(N, n_inputs) float64 array in input declaration order, for the kernel."""
    import numpy as np

    names = [v.name for v in ruleset.inputs]
    return np.array([[float(r[nm]) for nm in names] for r in rows], dtype=np.float64).reshape(
        len(rows), len(names))


def drawn_rulesets(options: Mapping, n: int, last: bool = False) -> list[RuleSet]:
    """n rulesets drawn once, derandomised, outside any test: fixed pools for tests whose
    cost is compiling a kernel. ``last`` takes the final draws (the first ones are the
    strategy's minimal examples)."""
    return drawn(rulesets(**options), n, last)


def drawn(strategy: st.SearchStrategy, n: int, last: bool = False) -> list:
    """n values of any strategy drawn once, derandomised, outside any test (see
    drawn_rulesets)."""
    from hypothesis import HealthCheck, Phase, given, settings

    found: list = []

    @settings(max_examples=n, derandomize=True, database=None, deadline=None,
              phases=[Phase.generate], suppress_health_check=list(HealthCheck))
    @given(strategy)
    def collect(value):
        found.append(value)

    collect()
    return found[-n:] if last else found[:n]
