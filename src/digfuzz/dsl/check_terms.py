"""Checks of declarations: names, universes, term sets, terms and output kinds."""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

from ..errors import DiagnosticSink
from . import ast, extended_shapes
from .check_numbers import MAX_RESOLUTION, MIN_RESOLUTION, check_range_width, usable_universe
from .check_numbers import ruleset_numbers, zero_term_problem
from .expand import termset_terms
from .formula import FORMULA_SHAPES
from .names import check_names, did_you_mean
from .vocabulary import (
    DEFUZZIFIERS, MAMDANI_DEFUZZIFIERS, OPERATOR_KEYS, S_NORMS, SHAPES, SUGENO_AGGREGATION,
    SUGENO_OUTPUT_SHAPES, TSUKAMOTO, TSUKAMOTO_SHAPES, output_defuzzifiers,
)
from .vocabulary import output_kind as voc_output_kind


@dataclass
class Scope:
    """What the declarations define, for the rule checks."""

    inputs: dict[str, ast.InputVar] = field(default_factory=dict)
    outputs: dict[str, ast.OutputVar] = field(default_factory=dict)
    facts: dict[str, ast.FactDecl] = field(default_factory=dict)
    events: dict[str, ast.EventDecl] = field(default_factory=dict)
    counters: dict[str, ast.CounterDecl] = field(default_factory=dict)
    termsets: dict[str, ast.TermSet] = field(default_factory=dict)
    terms: dict[str, dict[str, ast.Term]] = field(default_factory=dict)  # variable -> terms
    kinds: dict[str, str] = field(default_factory=dict)  # output -> "mamdani" | "sugeno"
    has_includes: bool = False  # unresolved includes: parse() output, not load()'s

    @property
    def variables(self):
        return {**self.inputs, **self.outputs}


def check_finite(ruleset: ast.RuleSet, sink: DiagnosticSink) -> None:
    for value, span, what in ruleset_numbers(ruleset):
        if isinstance(value, float) and not math.isfinite(value):
            sink.error("non-finite", f"{what} is not a finite number", span,
                       "numbers must be finite (1e308 is the largest)")


def declare_names(ruleset: ast.RuleSet, sink: DiagnosticSink) -> Scope:
    """Variables, facts, events and counters share one namespace; term sets have their own.
    Names that look alike or mix scripts draw warnings (names.check_names)."""
    scope = Scope(has_includes=bool(ruleset.includes))
    check_names(ruleset, sink)
    seen: dict[str, str] = {}
    groups = (("input", ruleset.inputs, scope.inputs), ("output", ruleset.outputs, scope.outputs),
              ("fact", ruleset.facts, scope.facts), ("event", ruleset.events, scope.events),
              ("counter", ruleset.counters, scope.counters))
    for kind, decls, table in groups:
        for decl in decls:
            if decl.name in seen:
                sink.error("duplicate-name", f"'{decl.name}' is already declared as {seen[decl.name]}",
                           decl.span, "every variable, fact, event and counter needs its own name")
                continue
            seen[decl.name] = f"an {kind}" if kind[0] in "aeiou" else f"a {kind}"
            table[decl.name] = decl
    for ts in ruleset.termsets:
        if ts.name in scope.termsets:
            sink.error("duplicate-termset", f"term set '{ts.name}' is declared twice", ts.span)
        else:
            scope.termsets[ts.name] = ts
    return scope


def check_operators(ruleset: ast.RuleSet, sink: DiagnosticSink) -> None:
    seen = set()
    for s in ruleset.operators:
        if s.key not in OPERATOR_KEYS:
            sink.error("unknown-operator-key", f"unknown operator setting '{s.key}'", s.span,
                       did_you_mean(s.key, OPERATOR_KEYS) or f"one of {', '.join(OPERATOR_KEYS)}")
            continue
        if s.key in seen:
            sink.error("duplicate-operator", f"operator '{s.key}' is set twice", s.span)
        seen.add(s.key)
        allowed, _ = OPERATOR_KEYS[s.key]
        if allowed is None:  # resolution
            if not isinstance(s.value, int) or not MIN_RESOLUTION <= s.value <= MAX_RESOLUTION:
                sink.error("bad-resolution", f"resolution must be a whole number in "
                           f"[{MIN_RESOLUTION}, {MAX_RESOLUTION}], not {s.value}", s.span,
                           "grid points per output that is not piecewise linear; 1001 is the "
                           "default")
        elif s.value not in allowed:
            code = "unknown-defuzzifier" if s.key == "defuzzifier" else "unknown-operator"
            sink.error(code, f"'{s.value}' is not a valid '{s.key}'", s.span,
                       did_you_mean(str(s.value), allowed) or f"one of {', '.join(allowed)}")


