"""MATLAB Fuzzy Logic Toolbox .fis files: `[Section]` headers, `Key=value` lines and a
`[Rules]` table (one column per input and output, the term's index, negative for `not`,
0 for none; then the weight and 1 for AND or 2 for OR). Read by a small hand parser.

MATLAB has no default: where no rule fires it gives the midpoint of the output's range, so
an import writes that default and an export needs it."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from ..dsl import ast
from ..errors import Diagnostic
from ..span import Span
from . import vocab
from .build import (
    Choice,
    distinct_terms,
    is_sugeno,
    kind_default,
    operator_settings,
    widen_empty_range,
)
from .common import (
    InterchangeError,
    check_name,
    check_rule_count,
    check_size,
    effective_defuzzifier,
    effective_operators,
    fail,
    number,
    span_at,
    spell,
)
from .fis_split import Row, split_rows
from .fis_terms import DerivedTerms
from .options import ImportOptions

_MF = re.compile(r"'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]\s*$")
_RULE = re.compile(r"^([-\d.\s]+),([-\d.\s]+)\(([^)]*)\)\s*:\s*(\d+)\s*$")


@dataclass
class Entry:
    key: str
    value: str
    span: Span


@dataclass
class Section:
    name: str
    span: Span
    entries: list[Entry] = field(default_factory=list)
    rules: list[Entry] = field(default_factory=list)

    def get(self, key: str) -> Entry | None:
        return next((e for e in self.entries if e.key == key), None)


def split(text: str, file: str) -> list[Section]:
    sections: list[Section] = []
    for n, raw in enumerate(text.split("\n"), start=1):
        line = raw.split("%", 1)[0].rstrip()
        stripped = line.lstrip()
        if not stripped:
            continue
        col = len(line) - len(stripped) + 1
        where = span_at(file, n, col, len(stripped))
        if stripped.startswith("[") and stripped.endswith("]"):
            sections.append(Section(stripped[1:-1], where))
            continue
        if not sections:
            raise fail("fis-syntax", "a .fis file starts with '[System]'", where, source=text)
        sec = sections[-1]
        if sec.name == "Rules":
            sec.rules.append(Entry("rule", stripped, where))
            continue
        key, sep, value = stripped.partition("=")
        if not sep:
            raise fail("fis-syntax", f"expected 'Key=value', found '{stripped[:40]}'", where,
                       source=text)
        vcol = col + len(key) + 1
        sec.entries.append(Entry(key.strip(), value.strip(),
                                 span_at(file, n, vcol, max(1, len(value.strip())))))
    return sections


def unquote(e: Entry, source: str) -> str:
    v = e.value
    if len(v) >= 2 and v[0] == v[-1] == "'":
        return v[1:-1]
    raise fail("fis-syntax", f"{e.key} must be a quoted string ('...')", e.span, source=source)


class FisReader:
    def __init__(self, text: str, file: str, options: ImportOptions, renames: dict[str, str],
                 notes: list[Diagnostic]):
        self.text, self.file, self.renames, self.notes = text, file, renames, notes
        del options  # MATLAB's no-rule value is the midpoint: there is no nan to choose for

    def err(self, code, message, span, hint=None):
        return fail(code, message, span, hint, self.text)

    def name(self, raw: str, what: str, span: Span) -> str:
        return check_name(raw, what, span, self.text, self.renames)

    def need(self, sec: Section, key: str) -> Entry:
        e = sec.get(key)
        if e is None:
            raise self.err("fis-syntax", f"[{sec.name}] has no {key}", sec.span)
        return e

    def choice(self, sec: Section, key: str, table: dict, what: str) -> Choice:
        e = sec.get(key)
        if e is None:
            return Choice(None)
        value = unquote(e, self.text)
        if key == "DefuzzMethod" and value == "wtsum":
            raise self.err("unsupported", "DefuzzMethod 'wtsum': MATLAB's weighted sum is not "
                           "clamped to the output range, digfuzz's weighted_sum is", e.span,
                           "unsupported: wtsum")
        if value not in table:
            raise self.err("unsupported-operators", f"{what} '{value}': digfuzz's counterparts "
                           f"are {', '.join(table)}", e.span, f"unsupported: {key} {value}")
        return Choice(table[value], e.span)

    def universe(self, sec: Section) -> ast.Range:
        e = self.need(sec, "Range")
        parts = e.value.strip("[]").split()
        if len(parts) != 2:
            raise self.err("fis-syntax", "expected Range=[lo hi]", e.span)
        return ast.Range(number(parts[0], "Range", e.span, self.text),
                         number(parts[1], "Range", e.span, self.text), e.span)

    def term(self, e: Entry) -> ast.Term:
        m = _MF.match(e.value)
        if m is None:
            raise self.err("fis-syntax", "expected MFk='name':'type',[parameters]", e.span)
        name = self.name(m.group(1), "term", e.span)
        kind = m.group(2)
        values = tuple(number(v, f"term '{name}'", e.span, self.text)
                       for v in m.group(3).replace(",", " ").split())
        if kind == "linear":  # MATLAB: one coefficient per input, then the constant
            return ast.Term(name, "linear", values[-1:] + values[:-1], e.span)
        shape = vocab.FIS_SHAPES.get(kind)
        if shape is None:
            hint = f"unsupported: {kind}" if kind in vocab.FIS_UNSUPPORTED_SHAPES else None
            raise self.err("unsupported-term", f"term '{name}': digfuzz has no {kind}", e.span, hint)
        if len(values) != len(shape.order):
            raise self.err("fis-syntax", f"term '{name}': {kind} takes {len(shape.order)} "
                           f"parameters, got {len(values)}", e.span)
        return ast.Term(name, shape.digfuzz, shape.from_foreign(values), e.span)

    def variable(self, sec: Section, inputs: list[ast.InputVar] | None = None):
        """An input, or (given the inputs) an output; MATLAB's wtaver is not clamped, so an
        empty Sugeno range widens (build.widen_empty_range) and the default stays its midpoint."""
        name = self.name(unquote(self.need(sec, "Name"), self.text), "variable", sec.span)
        universe = self.universe(sec)
        mfs = sorted((e for e in sec.entries if re.fullmatch(r"MF\d+", e.key)),
                     key=lambda e: int(e.key[2:]))
        terms = distinct_terms(tuple(self.term(e) for e in mfs), name, self.notes, by_name=False)
        if inputs is None:
            return ast.InputVar(name, universe, terms=terms, span=sec.span)
        var = ast.OutputVar(name, universe, default=(universe.lo + universe.hi) / 2,
                            terms=terms, span=sec.span)
        return widen_empty_range(var, inputs, False, self.notes)

    def index(self, text: str, span: Span) -> int:
        value = number(text, "a rule's term index", span, self.text)
        if value != int(value):
            raise self.err("fis-syntax", f"a rule's term index is a whole number, not {text}", span)
        return int(value)

    def rule(self, e: Entry, inputs, outputs) -> ast.Rule:
        m = _RULE.match(e.value)
        if m is None:
            raise self.err("fis-syntax", "expected a rule 'i1 i2 ..., o1 ... (weight) : 1|2'",
                           e.span)
        ins, outs = m.group(1).split(), m.group(2).split()
        if len(ins) != len(inputs) or len(outs) != len(outputs):
            raise self.err("fis-syntax", f"a rule needs {len(inputs)} input and {len(outputs)} "
                           f"output columns, got {len(ins)} and {len(outs)}", e.span)
        atoms = []
        for var, col in zip(inputs, ins):
            k = self.index(col, e.span)
            if k == 0:
                continue
            if abs(k) > len(var.terms):
                raise self.err("fis-syntax", f"input '{var.name}' has no term {abs(k)}", e.span)
            atoms.append(ast.Is(var.name, var.terms[abs(k) - 1].name,
                                ("not",) if k < 0 else (), e.span))
        if not atoms:
            raise self.err("unsupported", "a rule without a premise", e.span)
        conclusions = []
        for var, col in zip(outputs, outs):
            k = self.index(col, e.span)
            if k == 0:
                continue
            if k < 0:
                raise self.err("unsupported", f"a negated conclusion on '{var.name}': digfuzz "
                               "concludes terms", e.span, "unsupported: NOT in a conclusion")
            if k > len(var.terms):
                raise self.err("fis-syntax", f"output '{var.name}' has no term {k}", e.span)
            conclusions.append(ast.Conclusion(var.name, var.terms[k - 1].name, e.span))
        weight = number(m.group(3), "the rule's weight", e.span, self.text)
        join = m.group(4)
        if join not in ("1", "2"):
            raise self.err("fis-syntax", "a rule's connective is 1 (AND) or 2 (OR)", e.span)
        node = ast.And if join == "1" else ast.Or
        premise = atoms[0] if len(atoms) == 1 else node(tuple(atoms), e.span)
        return ast.Rule(premise, tuple(conclusions), weight=None if weight == 1.0 else weight,
                        span=e.span)

    def read(self) -> ast.RuleSet:
        check_size(self.text, self.file)
        sections = split(self.text, self.file)
        system = next((s for s in sections if s.name == "System"), None)
        if system is None:
            raise self.err("fis-syntax", "a .fis file needs a [System] section", span_at(self.file, 1))
        kind = unquote(self.need(system, "Type"), self.text).lower()
        if kind not in ("mamdani", "sugeno"):
            raise self.err("unsupported", f"a {kind} system: digfuzz reads mamdani and sugeno",
                           self.need(system, "Type").span, f"unsupported: Type {kind}")
        inputs = [self.variable(s) for s in sections if re.fullmatch(r"Input\d+", s.name)]
        outputs = [self.variable(s, inputs) for s in sections if re.fullmatch(r"Output\d+", s.name)]
        for v in outputs:
            if is_sugeno(v.terms) != (kind == "sugeno"):
                raise self.err("fis-syntax", f"output '{v.name}' does not fit Type='{kind}'", v.span)
        rules_sec = next((s for s in sections if s.name == "Rules"), None)
        rules = [self.rule(e, inputs, outputs) for e in (rules_sec.rules if rules_sec else [])]
        check_rule_count(len(rules), system.span)
        conj = self.choice(system, "AndMethod", vocab.FIS_AND, "AndMethod")
        disj = self.choice(system, "OrMethod", vocab.FIS_OR, "OrMethod")
        defuzz = self.choice(system, "DefuzzMethod", vocab.FIS_DEFUZZ, "DefuzzMethod")
        sugeno = kind == "sugeno"
        impl = self.choice(system, "ImpMethod", vocab.FIS_IMP, "ImpMethod")
        # MATLAB adds the rules of a Sugeno system whatever its AggMethod says
        agg = [] if sugeno else [self.choice(system, "AggMethod", vocab.FIS_AGG, "AggMethod")]
        own = defuzz if defuzz.value not in (None, kind_default(sugeno)) else None
        ops = operator_settings([conj], [disj], [impl], agg, [], [], own)
        name = self.name(unquote(self.need(system, "Name"), self.text), "system", system.span)
        block = ast.Block("rules", tuple(rules), rules_sec.span if rules_sec else system.span)
        return ast.RuleSet(name, operators=ops, inputs=tuple(inputs), outputs=tuple(outputs),
                           blocks=(block,) if rules else (), span=system.span)


def read_fis(text: str, file: str, options: ImportOptions, renames: dict[str, str],
             notes: list[Diagnostic] | None = None) -> ast.RuleSet:
    """notes: where what comes in as the same numbers under another spelling is told."""
    return FisReader(text, file, options, renames, [] if notes is None else notes).read()


# --- writing ------------------------------------------------------------------------------

def _fis_term(t: ast.Term, k: int) -> str:
    if t.shape == "linear":
        values = t.params[1:] + t.params[:1]
        return f"MF{k}='{t.name}':'linear',[{' '.join(spell(v) for v in values)}]"
    if t.shape == "singleton":
        return f"MF{k}='{t.name}':'constant',[{spell(t.params[0])}]"
    found = [(kind, m) for kind, m in vocab.FIS_SHAPES.items() if m.digfuzz == t.shape]
    if t.shape == "ramp":  # MATLAB writes a rising ramp as linsmf, a falling one as linzmf
        found = [f for f in found if (f[0] == "linsmf") == (t.params[0] < t.params[1])]
    if not found:
        raise fail("export-unsupported", f"term '{t.name}': FIS has no {t.shape} shape", t.span)
    kind, m = found[0]
    values = m.to_foreign(t.params)
    return f"MF{k}='{t.name}':'{kind}',[{' '.join(spell(v) for v in values)}]"


def _rows(r: ast.Rule, rs: ast.RuleSet, ops: dict,
          derived: DerivedTerms) -> list[tuple[list[int], int]]:
    """A rule as FIS rows (fis_split: several where one cannot hold it and that is exact;
    the terms it makes for an input read twice go into ``derived``)."""
    rows = split_rows(r, rs, ops, derived)
    inputs = [derived.extended(v) for v in rs.inputs]
    return [_columns(r, row, inputs) for row in rows]


def _columns(r: ast.Rule, row: Row, inputs) -> tuple[list[int], int]:
    """A row as FIS columns: one term per input, `not` as a negative index."""
    parts, join = row.atoms, row.join
    cols = [0] * len(inputs)
    for atom in parts:
        if not isinstance(atom, ast.Is):
            raise fail("export-unsupported", f"rule {r.label}: FIS rules are one 'and' or one "
                       "'or' of terms, not nested", atom.span)
        if atom.term is None:
            if join == 1 and atom.hedges == ():
                continue  # `x is any` is 1, which no t-norm changes
            raise fail("export-unsupported", f"rule {r.label}: FIS has no 'any'", atom.span)
        if atom.hedges not in ((), ("not",)):
            raise fail("export-unsupported", f"rule {r.label}: FIS has no hedge "
                       f"'{' '.join(atom.hedges)}' (a negative index is one 'not')", atom.span)
        k = next(i for i, v in enumerate(inputs) if v.name == atom.var)
        if cols[k] != 0:
            raise fail("export-unsupported", f"rule {r.label} reads '{atom.var}' twice: a FIS rule "
                       "has one column per input", atom.span)
        index = 1 + [t.name for t in inputs[k].terms].index(atom.term)
        cols[k] = -index if atom.hedges else index
    if not any(cols):
        raise fail("export-unsupported", f"rule {r.label}: a FIS rule needs a term", r.span)
    return cols, join


def write_fis(rs: ast.RuleSet, notes: list[Diagnostic] | None = None) -> str:
    """The FIS text of a prepared ruleset; ``notes`` gets a warning per term the export adds
    to an input (fis_terms)."""
    ops = effective_operators(rs)
    kinds = {is_sugeno(v.terms) for v in rs.outputs}
    if len(kinds) > 1:
        raise fail("export-unsupported", "FIS systems are all Mamdani or all Sugeno; this one "
                   "has both kinds of outputs", rs.span)
    sugeno = kinds == {True}
    methods = {effective_defuzzifier(v, ops) for v in rs.outputs}
    if len(methods) > 1:
        raise fail("export-unsupported", "a FIS system has one DefuzzMethod; the outputs use "
                   f"{', '.join(sorted(methods))}", rs.span)
    method = methods.pop() if methods else kind_default(sugeno)
    for v in rs.outputs:
        mid = (v.universe.lo + v.universe.hi) / 2
        if v.default in (ast.HOLD, ast.NAN) or float(v.default) != mid:
            raise fail("export-unsupported", f"output '{v.name}' has default {v.default}: MATLAB "
                       f"takes the midpoint {spell(mid)} of the range when no rule fires", v.span)
    agg = ops["sugeno_aggregation"] if sugeno else ops["aggregation"]
    if sugeno and agg != "unbounded_sum":
        raise fail("export-unsupported", f"the Sugeno aggregation {agg}: MATLAB adds the rules",
                   rs.span)
    need = {"AndMethod": (vocab.FIS_AND, ops["and"]), "OrMethod": (vocab.FIS_OR, ops["or"]),
            "ImpMethod": (vocab.FIS_IMP, ops["implication"]), "AggMethod": (vocab.FIS_AGG, agg),
            "DefuzzMethod": (vocab.FIS_DEFUZZ, method)}
    rules = list(rs.rules)
    flat, problems = [], []
    derived = DerivedTerms({v.name: v for v in rs.inputs})
    for r in rules:  # every rule FIS cannot hold, in one error
        try:
            flat += [(r, row) for row in _rows(r, rs, {**ops, "aggregation": agg}, derived)]
        except InterchangeError as err:
            problems += err.diagnostics
    if problems:
        raise InterchangeError(problems)
    check_rule_count(len(flat), rs.span)
    out = ["[System]", f"Name='{rs.name}'", f"Type='{'sugeno' if sugeno else 'mamdani'}'",
           "Version=2.0", f"NumInputs={len(rs.inputs)}", f"NumOutputs={len(rs.outputs)}",
           f"NumRules={len(flat)}"]
    for key, (table, value) in need.items():
        names = vocab.invert(table)
        if value not in names:
            raise fail("export-unsupported", f"FIS has no {key} for {value}", rs.span)
        out.append(f"{key}='{names[value]}'")
    inputs = tuple(derived.extended(v) for v in rs.inputs)
    if notes is not None:
        notes += derived.notes()
    for kind, vars_ in (("Input", inputs), ("Output", rs.outputs)):
        for i, v in enumerate(vars_, start=1):
            out += ["", f"[{kind}{i}]", f"Name='{v.name}'",
                    f"Range=[{spell(v.universe.lo)} {spell(v.universe.hi)}]",
                    f"NumMFs={len(v.terms)}"]
            out += [_fis_term(t, k) for k, t in enumerate(v.terms, start=1)]
    out += ["", "[Rules]"]
    for r, (cols, join) in flat:
        outs = [0] * len(rs.outputs)
        for c in r.conclusions:
            if c.hedges:
                raise fail("export-unsupported", f"rule {r.label}: FIS has no hedge on a "
                           f"conclusion ('{c.target} is {' '.join(c.hedges)} {c.term}')", c.span)
            k = next(i for i, v in enumerate(rs.outputs) if v.name == c.target)
            if outs[k]:
                raise fail("export-unsupported", f"rule {r.label} concludes '{c.target}' twice",
                           c.span)
            outs[k] = 1 + [t.name for t in rs.outputs[k].terms].index(c.term)
        weight = spell(1.0 if r.weight is None else r.weight)
        out.append(f"{' '.join(map(str, cols))}, {' '.join(map(str, outs))} ({weight}) : {join}")
    return "\n".join(out) + "\n"
