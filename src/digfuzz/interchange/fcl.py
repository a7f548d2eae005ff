"""IEC 61131-7 FCL (jFuzzyLogic's dialect: RANGE, and shape names for the smooth terms),
read with a lark grammar (fcl.lark) and written from a prepared ruleset.

`DEFAULT := NC` ("no change") is digfuzz's `default hold`. Without RANGE, a variable's
universe is the span of its terms' parameters (IEC has no universe)."""

from __future__ import annotations

from functools import lru_cache

from ..dsl import ast
from ..dsl.limits import MAX_DEPTH
from ..dsl.syntax_errors import end_span
from ..span import NO_SPAN, Span
from . import vocab
from .build import Choice, is_sugeno, kind_default, operator_settings
from .common import (
    check_name, check_rule_count, check_size, effective_defuzzifier, effective_operators, fail,
    number, spell, span_at,
)
from .options import ImportOptions


@lru_cache(maxsize=1)
def parser():
    from lark import Lark

    return Lark.open("fcl.lark", rel_to=__file__, parser="lalr", propagate_positions=True)


def _span(file: str, node) -> Span:
    meta = getattr(node, "meta", None)
    if meta is not None and not getattr(meta, "empty", True):
        return Span(file, meta.line, meta.column, meta.end_line, meta.end_column)
    line, col = getattr(node, "line", 0) or 0, getattr(node, "column", 0) or 0
    return span_at(file, line, col, len(str(node))) if line else NO_SPAN


