"""The names the language knows: shapes, operators, defuzzifiers, hedges.

This is the single catalogue the checker validates against. The compiler's
registries (jnp functions) and the reference interpreter must cover exactly these
names; a test asserts that they do.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass


@dataclass(frozen=True)
class Shape:
    name: str
    arity: int | None  # None: variadic (points: an even count >= 4; linear: 1 + n_inputs)
    # "linear" (piecewise linear: exact integration on an output), "smooth" (any other
    # membership function: an output integrates it on the `resolution` grid), or "sugeno"
    # (output-only values)
    kind: str
    params: str  # the parameter names, for docs and messages


SHAPES: dict[str, Shape] = {
    s.name: s
    for s in (
        Shape("triangle", 3, "linear", "a, b, c"),
        Shape("trapezoid", 4, "linear", "a, b, c, d"),
        Shape("left_shoulder", 2, "linear", "a, b"),
        Shape("right_shoulder", 2, "linear", "a, b"),
        Shape("points", None, "linear", "x0, y0, x1, y1, ..."),
        Shape("singleton", 1, "linear", "x"),
        Shape("gaussian", 2, "smooth", "mean, sigma"),
        Shape("bell", 3, "smooth", "width, slope, center"),
        Shape("sigmoid", 2, "smooth", "slope, center"),
        Shape("s_shape", 2, "smooth", "a, b"),
        Shape("z_shape", 2, "smooth", "a, b"),
        Shape("pi_shape", 4, "smooth", "a, b, c, d"),
        Shape("ramp", 2, "smooth", "start, end"),
        Shape("rectangle", 2, "smooth", "start, end"),
        Shape("binary", 2, "smooth", "start, direction"),
        Shape("cosine", 2, "smooth", "center, width"),
        Shape("concave", 2, "smooth", "inflection, end"),
        Shape("spike", 2, "smooth", "center, width"),
        Shape("semi_ellipse", 2, "smooth", "start, end"),
        Shape("arc", 2, "smooth", "start, end"),
        Shape("gaussian_product", 4, "smooth", "mean_a, sigma_a, mean_b, sigma_b"),
        Shape("sigmoid_difference", 4, "smooth", "left, rising, falling, right"),
        Shape("sigmoid_product", 4, "smooth", "left, rising, falling, right"),
        Shape("constant", 1, "sugeno", "c"),
        Shape("linear", None, "sugeno", "c0, c1, ..., cn (one per input, declaration order)"),
        Shape("function", None, "sugeno", '"formula" (a string: inputs by name, docs/language.md)'),
        Shape("membership", None, "smooth", '"formula" (a string of x, the variable\'s value)'),
    )
}

# Shapes that make an output Sugeno: the output-only values, and `singleton`, a constant on an
# output (on an input, a piecewise-linear spike of kind "linear").
SUGENO_OUTPUT_SHAPES = tuple(n for n, s in SHAPES.items() if s.kind == "sugeno") + ("singleton",)
# The membership shapes an output integrates in closed form (the rest go on its grid).
PIECEWISE_LINEAR = tuple(n for n, s in SHAPES.items()
                         if s.kind == "linear" and n not in SUGENO_OUTPUT_SHAPES)


def output_kind(shapes: Iterable[str]) -> str | None:
    """"sugeno" when every term shape is a Sugeno value, "mamdani" when none is, None when
    the two are mixed (an error the checker reports; no later stage sees such an output)."""
    sugeno = {shape in SUGENO_OUTPUT_SHAPES for shape in shapes}
    if sugeno == {True}:
        return "sugeno"
    return "mamdani" if sugeno <= {False} else None


HEDGES = ("not", "very", "somewhat", "extremely", "seldom")

# A block's activation method (fuzzylite's), general first: the default, every rule triggered.
ACTIVATIONS = ("general", "first", "last", "highest", "lowest", "proportional", "threshold")
COUNTED_ACTIVATIONS = ("first", "last", "highest", "lowest")  # take `activation M N`
ABOVE_ACTIVATIONS = ("first", "last")  # take `above T`
ACTIVATION_COMPARISONS = ("<", "<=", "==", "!=", ">=", ">")
# What a method's omitted numbers are (fuzzylite's defaults): N = 1, above 0, threshold > 0.
ACTIVATION_DEFAULTS = {"count": 1, "above": 0.0, "comparison": ">", "value": 0.0}

# The reserved words of grammar.lark (a test keeps the two in step): never names.
KEYWORDS = frozenset(
    "ruleset include operators terms uniform input output in from uses default hold defuzzifier "
    "fact event above counter counts rearm below gap repeat ticks rule reset when block activation "
    "if then "
    "is not and or with any very somewhat extremely seldom machine sensor drives role "
    "expect properties for increasing decreasing no while after within where".split()
)
# Words of the grammar in one place only (`default nan`), ordinary names everywhere else.
CONTEXT_WORDS = frozenset({"nan"})
# The keywords that begin a top-level item, in the grammar's order (then `rule`, which
# belongs in a block but is often typed at the top level).
ITEM_KEYWORDS = ("ruleset", "include", "machine", "role", "operators", "terms", "input", "output",
                 "fact", "event", "counter", "block", "expect", "properties", "rule")

T_NORMS = (
    "min", "product", "bounded_difference", "drastic", "einstein", "hamacher", "nilpotent_min",
)
S_NORMS = (
    "max", "probabilistic_sum", "bounded_sum", "drastic", "einstein_sum", "hamacher_sum",
    "nilpotent_max", "normalized_sum", "unbounded_sum",
)
# Any t-norm implies (fuzzylite's implication); min and product keep outputs exact (§5.1).
IMPLICATIONS = T_NORMS
EXACT_IMPLICATIONS = ("min", "product")
MAMDANI_DEFUZZIFIERS = ("centroid", "bisector", "mean_of_maximum", "smallest_of_maximum",
                        "largest_of_maximum")
SUGENO_DEFUZZIFIERS = ("weighted_average", "weighted_sum")
# Aggregations whose piecewise-linear Mamdani sets the kernel defuzzifies in closed form.
EXACT_AGGREGATIONS = ("max", "bounded_sum", "unbounded_sum", "normalized_sum")
DEFUZZIFIERS = MAMDANI_DEFUZZIFIERS + SUGENO_DEFUZZIFIERS
# An output's own `defuzzifier tsukamoto` (never the ruleset-wide setting): the weighted
# average over rules of each concluded term's inverse at the rule's strength (semantics.md
# §5.4), for membership-function terms that are monotone, TSUKAMOTO_SHAPES.
TSUKAMOTO = "tsukamoto"
TSUKAMOTO_SHAPES = ("ramp", "left_shoulder", "right_shoulder", "s_shape", "z_shape", "sigmoid",
                    "concave", "arc")


def output_defuzzifiers(kind: str) -> tuple[str, ...]:
    """What an output's own `defuzzifier` may name: kind "sugeno" or Mamdani."""
    return SUGENO_DEFUZZIFIERS if kind == "sugeno" else MAMDANI_DEFUZZIFIERS + (TSUKAMOTO,)