def check_universe(var, sink: DiagnosticSink) -> bool:
    ok = var.universe.lo < var.universe.hi
    if not ok:
        sink.error("empty-universe", f"universe of '{var.name}' is empty: [{var.universe.lo}, "
                   f"{var.universe.hi}]", var.universe.span, "write [lo, hi] with lo < hi")
    if var.scale is not None and not var.scale.lo != var.scale.hi:
        sink.error("empty-scale", f"sensor scale of '{var.name}' maps one value onto the universe",
                   var.scale.span, "write from [s0, s1] with s0 != s1")
    check_range_width(var, sink)
    return ok and usable_universe(var.universe)


def shape_problem(term: ast.Term, n_inputs: int) -> tuple[str, str] | None:
    """(code, message) for a term whose parameters do not make a valid shape."""
    p, shape = term.params, SHAPES[term.shape]
    if (term.shape in FORMULA_SHAPES) != (term.formula is not None):
        return "wrong-arity", (f"{term.shape} takes one formula string"
                               if term.shape in FORMULA_SHAPES
                               else f"{term.shape} takes numbers ({shape.params}), not a string")
    if term.formula is not None:
        return None
    if shape.arity is not None and len(p) != shape.arity:
        return "wrong-arity", (f"{term.shape} takes {shape.arity} parameter(s) ({shape.params}), "
                               f"got {len(p)}")
    if term.shape == "linear" and len(p) != n_inputs + 1:
        return "linear-arity", (f"linear takes 1 + {n_inputs} coefficients (one per input), "
                                f"got {len(p)}")
    if term.shape == "points" and (len(p) < 4 or len(p) % 2):
        return "wrong-arity", f"points takes an even number >= 4 of values, got {len(p)}"
    if not all(math.isfinite(v) for v in p):
        return None  # reported by check_finite
    checks = {
        "triangle": lambda: p[0] <= p[1] <= p[2] and p[0] < p[2],
        "trapezoid": lambda: p[0] <= p[1] <= p[2] <= p[3] and p[0] < p[3],
        "left_shoulder": lambda: p[0] < p[1],
        "right_shoulder": lambda: p[0] < p[1],
        "points": lambda: all(a < b for a, b in zip(p[0::2], p[2::2]))
        and all(0 <= y <= 1 for y in p[1::2]),
        "gaussian": lambda: p[1] > 0,
        "bell": lambda: p[0] != 0 and p[1] > 0,
        "sigmoid": lambda: p[0] != 0,
        "s_shape": lambda: p[0] < p[1],
        "z_shape": lambda: p[0] < p[1],
        "pi_shape": lambda: p[0] < p[1] <= p[2] < p[3],
    }
    rule = {"triangle": "a <= b <= c and a < c", "trapezoid": "a <= b <= c <= d and a < d",
            "points": "x strictly increasing and every y in [0, 1]", "gaussian": "sigma > 0",
            "bell": "width != 0 and slope > 0", "sigmoid": "slope != 0",
            "pi_shape": "a < b <= c < d"}.get(term.shape, "a < b")
    if term.shape in checks and not checks[term.shape]():
        return "degenerate-term", f"{term.shape}{tuple(p)} is degenerate: needs {rule}"
    valid = extended_shapes.VALID.get(term.shape)
    if valid and not valid[0](p):
        return "degenerate-term", f"{term.shape}{tuple(p)} is degenerate: needs {valid[1]}"
    return None


def support(term: ast.Term) -> tuple[float, float] | None:
    """Where the term can be non-zero (None: everywhere or not a membership function). A
    gaussian or bell centred outside the universe still reaches into it (MATLAB's invkine
    and membrn engines): whether it does enough is zero_term_problem's question."""
    p = term.params
    if term.shape in ("triangle", "trapezoid"):
        return p[0], p[-1]
    if term.shape in ("singleton", "constant"):
        return p[0], p[0]
    if term.shape == "points" and p[1] == 0 and p[-1] == 0:
        ys = [i for i, y in enumerate(p[1::2]) if y > 0]
        return (p[0::2][ys[0]], p[0::2][ys[-1]]) if ys else None
    return None  # gaussian, bell, ...: positive everywhere; zero_term_problem judges them