class FclReader:
    def __init__(self, text: str, file: str, options: ImportOptions, renames: dict[str, str]):
        self.text, self.file, self.options, self.renames = text, file, options, renames

    def err(self, code, message, span, hint=None):
        return fail(code, message, span, hint, self.text)

    def name(self, tok, what: str) -> str:
        return check_name(str(tok), what, _span(self.file, tok), self.text, self.renames)

    def num(self, node) -> float:
        tok = node.children[0]
        return number(str(tok), "number", _span(self.file, tok), self.text)

    def parse(self):
        from lark.exceptions import UnexpectedInput

        try:
            return parser().parse(self.text)
        except UnexpectedInput as e:
            expected = sorted(getattr(e, "expected", None) or getattr(e, "allowed", None) or ())
            hint = f"expected one of {', '.join(expected[:8])}" if expected else None
            token = getattr(e, "token", None)
            if token is not None and token.type == "$END":  # lark places it on the last token
                raise self.err("fcl-syntax", "unexpected end of file", end_span(self.text, self.file),
                               hint) from None
            span = span_at(self.file, e.line if e.line > 0 else 1, e.column if e.column > 0 else 1)
            found = token or getattr(e, "char", "")
            raise self.err("fcl-syntax", f"unexpected '{found}'", span, hint) from None

    def term(self, node, output: bool) -> ast.Term:
        _, name_tok, mf = node.children
        name = self.name(name_tok, "term")
        span = _span(self.file, node)
        if mf.data == "points":
            values = tuple(v for p in mf.children for v in (self.num(p.children[0]),
                                                            self.num(p.children[1])))
            return ast.Term(name, "points", values, span)
        if mf.data == "singleton":
            if not output:
                raise self.err("unsupported-term", f"term '{name}': a singleton on an input",
                               span, "unsupported: input singleton")
            return ast.Term(name, "constant", (self.num(mf.children[0]),), span)
        kind = str(mf.children[0]).lower()
        values = tuple(self.num(c) for c in mf.children[1:])
        shape = vocab.FCL_SHAPES.get(kind)
        if shape is None:
            raise self.err("unsupported-term", f"term '{name}': digfuzz has no {kind} shape",
                           _span(self.file, mf.children[0]), f"unsupported: {kind}")
        if len(values) != len(shape.order):
            raise self.err("fcl-syntax", f"term '{name}': {kind} takes {len(shape.order)} "
                           f"parameters, got {len(values)}", span)
        return ast.Term(name, shape.digfuzz, shape.from_foreign(values), span)

    def universe(self, node, terms: tuple[ast.Term, ...], span: Span) -> ast.Range:
        found = [c for c in node.children if getattr(c, "data", None) == "range"]
        if found:
            r = found[-1]
            return ast.Range(self.num(r.children[1]), self.num(r.children[2]), _span(self.file, r))
        xs = [p for t in terms for p in (t.params[0::2] if t.shape == "points" else t.params)]
        if not xs:
            raise self.err("fcl-syntax", "a variable without RANGE or terms", span)
        return ast.Range(min(xs), max(xs), span)

    def choice(self, node, table: dict, what: str) -> Choice:
        tok = node.children[1]
        value = str(tok).lower()
        if value not in table:
            raise self.err("unsupported-operators", f"{what} {tok}: digfuzz's counterparts are "
                           f"{', '.join(k.upper() for k in table)}", _span(self.file, tok),
                           f"unsupported: {what} {tok}")
        return Choice(table[value], _span(self.file, tok))

    def condition(self, node, depth: int = 0) -> ast.Expr:
        if depth > MAX_DEPTH:
            raise self.err("limit-depth", f"expression nested more than {MAX_DEPTH} levels deep",
                           _span(self.file, node))
        span = _span(self.file, node)
        if node.data == "is_term":
            toks = node.children
            hedges = ("not",) if len(toks) == 4 else ()
            return ast.Is(self.name(toks[0], "variable"), self.name(toks[-1], "term"), hedges, span)
        if node.data == "negation":
            return ast.Not(self.condition(node.children[1], depth + 1), span)
        parts = tuple(self.condition(c, depth + 1) for c in node.children
                      if hasattr(c, "data"))  # the trees, not the AND / OR tokens
        return (ast.And if node.data == "conjunction" else ast.Or)(parts, span)

    def rule(self, node) -> ast.Rule:
        kids = [c for c in node.children]
        cond = next(c for c in kids if getattr(c, "data", None) not in (None, "conclusion", "number"))
        concl = [c for c in kids if getattr(c, "data", None) == "conclusion"]
        weights = [c for c in kids if getattr(c, "data", None) == "number"]
        premise = self.condition(cond)
        for c in concl:
            if len(c.children) == 4:
                raise self.err("unsupported-hedge", "a hedge on a conclusion ('IS NOT'): "
                               "IEC 61131-7 concludes plain terms", _span(self.file, c),
                               "unsupported: hedge on a conclusion")
        conclusions = tuple(ast.Conclusion(self.name(c.children[0], "variable"),
                                           self.name(c.children[-1], "term"), _span(self.file, c))
                            for c in concl)
        weight = self.num(weights[0]) if weights else None
        return ast.Rule(premise, conclusions, number=int(str(kids[1])), weight=weight,
                        span=_span(self.file, node))

    def read(self) -> ast.RuleSet:
        check_size(self.text, self.file)
        tree = self.parse()
        kids = tree.children
        name_tok = kids[1] if len(kids) > 1 and not hasattr(kids[1], "data") and \
            str(kids[1]).upper() != "END_FUNCTION_BLOCK" else None
        name = self.name(name_tok, "function block") if name_tok is not None else "imported"
        items = [c for c in kids if hasattr(c, "data")]
        declared_in = [self.name(d.children[0], "input") for i in items if i.data == "var_input"
                       for d in i.children if getattr(d, "data", None) == "var_decl"]
        declared_out = [self.name(d.children[0], "output") for i in items if i.data == "var_output"
                        for d in i.children if getattr(d, "data", None) == "var_decl"]
        fuzz = {self.name(i.children[1], "input"): i for i in items if i.data == "fuzzify"}
        defuzz = {self.name(i.children[1], "output"): i for i in items if i.data == "defuzzify"}
        inputs = []
        for n in declared_in:
            node = fuzz.get(n)
            if node is None:
                raise self.err("fcl-syntax", f"input '{n}' has no FUZZIFY block", _span(self.file, tree))
            terms = tuple(self.term(t, False) for t in node.children
                          if getattr(t, "data", None) == "term")
            inputs.append(ast.InputVar(n, self.universe(node, terms, _span(self.file, node)),
                                       terms=terms, span=_span(self.file, node)))
        outputs, m_agg, s_agg = [], [], []
        for n in declared_out:
            node = defuzz.get(n)
            if node is None:
                raise self.err("fcl-syntax", f"output '{n}' has no DEFUZZIFY block", _span(self.file, tree))
            outputs.append(self.output(n, node, m_agg, s_agg))
        blocks, conj, disj, impl = [], [], [], []
        for node in (i for i in items if i.data == "ruleblock"):
            rules = []
            for c in node.children[2:]:
                kind = getattr(c, "data", None)
                if kind == "and_method":
                    conj.append(self.choice(c, vocab.FCL_AND, "AND"))
                elif kind == "or_method":
                    disj.append(self.choice(c, vocab.FCL_OR, "OR"))
                elif kind == "act":
                    impl.append(self.choice(c, vocab.FCL_ACT, "ACT"))
                elif kind == "accu":  # IEC puts ACCU here; it then holds for every output
                    acc = self.choice(c, vocab.FCL_ACCU, "ACCU")
                    for v in outputs:
                        (s_agg if is_sugeno(v.terms) else m_agg).append(acc)
                elif kind == "rule":
                    rules.append(self.rule(c))
            blocks.append(ast.Block(self.name(node.children[1], "rule block"), tuple(rules),
                                    _span(self.file, node)))
        check_rule_count(sum(len(b.rules) for b in blocks), _span(self.file, tree))
        numbers = [r.number for b in blocks for r in b.rules]
        if len(set(numbers)) < len(numbers):  # FCL numbers rules per block, digfuzz per file
            blocks = [ast.Block(b.name, tuple(ast.Rule(r.premise, r.conclusions, weight=r.weight,
                                                       span=r.span) for r in b.rules), b.span)
                      for b in blocks]
        for v in outputs:
            if not is_sugeno(v.terms) and not any(True for _ in m_agg):
                m_agg.append(Choice("max"))
        ops = operator_settings(conj, disj, impl, m_agg, s_agg, [])
        return ast.RuleSet(name, operators=ops, inputs=tuple(inputs), outputs=tuple(outputs),
                           blocks=tuple(blocks), span=_span(self.file, tree))

    def output(self, n: str, node, m_agg: list, s_agg: list) -> ast.OutputVar:
        span = _span(self.file, node)
        terms = tuple(self.term(t, True) for t in node.children if getattr(t, "data", None) == "term")
        universe = self.universe(node, terms, span)
        sugeno = is_sugeno(terms)
        method, default = None, None
        for c in node.children:
            kind = getattr(c, "data", None)
            if kind == "method":
                m = self.choice(c, vocab.FCL_METHODS, "METHOD")
                if (m.value == "weighted_average") != sugeno:
                    raise self.err("unsupported", f"METHOD {c.children[1]} on output '{n}' with "
                                   f"{'singleton' if sugeno else 'membership-function'} terms",
                                   m.span)
                method = m.value
            elif kind == "accu":
                (s_agg if sugeno else m_agg).append(self.choice(c, vocab.FCL_ACCU, "ACCU"))
            elif kind == "default":
                value = c.children[1]
                if getattr(value, "data", None) == "number":
                    default = self.num(value)
                elif str(value).upper() == "NC":
                    default = ast.HOLD
                else:
                    raise self.err("fcl-syntax", f"DEFAULT := {value}: a number or NC",
                                   _span(self.file, value))
        if default is None:
            raise self.err("fcl-syntax", f"output '{n}' has no DEFAULT (the value when no rule "
                           "fires)", span, "add DEFAULT := 0; or DEFAULT := NC; (no change)")
        own = method if method not in (None, kind_default(sugeno)) else None
        return ast.OutputVar(n, universe, default=default, defuzzifier=own, terms=terms, span=span)


