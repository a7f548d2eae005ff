"""fuzzylite's FLL: a line-based format (`Section: name`, then `key: value` lines), read by a
small hand parser and written from a prepared ruleset. Mapping: docs/interchange.md."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..dsl import ast
from ..dsl.check_formulas import formula_error_span
from ..dsl.formula import FormulaError, parse_formula
from ..dsl.vocabulary import SUGENO_AGGREGATION, TSUKAMOTO
from ..span import NO_SPAN, Span
from . import vocab
from ..errors import Diagnostic
from .build import Choice, distinct_terms, is_sugeno, kind_default, operator_settings
from .build import widen_empty_range
from .common import (
    check_name, check_rule_count, check_size, effective_defuzzifier, effective_operators, fail,
    number, spell, span_at,
)
from .options import ImportOptions, resolve_default
from .chained import chain_outputs
from .fll_activation import read_activation, write_activation
from .rules_text import RuleReader, Words

SECTIONS = ("Engine", "InputVariable", "OutputVariable", "RuleBlock")
FUZZYLITE_RESOLUTION = 1000  # fuzzylite's integral defuzzifiers without a resolution
WORDS = Words(hedges=vocab.FLL_HEDGES, fmt="FLL", conclusion_hedges=True)


@dataclass
class Line:
    key: str
    value: str
    span: Span  # of the value (of the key where the value is empty)
    key_span: Span


@dataclass
class Section:
    kind: str
    name: str
    span: Span
    lines: list[Line] = field(default_factory=list)

    def get(self, key: str) -> Line | None:
        found = [ln for ln in self.lines if ln.key == key]
        return found[-1] if found else None


def split_sections(text: str, file: str) -> list[Section]:
    sections: list[Section] = []
    for n, raw in enumerate(text.split("\n"), start=1):
        body = raw.split("#", 1)[0].rstrip()
        stripped = body.lstrip()
        if not stripped:
            continue
        col = len(body) - len(stripped) + 1
        key, sep, value = stripped.partition(":")
        if not sep:
            raise fail("fll-syntax", f"expected 'key: value', found '{stripped[:40]}'",
                       span_at(file, n, col, len(stripped)), source=text)
        key = key.strip()
        vcol = col + len(key) + 1 + (len(value) - len(value.lstrip()))
        value = value.strip()
        where = span_at(file, n, vcol, len(value)) if value else span_at(file, n, col, len(key))
        key_span = span_at(file, n, col, len(key))
        if key in SECTIONS:
            sections.append(Section(key, value, where))
        elif not sections:
            raise fail("fll-syntax", f"'{key}' before any section (Engine, InputVariable, "
                       "OutputVariable, RuleBlock)", key_span, source=text)
        else:
            sections[-1].lines.append(Line(key, value, where, key_span))
    if not sections or sections[0].kind != "Engine":
        raise fail("fll-syntax", "an FLL file starts with 'Engine: NAME'", span_at(file, 1),
                   source=text)
    return sections


class FllReader:
    def __init__(self, text: str, file: str, options: ImportOptions, renames: dict[str, str],
                 notes: list[Diagnostic]):
        self.text, self.file, self.options, self.renames = text, file, options, renames
        self.notes = notes
        self.inputs: list[ast.InputVar] = []  # read so far: a linear term's box

    def name(self, raw: str, what: str, span: Span) -> str:
        return check_name(raw, what, span, self.text, self.renames)

    def err(self, code: str, message: str, span: Span, hint: str | None = None):
        return fail(code, message, span, hint, self.text)

    def known(self, section: Section, allowed: tuple[str, ...]) -> None:
        for ln in section.lines:
            if ln.key not in allowed:
                raise self.err("fll-syntax", f"unknown key '{ln.key}' in {section.kind}",
                               ln.key_span, f"one of {', '.join(allowed)}")
            if ln.key == "enabled" and ln.value != "true":
                raise self.err("unsupported", f"{section.kind} '{section.name}' is disabled "
                               "('enabled: false'): digfuzz has no disabled parts", ln.span)

    def universe(self, sec: Section) -> ast.Range:
        ln = sec.get("range")
        if ln is None:
            raise self.err("fll-syntax", f"{sec.kind} '{sec.name}' has no 'range: lo hi'", sec.span)
        parts = ln.value.split()
        if len(parts) != 2:
            raise self.err("fll-syntax", "expected 'range: lo hi'", ln.span)
        return ast.Range(number(parts[0], "range", ln.span, self.text),
                         number(parts[1], "range", ln.span, self.text), ln.span)

    def term(self, ln: Line, membership: bool = False) -> ast.Term:
        """One term line; a Function is a membership term where `membership` (an input's,
        a Mamdani output's), else a Sugeno function term."""
        parts = ln.value.split()
        if len(parts) < 2:
            raise self.err("fll-syntax", "expected 'term: NAME Type parameters...'", ln.span)
        name, kind, args = parts[0], parts[1], parts[2:]
        name_span = span_at(self.file, ln.span.line, ln.span.col, len(name))
        kind_span = span_at(self.file, ln.span.line, ln.span.col + ln.value.index(kind, len(name)),
                            len(kind))
        name = self.name(name, "term", name_span)
        if kind in vocab.FLL_UNSUPPORTED_SHAPES:
            raise self.err("unsupported-term", f"term '{name}': digfuzz has no {kind} shape",
                           kind_span, f"unsupported: {kind} term")
        if kind == "Function":
            return self.function_term(name, ln, kind_span, membership)
        if kind == "Binary" and len(args) >= 2:
            args = [args[0], binary_direction(args[0], args[1]), *args[2:]]
        values = tuple(number(a, f"term '{name}'", ln.span, self.text) for a in args)
        if kind == "Linear":  # fuzzylite: one coefficient per input, then the constant
            if not values:
                raise self.err("fll-syntax", f"term '{name}': Linear needs coefficients", ln.span)
            return ast.Term(name, "linear", (values[-1],) + values[:-1], ln.span)
        shape = vocab.FLL_SHAPES.get(kind)
        if shape is None:
            raise self.err("unsupported-term", f"term '{name}': unknown term type '{kind}'", kind_span)
        if shape.order is None:  # Discrete: x y pairs, the same as digfuzz points
            return ast.Term(name, shape.digfuzz, values, ln.span)
        arity = len(shape.order)
        if len(values) == arity + 1:  # fuzzylite's optional height
            if values[-1] != 1.0:
                raise self.err("unsupported-term", f"term '{name}' has height {spell(values[-1])}: "
                               "digfuzz terms reach 1", ln.span, "unsupported: term height")
            values = values[:-1]
        if len(values) != arity:
            raise self.err("fll-syntax", f"term '{name}': {kind} takes {arity} parameters, got "
                           f"{len(values)}", ln.span)
        return ast.Term(name, shape.digfuzz, shape.from_foreign(values), ln.span)

    def function_term(self, name: str, ln: Line, kind_span: Span, membership: bool) -> ast.Term:
        """fuzzylite's Function: the rest of the line is the formula, in digfuzz's own
        formula language (the same operators and function names); as a membership
        function it reads `x`, the variable's value, as fuzzylite's does."""
        start = kind_span.col + len("Function") - ln.span.col
        text = ln.value[start:].strip()
        col = ln.span.col + start + (len(ln.value[start:]) - len(ln.value[start:].lstrip()))
        where = span_at(self.file, ln.span.line, col - 1, len(text) + 2)  # as if quoted
        term = ast.Term(name, "membership" if membership else "function", (), ln.span, text,
                        where)
        try:
            parse_formula(text)
        except FormulaError as e:
            raise self.err("bad-formula", f"term '{name}': {e.message}",
                           formula_error_span(term, e.offset), e.hint) from None
        return term

    def norm(self, ln: Line | None, table: dict, what: str) -> Choice:
        if ln is None or ln.value in ("", "none"):
            return Choice(None, ln.span if ln else NO_SPAN)
        if ln.value not in table:
            known = vocab.FLL_TNORMS | vocab.FLL_SNORMS
            why = "digfuzz has no such operator" if ln.value not in known else \
                f"digfuzz's {what} is one of {', '.join(table)}"
            raise self.err("unsupported-operators", f"{what} {ln.value}: {why}", ln.span,
                           f"unsupported: {what} {ln.value}")
        return Choice(table[ln.value], ln.span)

    def input_var(self, sec: Section) -> ast.InputVar:
        self.known(sec, ("description", "enabled", "range", "lock-range", "term"))
        name = self.name(sec.name, "input", sec.span)
        desc = sec.get("description")
        return ast.InputVar(name, self.universe(sec), description=desc.value if desc else None,
                            terms=distinct_terms(tuple(self.term(ln, True) for ln in sec.lines
                                                       if ln.key == "term"), name, self.notes),
                            span=sec.span)

    def output_var(self, sec: Section) -> tuple[ast.OutputVar, Choice, Choice | None]:
        self.known(sec, ("description", "enabled", "range", "lock-range", "aggregation",
                         "defuzzifier", "default", "lock-previous", "term"))
        name = self.name(sec.name, "output", sec.span)
        universe = self.universe(sec)
        integral = sec.get("defuzzifier")
        integral = integral is not None and integral.value.split()[:1] in \
            [[k] for k in vocab.FLL_INTEGRAL]  # a Mamdani output: its Functions are memberships
        terms = distinct_terms(tuple(self.term(ln, integral) for ln in sec.lines
                                     if ln.key == "term"), name, self.notes)
        sugeno = is_sugeno(terms)
        agg_line = sec.get("aggregation")
        if agg_line is not None and agg_line.value == "NormalizedSum":
            raise self.err("unsupported-operators", "aggregation NormalizedSum: fuzzylite folds it "
                           "pairwise, digfuzz's normalized_sum divides the whole sum (FCL's NSUM)",
                           agg_line.span, "unsupported: aggregation NormalizedSum")
        agg = self.norm(agg_line, vocab.FLL_SNORMS, "aggregation")
        tsukamoto = self.is_tsukamoto(sec, sugeno)
        if sugeno and agg.value is None:
            agg = Choice(SUGENO_AGGREGATION, agg.span)
        if not sugeno and not tsukamoto and agg.value is None:
            raise self.err("unsupported-operators", f"output '{name}' has Mamdani terms and no "
                           "aggregation", agg_line.span if agg_line else sec.span)
        if tsukamoto:  # each rule's own inverse: no aggregation, never clamped
            defuzz, resolution, agg = TSUKAMOTO, None, Choice(None, agg.span)
            self.lock_range(sec, "weighted_average")
        else:
            defuzz, resolution = self.defuzzifier(sec, name, sugeno)
            self.lock_range(sec, defuzz)
        own = None if defuzz == kind_default(sugeno) else defuzz
        lock = sec.get("lock-range")
        universe = widen_empty_range(ast.OutputVar(name, universe, defuzzifier=own, terms=terms),
                                     self.inputs, lock is not None and lock.value == "true",
                                     self.notes).universe
        default = self.default(sec, universe)
        desc = sec.get("description")
        var = ast.OutputVar(name, universe, description=desc.value if desc else None,
                            default=default, defuzzifier=own, terms=terms, span=sec.span)
        return var, agg, resolution

    def is_tsukamoto(self, sec: Section, sugeno: bool) -> bool:
        """fuzzylite's WeightedAverage over membership functions (Automatic or Tsukamoto)."""
        ln = sec.get("defuzzifier")
        words = ln.value.split() if ln is not None else []
        return words[:1] == ["WeightedAverage"] and not sugeno and \
            (words[1:] in ([], ["Automatic"], ["Tsukamoto"]))

    def defuzzifier(self, sec: Section, name: str, sugeno: bool) -> tuple[str, Choice | None]:
        ln = sec.get("defuzzifier")
        if ln is None or ln.value in ("", "none"):
            raise self.err("fll-syntax", f"output '{name}' has no defuzzifier",
                           ln.span if ln else sec.span)
        kind, *rest = ln.value.split()
        if kind in vocab.FLL_INTEGRAL:
            if sugeno:
                raise self.err("fll-syntax", f"{kind} on the Takagi-Sugeno output '{name}'", ln.span)
            res = int(number(rest[0], "resolution", ln.span, self.text)) if rest else \
                FUZZYLITE_RESOLUTION
            return vocab.FLL_INTEGRAL[kind], Choice(res, ln.span)
        if kind in vocab.FLL_WEIGHTED:
            how = rest[0] if rest else "Automatic"
            if how == "Tsukamoto" or not sugeno:
                raise self.err("unsupported", f"{kind} {how} over the terms of '{name}': digfuzz's "
                               "Tsukamoto is the weighted average over membership functions",
                               ln.span, f"unsupported: {kind} {how}")
            if how not in ("TakagiSugeno", "Automatic"):
                raise self.err("fll-syntax", f"unknown {kind} type '{how}'", ln.span)
            return vocab.FLL_WEIGHTED[kind], None
        raise self.err("unsupported", f"defuzzifier {kind}: digfuzz has no such defuzzifier",
                       ln.span, f"unsupported: defuzzifier {kind}")

    def lock_range(self, sec: Section, defuzz: str) -> None:
        """digfuzz clamps Mamdani values and weighted sums to the universe, never a weighted
        average: only a lock-range that says the same maps."""
        ln = sec.get("lock-range")
        locked = ln is not None and ln.value == "true"
        if defuzz == "weighted_average" and locked:
            raise self.err("unsupported", "a weighted average clamped to the range "
                           "('lock-range: true'): digfuzz does not clamp it", ln.span)
        if defuzz == "weighted_sum" and not locked:
            raise self.err("unsupported", "an unclamped weighted sum ('lock-range: false'): "
                           "digfuzz clamps it to the universe", ln.span if ln else sec.span)

    def default(self, sec: Section, universe: ast.Range) -> float | str:
        ln, lock = sec.get("default"), sec.get("lock-previous")
        held = lock is not None and lock.value == "true"
        text = ln.value if ln is not None else "nan"
        span = ln.span if ln is not None else sec.span
        midpoint = (universe.lo + universe.hi) / 2
        if held:
            if text == "nan" or number(text, "default", span, self.text) == midpoint:
                return ast.HOLD
            raise self.err("unsupported", f"lock-previous with default {text}: digfuzz's "
                           f"'default hold' starts at the midpoint {spell(midpoint)}", span)
        if text == "nan":
            return resolve_default(self.options, universe)
        return number(text, "default", span, self.text)

    def rules(self, sec: Section, index: int) -> tuple[ast.Block, list[Choice], list[Choice],
                                                       list[Choice]]:
        self.known(sec, ("description", "enabled", "conjunction", "disjunction", "implication",
                         "activation", "rule"))
        act = sec.get("activation")
        activation = read_activation(act.value, act.span, self.text) if act else None
        conj = self.norm(sec.get("conjunction"), vocab.FLL_TNORMS, "conjunction")
        disj = self.norm(sec.get("disjunction"), vocab.FLL_SNORMS, "disjunction")
        impl = self.norm(sec.get("implication"), vocab.FLL_IMPLICATIONS, "implication")
        rules = []
        for ln in sec.lines:
            if ln.key != "rule":
                continue
            reader = RuleReader(ln.value, self.file, ln.span.line, ln.span.col, WORDS, self.text,
                                self.renames)
            premise, conclusions, weight = reader.rule()
            rules.append(ast.Rule(premise, carried_hedges(conclusions), weight=weight,
                                  span=ln.span))
        name = sec.name or ("rules" if index == 0 else f"rules{index + 1}")
        name = self.name(name, "rule block", sec.span)
        return ast.Block(name, tuple(rules), sec.span, activation), [conj], [disj], [impl]

    def read(self) -> ast.RuleSet:
        check_size(self.text, self.file)
        sections = split_sections(self.text, self.file)
        engine = sections[0]
        if any(s.kind == "Engine" for s in sections[1:]):
            second = next(s for s in sections[1:] if s.kind == "Engine")
            raise self.err("fll-syntax", "a second Engine: one engine per file", second.span)
        self.known(engine, ("description",))
        inputs, outputs, blocks = self.inputs, [], []
        conj, disj, impl, m_agg, s_agg, res = [], [], [], [], [], []
        for sec in sections[1:]:
            if sec.kind == "InputVariable":
                inputs.append(self.input_var(sec))
            elif sec.kind == "OutputVariable":
                var, agg, resolution = self.output_var(sec)
                outputs.append(var)
                (s_agg if is_sugeno(var.terms) else m_agg).append(agg)
                if resolution is not None:
                    res.append(resolution)
            else:
                block, c, d, i = self.rules(sec, len(blocks))
                blocks.append(block)
                conj += c
                disj += d
                impl += i
        check_rule_count(sum(len(b.rules) for b in blocks), engine.span)
        ops = operator_settings(conj, disj, impl, m_agg, s_agg, res)
        desc = engine.get("description")
        name = self.name(engine.name or "imported", "engine", engine.span)
        rs = ast.RuleSet(name, description=desc.value if desc else None, operators=ops,
                         inputs=tuple(inputs), outputs=tuple(outputs), blocks=tuple(blocks),
                         span=engine.span)
        return chain_outputs(rs, self.text, self.notes)


def read_fll(text: str, file: str, options: ImportOptions, renames: dict[str, str],
             notes: list[Diagnostic] | None = None) -> ast.RuleSet:
    """notes: where what comes in as the same numbers under another spelling is told."""
    return FllReader(text, file, options, renames, [] if notes is None else notes).read()


def binary_direction(start: str, direction: str) -> str:
    """fuzzylite's Binary direction (+-inf, or any number on that side of the start) as
    digfuzz's 1 or -1; text that is no number is left for number() to report."""
    try:
        side = float(direction) - float(start)
    except ValueError:
        return direction
    return "1" if side > 0 else "-1" if side < 0 else "0"  # 0: the checker's degenerate term


# --- writing ------------------------------------------------------------------------------

def _fll_term(t: ast.Term) -> str:
    if t.shape == "singleton":  # a Sugeno value, as fuzzylite's Constant
        return f"term: {t.name} Constant {spell(t.params[0])}"
    if t.formula is not None:
        return f"term: {t.name} Function {t.formula}"  # function and membership alike
    if t.shape == "linear":
        values = t.params[1:] + t.params[:1]
        return f"term: {t.name} Linear {' '.join(spell(v) for v in values)}"
    kind = next(k for k, m in vocab.FLL_SHAPES.items() if m.digfuzz == t.shape) \
        if t.shape in {m.digfuzz for m in vocab.FLL_SHAPES.values()} else None
    if kind is None:
        raise fail("export-unsupported", f"term '{t.name}': FLL has no {t.shape} shape", t.span)
    shape = vocab.FLL_SHAPES[kind]
    if shape.order is None:
        values = t.params
    elif t.shape == "binary":
        return f"term: {t.name} Binary {spell(t.params[0])} {'inf' if t.params[1] > 0 else '-inf'}"
    else:
        values = shape.to_foreign(t.params)
    return f"term: {t.name} {kind} {' '.join(spell(v) for v in values)}"


def carried_hedges(conclusions) -> tuple[ast.Conclusion, ...]:
    """fuzzylite applies a conclusion's hedges to the rule's degree and passes the hedged
    degree on to the conclusions after it: each gets its own hedges and all before it."""
    out, carried = [], ()
    for var, term, hedges in conclusions:
        carried = tuple(hedges) + carried
        out.append(ast.Conclusion(var.text, term.text, var.span, carried))
    return tuple(out)


def fll_conclusions(r: ast.Rule) -> str:
    """The inverse of carried_hedges: each conclusion writes the hedges the one before it
    does not already carry (refused where its hedges do not end with those)."""
    parts, carried = [], ()
    for c in r.conclusions:
        if carried and c.hedges[max(0, len(c.hedges) - len(carried)):] != carried:
            raise fail("export-unsupported", f"rule {r.label}: fuzzylite passes the hedges of "
                       f"a conclusion on to the conclusions after it, so '{c.target} is "
                       f"{' '.join(c.hedges + (c.term,))}' cannot follow "
                       f"'{' '.join(carried)}'; put the hedged conclusion last", c.span)
        own = c.hedges[:len(c.hedges) - len(carried)]
        parts.append(" ".join((c.target, "is") + own + (c.term,)))
        carried = c.hedges
    return " and ".join(parts)


def _fll_default(default: float | str, mid: float) -> str:
    if default == ast.NAN:
        return "nan"
    return spell(mid if default == ast.HOLD else float(default))


def _fll_expr(e: ast.Expr, top: bool = True) -> str:
    if isinstance(e, ast.Is):
        words = list(e.hedges) + ([e.term] if e.term is not None else ["any"])
        return f"{e.var} is {' '.join(words)}"
    if isinstance(e, (ast.And, ast.Or)):
        joined = f" {'and' if isinstance(e, ast.And) else 'or'} ".join(
            _fll_expr(x, False) for x in e.operands)
        return joined if top else f"({joined})"
    raise fail("export-unsupported", f"FLL cannot write the premise {type(e).__name__}", e.span)


def write_fll(rs: ast.RuleSet) -> str:
    ops = effective_operators(rs)
    out = [f"Engine: {rs.name}"]
    if rs.description:
        out.append(f"  description: {_one_line(rs.description)}")
    for v in rs.inputs:
        out += [f"InputVariable: {v.name}"]
        if v.description:
            out.append(f"  description: {_one_line(v.description)}")
        out += ["  enabled: true", f"  range: {spell(v.universe.lo)} {spell(v.universe.hi)}",
                "  lock-range: true"]  # digfuzz clamps every input to its universe
        out += [f"  {_fll_term(t)}" for t in v.terms]
    for v in rs.outputs:
        sugeno = is_sugeno(v.terms)
        defuzz = effective_defuzzifier(v, ops)
        agg = ops["sugeno_aggregation"] if sugeno else ops["aggregation"]
        if sugeno:
            agg_text = "none" if agg == SUGENO_AGGREGATION else vocab.invert(vocab.FLL_SNORMS)[agg]
            d_text = f"{vocab.invert(vocab.FLL_WEIGHTED)[defuzz]} TakagiSugeno"
        elif defuzz == TSUKAMOTO:
            agg_text, d_text = "none", "WeightedAverage Tsukamoto"
        else:
            if agg == "normalized_sum":
                raise fail("export-unsupported", "FLL's NormalizedSum aggregation folds pairwise, "
                           "digfuzz's normalized_sum divides the whole sum", v.span)
            agg_text = vocab.invert(vocab.FLL_SNORMS)[agg]
            d_text = f"{vocab.invert(vocab.FLL_INTEGRAL)[defuzz]} {v.grid or ops['resolution']}"
        held = v.default == ast.HOLD
        mid = (v.universe.lo + v.universe.hi) / 2
        out += [f"OutputVariable: {v.name}"]
        if v.description:
            out.append(f"  description: {_one_line(v.description)}")
        out += ["  enabled: true", f"  range: {spell(v.universe.lo)} {spell(v.universe.hi)}",
                f"  lock-range: {'false' if defuzz in ('weighted_average', TSUKAMOTO) else 'true'}",
                f"  aggregation: {agg_text}", f"  defuzzifier: {d_text}",
                f"  default: {_fll_default(v.default, mid)}",
                f"  lock-previous: {'true' if held else 'false'}"]
        out += [f"  {_fll_term(t)}" for t in v.terms]
    t_name = vocab.invert(vocab.FLL_TNORMS)[ops["and"]]
    s_name = vocab.invert(vocab.FLL_SNORMS)[ops["or"]]
    i_name = vocab.invert(vocab.FLL_IMPLICATIONS)[ops["implication"]]
    for b in rs.blocks:
        out += [f"RuleBlock: {b.name}", "  enabled: true", f"  conjunction: {t_name}",
                f"  disjunction: {s_name}", f"  implication: {i_name}",
                f"  activation: {write_activation(b.activation)}"]
        for r in b.rules:
            concl = fll_conclusions(r)
            weight = f" with {spell(r.weight)}" if r.weight is not None else ""
            out.append(f"  rule: if {_fll_expr(r.premise)} then {concl}{weight}")
    return "\n".join(out) + "\n"


def _one_line(text: str) -> str:
    return " ".join(text.split()).replace("#", "")