def check_term(term: ast.Term, var, n_inputs: int, sink: DiagnosticSink) -> bool:
    if term.shape not in SHAPES:
        sink.error("unknown-shape", f"unknown shape '{term.shape}' of term '{term.name}'", term.span,
                   did_you_mean(term.shape, SHAPES) or f"one of {', '.join(SHAPES)}")
        return False
    problem = shape_problem(term, n_inputs)
    if problem:
        sink.error(problem[0], f"term '{term.name}': {problem[1]}", term.span)
        return False
    if var is None:
        return True
    if SHAPES[term.shape].kind == "sugeno" and isinstance(var, ast.InputVar):
        sink.error("sugeno-on-input", f"'{term.shape}' is an output-only shape (term '{term.name}' "
                   f"of input '{var.name}')", term.span,
                   'a membership function written as a formula of x is membership("...")'
                   if term.shape == "function" else None)
        return False
    sup, u = support(term), var.universe
    if sup is not None and u.lo < u.hi and (sup[1] < u.lo or sup[0] > u.hi):
        sink.error("term-outside-universe", f"term '{term.name}' of '{var.name}' lies outside its "
                   f"universe [{u.lo}, {u.hi}]", term.span)
        return False
    zero = zero_term_problem(term, var) if SHAPES[term.shape].kind != "sugeno" else None
    if zero and zero[0] == "zero-term":
        sink.error("zero-term", zero[1], term.span, "a term that is never above 0 makes every "
                   "rule that uses it dead: move it into the universe or remove it")
        return False
    if zero:
        sink.warning("tiny-term", zero[1], term.span, "rules using it fire at degrees that a "
                     "product or a hedge turns into 0")
    return True


def variable_terms(var, scope: Scope, n_inputs: int, sink: DiagnosticSink) -> dict[str, ast.Term]:
    """The variable's terms after expansion; reports unknown sets, duplicates, bad terms."""
    expanded: list[ast.Term] = []
    for name in var.uses:
        ts = scope.termsets.get(name)
        if ts is None:
            hint = did_you_mean(name, scope.termsets) or (
                "includes are resolved by load() and 'digfuzz check', not by parse()"
                if scope.has_includes else "declare it with 'terms NAME = ...'")
            sink.error("unknown-termset", f"unknown term set '{name}' used by '{var.name}'", var.span,
                       hint)
            continue
        if ts.partition is not None and len(ts.partition.labels) < 2:
            continue  # reported once, at the term set
        if usable_universe(var.universe):
            expanded += termset_terms(ts, var.universe)
        else:
            expanded += ts.terms
    table: dict[str, ast.Term] = {}
    for term in expanded + list(var.terms):
        if term.name in table:
            sink.error("duplicate-term", f"'{var.name}' has two terms named '{term.name}'", term.span,
                       "term names of one variable, after 'uses', must differ")
            continue
        table[term.name] = term
    for term in var.terms:
        check_term(term, var, n_inputs, sink)
    for name in var.uses:  # shared terms: check them against this variable's universe
        ts = scope.termsets.get(name)
        for term in ts.terms if ts else ():
            if term.shape in SHAPES and not shape_problem(term, n_inputs):
                check_term(term, var, n_inputs, sink)
    return table


def check_termsets(ruleset: ast.RuleSet, n_inputs: int, sink: DiagnosticSink) -> None:
    for ts in ruleset.termsets:
        if ts.partition is not None:
            labels = ts.partition.labels
            if len(labels) < 2:
                sink.error("uniform-too-few", f"'uniform' needs at least two labels (term set "
                           f"'{ts.name}')", ts.partition.span)
            for dup in sorted(x for x, k in Counter(labels).items() if k > 1):
                sink.error("duplicate-term", f"term set '{ts.name}' has two terms named '{dup}'",
                           ts.partition.span)
        for term in ts.terms:
            check_term(term, None, n_inputs, sink)


def output_kind(var: ast.OutputVar, terms: dict[str, ast.Term], sink: DiagnosticSink) -> str:
    known = [t for t in terms.values() if t.shape in SHAPES]
    kind = voc_output_kind(t.shape for t in known)
    if kind is None:
        sug = sorted(t.name for t in known if t.shape in SUGENO_OUTPUT_SHAPES)
        sink.error("mixed-output-kinds", f"output '{var.name}' mixes Sugeno terms ({', '.join(sug)}) "
                   "with membership-function terms", var.span,
                   "use only constant/linear/singleton terms, or only membership functions")
        return "mamdani"
    return kind