def chosen_defuzzifier(own: str | None, ruleset_wide, sugeno: bool) -> str:
    """The defuzzifier an output uses: its own; else the ruleset's `defuzzifier` setting where
    it fits the output's kind; else its kind's default (centroid, weighted_average)."""
    if own is not None:
        return own
    fits = SUGENO_DEFUZZIFIERS if sugeno else MAMDANI_DEFUZZIFIERS
    return str(ruleset_wide) if ruleset_wide in fits else fits[0]

# operators { key = value }: what each key accepts and its default (the paper's min-max).
OPERATOR_KEYS: dict[str, tuple[tuple[str, ...] | None, str | int]] = {
    "and": (T_NORMS, "min"),
    "or": (S_NORMS, "max"),
    "implication": (IMPLICATIONS, "min"),
    "aggregation": (S_NORMS, "max"),
    "defuzzifier": (DEFUZZIFIERS, "centroid"),
    "resolution": (None, 1001),  # grid points for outputs that are not piecewise linear
}

COUNTER_OPS = (">=", ">", "<=", "<", "==")

EVENT_THRESHOLD = 0.5  # default `above` of events and counters
RESET_THRESHOLD = 0.5  # a counter resets in a tick where its reset degree is >= this
# The largest `gap N ticks` (27 hours at 100 Hz). Below 2**24, so a float32 parameter
# table holds every allowed N exactly.
MAX_GAP_TICKS = 10_000_000


# A Sugeno output whose ruleset writes no `aggregation` adds the strengths of the rules that
# share one of its terms: Σ_r α_r z_r / Σ_r α_r, the Takagi-Sugeno weighted average over rules
# (MATLAB's and fuzzylite's `aggregation: none`). Mamdani outputs, facts and events keep max.
SUGENO_AGGREGATION = "unbounded_sum"


def operator_defaults() -> dict[str, str | int]:
    return {k: default for k, (_, default) in OPERATOR_KEYS.items()}


def sugeno_aggregation(written: dict[str, str | int]) -> str:
    """The aggregation of a Sugeno output, given the operator settings a ruleset writes."""
    return str(written.get("aggregation", SUGENO_AGGREGATION))