def read_fcl(text: str, file: str, options: ImportOptions, renames: dict[str, str]) -> ast.RuleSet:
    return FclReader(text, file, options, renames).read()


# --- writing ------------------------------------------------------------------------------

def _fcl_term(t: ast.Term, output: bool) -> str:
    if t.shape in ("constant", "singleton") and output:
        return f"TERM {t.name} := {spell(t.params[0])};"
    if t.shape == "points":
        pts = " ".join(f"({spell(x)}, {spell(y)})" for x, y in zip(t.params[0::2], t.params[1::2]))
        return f"TERM {t.name} := {pts};"
    found = [(k, m) for k, m in vocab.FCL_SHAPES.items() if m.digfuzz == t.shape]
    if not found:
        raise fail("export-unsupported", f"term '{t.name}': FCL has no {t.shape} shape", t.span)
    kind, m = found[0]
    values = m.to_foreign(t.params)
    return f"TERM {t.name} := {kind} {' '.join(spell(v) for v in values)};"


def _fcl_expr(e: ast.Expr, top: bool = True) -> str:
    if isinstance(e, ast.Is):
        if e.term is None or e.hedges not in ((), ("not",)):
            raise fail("export-unsupported", f"FCL has no hedge or 'any' ('{e.var} is "
                       f"{' '.join(e.hedges)} {e.term or 'any'}')", e.span)
        return f"{e.var} IS {'NOT ' if e.hedges else ''}{e.term}"
    if isinstance(e, (ast.And, ast.Or)):
        joined = f" {'AND' if isinstance(e, ast.And) else 'OR'} ".join(
            _fcl_expr(x, False) for x in e.operands)
        return joined if top else f"({joined})"
    raise fail("export-unsupported", f"FCL cannot write the premise {type(e).__name__}", e.span)