def check_output(var: ast.OutputVar, kind: str, ruleset_defuzz: str | None,
                 sink: DiagnosticSink) -> None:
    if var.default is None:
        sink.error("missing-default", f"output '{var.name}' has no default", var.span,
                   "add 'default 0' (a number in the universe) or 'default hold' after the universe")
    elif isinstance(var.default, float) and math.isfinite(var.default) and \
            not var.universe.lo <= var.default <= var.universe.hi:
        sink.error("default-outside-universe", f"default {var.default} of '{var.name}' lies outside "
                   f"its universe [{var.universe.lo}, {var.universe.hi}]", var.span)
    elif var.default == ast.NAN and var.drives is not None:
        sink.error("nan-default-drives", f"output '{var.name}' drives {var.drives} and has "
                   "default nan: an actuator needs a number in every tick", var.span,
                   "write 'default hold' or a number in the universe")
    own = var.defuzzifier
    known = DEFUZZIFIERS + (TSUKAMOTO,)
    if own is not None and own not in known:
        sink.error("unknown-defuzzifier", f"unknown defuzzifier '{own}' on '{var.name}'", var.span,
                   did_you_mean(own, known) or f"one of {', '.join(known)}")
        return
    check_grid(var, kind, sink)
    chosen, where = (own, "its own") if own else (ruleset_defuzz, "the ruleset's")
    fits = output_defuzzifiers(kind)
    if chosen is not None and chosen in known and chosen not in fits:
        sink.error("defuzzifier-mismatch", f"{where} defuzzifier '{chosen}' does not fit the "
                   f"{'Sugeno' if kind == 'sugeno' else 'Mamdani'} output '{var.name}'", var.span,
                   f"use one of {', '.join(fits)}")


def check_grid(var: ast.OutputVar, kind: str, sink: DiagnosticSink) -> None:
    """`defuzzifier NAME N`: a Mamdani integral on N grid midpoints."""
    if var.grid is None:
        return
    if kind != "mamdani" or var.defuzzifier not in MAMDANI_DEFUZZIFIERS:
        sink.error("grid-defuzzifier", f"'{var.defuzzifier} {var.grid}' on '{var.name}': only a "
                   "Mamdani defuzzifier integrates on a grid", var.span,
                   f"one of {', '.join(MAMDANI_DEFUZZIFIERS)}, on a Mamdani output")
    elif not MIN_RESOLUTION <= var.grid <= MAX_RESOLUTION:
        sink.error("bad-resolution", f"grid of {var.grid} points on '{var.name}': needs a whole "
                   f"number in [{MIN_RESOLUTION}, {MAX_RESOLUTION}]", var.span)


def check_tsukamoto(var: ast.OutputVar, terms: dict[str, ast.Term], sink: DiagnosticSink) -> None:
    """A Tsukamoto output inverts its terms: each must be monotone (TSUKAMOTO_SHAPES)."""
    if var.defuzzifier != TSUKAMOTO:
        return
    for t in terms.values():
        if t.shape not in TSUKAMOTO_SHAPES:
            sink.error("tsukamoto-shape", f"term '{t.name}' of the Tsukamoto output '{var.name}' "
                       f"is a {t.shape}, which has no inverse", t.span if t.span.line > 0 else var.span,
                       f"Tsukamoto terms are monotone: {', '.join(TSUKAMOTO_SHAPES)}")


def check_sugeno_aggregation(ruleset: ast.RuleSet, kinds: dict[str, str],
                             sink: DiagnosticSink) -> None:
    """A written aggregation other than the sum also merges the rules that share a term of a
    Sugeno output, where Takagi-Sugeno adds them (semantics.md §5.2): say what it does."""
    sugeno = [name for name, kind in kinds.items() if kind == "sugeno"]
    for s in ruleset.operators:
        if s.key != "aggregation" or s.value not in S_NORMS or s.value == SUGENO_AGGREGATION \
                or not sugeno:
            continue
        names = ", ".join(f"'{n}'" for n in sugeno)
        sink.warning("sugeno-aggregation",
                     f"aggregation = {s.value} also applies to the Sugeno output(s) {names}: rules "
                     f"that share one of its terms are combined by {s.value} instead of adding up "
                     "(the Takagi-Sugeno weighted average over rules, sum of w z / sum of w)",
                     s.span, f"leave 'aggregation' out to add them (Mamdani outputs, facts and "
                     f"events then use max), or write 'aggregation = {SUGENO_AGGREGATION}'")