def write_fcl(rs: ast.RuleSet) -> str:
    ops = effective_operators(rs)
    tables = {"AND": (vocab.FCL_AND, ops["and"]), "OR": (vocab.FCL_OR, ops["or"]),
              "ACT": (vocab.FCL_ACT, ops["implication"])}
    out = [f"FUNCTION_BLOCK {rs.name}", "", "VAR_INPUT"]
    out += [f"  {v.name} : REAL;" for v in rs.inputs] + ["END_VAR", "", "VAR_OUTPUT"]
    out += [f"  {v.name} : REAL;" for v in rs.outputs] + ["END_VAR", ""]
    for v in rs.inputs:
        out += [f"FUZZIFY {v.name}", f"  RANGE := ({spell(v.universe.lo)} .. {spell(v.universe.hi)});"]
        out += [f"  {_fcl_term(t, False)}" for t in v.terms] + ["END_FUZZIFY", ""]
    for v in rs.outputs:
        sugeno = is_sugeno(v.terms)
        if sugeno and any(t.shape == "linear" for t in v.terms):
            raise fail("export-unsupported", f"output '{v.name}': FCL has no linear terms", v.span)
        agg = ops["sugeno_aggregation"] if sugeno else ops["aggregation"]
        method = effective_defuzzifier(v, ops)
        if method == "weighted_sum":
            raise fail("export-unsupported", f"output '{v.name}': FCL has no weighted sum", v.span)
        out += [f"DEFUZZIFY {v.name}",
                f"  RANGE := ({spell(v.universe.lo)} .. {spell(v.universe.hi)});"]
        out += [f"  {_fcl_term(t, True)}" for t in v.terms]
        if v.default == ast.NAN:
            raise fail("export-unsupported", f"output '{v.name}' has default nan: FCL's DEFAULT "
                       "is a number or NC", v.span)
        default = "NC" if v.default == ast.HOLD else spell(float(v.default))
        out += [f"  ACCU : {vocab.invert(vocab.FCL_ACCU)[agg].upper()};",
                f"  METHOD : {vocab.invert(vocab.FCL_METHODS)[method].upper()};",
                f"  DEFAULT := {default};", "END_DEFUZZIFY", ""]
    for key, (table, value) in tables.items():
        if value not in vocab.invert(table):
            raise fail("export-unsupported", f"FCL has no {key} for {value}", rs.span)
    used = {r.number for r in rs.rules if r.number is not None}
    fresh = (n for n in range(1, len(rs.rules) + len(used) + 2) if n not in used)
    for b in rs.blocks:
        out += [f"RULEBLOCK {b.name}"]
        out += [f"  {key} : {vocab.invert(table)[value].upper()};"
                for key, (table, value) in tables.items()]
        for r in b.rules:
            for c in r.conclusions:
                if c.hedges:
                    raise fail("export-unsupported", f"rule {r.label}: FCL has no hedge on a "
                               f"conclusion ('{c.target} is {' '.join(c.hedges)} {c.term}')",
                               c.span)
            concl = ", ".join(f"{c.target} IS {c.term}" for c in r.conclusions)
            weight = f" WITH {spell(r.weight)}" if r.weight is not None else ""
            number_ = r.number if r.number is not None else next(fresh)
            out.append(f"  RULE {number_} : IF {_fcl_expr(r.premise)} THEN {concl}{weight};")
        out += ["END_RULEBLOCK", ""]
    out.append("END_FUNCTION_BLOCK")
    return "\n".join(out) + "\n"
