"""Parse tree -> AST, mechanically: one method per grammar rule, spans from meta and tokens.

No lookups and no I/O happen here: unknown names, bad numbers and includes are the
checker's and the loader's business. The only errors raised are about literals that
the grammar cannot express precisely (a rule number that is not a whole number, an
invalid escape, a number that underflows: check_numbers.literal_underflow), names the
lexer takes but the language refuses (invisible or compatibility characters: names.py)
and the name-length limit; they are positioned DslSyntaxErrors.

Names are kept as written, in NFC (never NFKC: that would turn a fullwidth `ｉｓ` into
the keyword `is`).
"""

from __future__ import annotations

import unicodedata
from dataclasses import replace

from lark import Token, Transformer, v_args

from ..errors import Diagnostic, DslSyntaxError
from ..span import Span
from . import ast
from .check_numbers import literal_underflow
from .limits import MAX_NAME_LENGTH
from .names import closest_keyword, name_problem

_ESCAPES = {"\\": "\\", '"': '"', "n": "\n", "t": "\t", "r": "\r"}


def token_span(filename: str, tok: Token) -> Span:
    return Span(filename, tok.line, tok.column, tok.end_line, tok.end_column)


def meta_span(filename: str, meta) -> Span:
    if getattr(meta, "empty", True):
        return Span(filename, 0, 0, 0, 0)
    return Span(filename, meta.line, meta.column, meta.end_line, meta.end_column)


def _fail(span: Span, message: str, code: str, hint: str | None = None):
    raise DslSyntaxError(Diagnostic("error", message, span, hint, code))


def decode_string(text: str, span: Span) -> str:
    """The body of a double-quoted literal with \\\\ \\" \\n \\t \\r \\uXXXX \\UXXXXXXXX escapes."""
    body, out, i = text[1:-1], [], 0
    while i < len(body):
        ch = body[i]
        if ch != "\\":
            out.append(ch)
            i += 1
            continue
        nxt = body[i + 1]
        if nxt in _ESCAPES:
            out.append(_ESCAPES[nxt])
            i += 2
            continue
        width = {"u": 4, "U": 8}.get(nxt)
        digits = body[i + 2 : i + 2 + width] if width else ""
        try:
            if not width or len(digits) != width:
                raise ValueError
            out.append(chr(int(digits, 16)))
        except (ValueError, OverflowError):
            _fail(span, f"invalid escape '\\{nxt}' in a string", "bad-escape",
                  'use \\\\ \\" \\n \\t \\r \\uXXXX or \\UXXXXXXXX')
        i += 2 + width
    return "".join(out)


@v_args(meta=True)
class ToAst(Transformer):
    def __init__(self, filename: str):
        super().__init__(visit_tokens=False)
        self.filename = filename
        self._name_tokens: list[Token] = []  # the NAME of every name so far, in order
        self._labels: tuple = (None, [])  # the last UniformPartition and its label tokens

    # --- leaves ------------------------------------------------------------------
    def _span(self, meta) -> Span:
        return meta_span(self.filename, meta)

    def _tok(self, tok: Token) -> Span:
        return token_span(self.filename, tok)

    def name(self, meta, children):
        (tok,) = children
        self._name_tokens.append(tok)
        return self._checked_name(tok)

    def _checked_name(self, tok: Token) -> str:
        """The text of a NAME or MACHINE_NAME token, refused with a positioned error where
        it holds a character names may not hold, or is too long."""
        text = unicodedata.normalize("NFC", str(tok))  # a no-op: the parser's text is NFC
        problem = name_problem(str(tok))
        if problem is not None:
            i, code, message, hint = problem
            col = tok.column + i
            _fail(Span(self.filename, tok.line, col, tok.line, col + 1), message, code, hint)
        if len(text) > MAX_NAME_LENGTH:
            _fail(self._tok(tok), f"name is {len(text)} characters long, over the limit of "
                  f"{MAX_NAME_LENGTH}", "limit-name")
        return text

    def _number(self, item) -> float:
        if not isinstance(item, Token):
            return item
        self._underflow(item)
        return float(item)

    def _underflow(self, tok: Token) -> None:
        """A non-zero literal that reads as 0 or a subnormal (check_numbers)."""
        problem = literal_underflow(str(tok))
        if problem:
            _fail(self._tok(tok), *problem)

    def _int(self, tok: Token, what: str) -> int:
        text = str(tok).lstrip("+")
        if not text.lstrip("-").isdigit() or len(text) > 18:
            _fail(self._tok(tok), f"{what} must be a whole number, not {tok}", "not-an-integer")
        return int(text)

    def _whole_or_float(self, tok: Token) -> int | float:
        """An int for a plain whole literal, else a float: the checker, not the parser,
        refuses 1.5 there (a positioned semantic error, reported with the others). Very
        long digit strings become floats too (int() refuses them past ~4300 digits)."""
        text = str(tok).lstrip("+")
        if text.lstrip("-").isdigit() and len(text) <= 18:
            return int(text)
        self._underflow(tok)
        return float(text)

    def _string(self, tok: Token) -> str:
        return decode_string(str(tok), self._tok(tok))

    def _typed(self, children, *types):
        return [c for c in children if not (isinstance(c, Token) and c.type in types)]

    # --- top level -----------------------------------------------------------------
    def start(self, meta, children):
        head, items = children[0], children[1:]
        if isinstance(head, ast.Include):  # `properties for "FILE"`
            return replace(self._ruleset(meta, "", None, items), properties_for=head)
        (name, description) = head
        return self._ruleset(meta, name, description, items)

    def properties_header(self, meta, children):
        (tok,) = self._typed(children, "PROPERTIES", "FOR")
        return ast.Include(self._string(tok), self._span(meta))

    def library(self, meta, children):
        return self._ruleset(meta, "<library>", None, children)

    def _ruleset(self, meta, name, description, items):
        kinds: dict[type, list] = {}
        for item in items:
            kinds.setdefault(type(item), []).append(item)

        def of(cls):
            return tuple(kinds.get(cls, ()))

        operators = tuple(s for group in of(_Operators) for s in group.settings)
        machines = of(ast.MachineDecl)
        if len(machines) > 1:  # the AST holds one: refuse the second here, where it stands
            first, second = machines[:2]
            _fail(second.span, f"a second machine line (machine {second.name}): a ruleset is "
                  "written for one machine", "duplicate-machine",
                  f"the first, machine {first.name}, is at line {first.span.line}")
        return ast.RuleSet(
            name=name, description=description, includes=of(ast.Include), operators=operators,
            termsets=of(ast.TermSet), inputs=of(ast.InputVar), outputs=of(ast.OutputVar),
            facts=of(ast.FactDecl), events=of(ast.EventDecl), counters=of(ast.CounterDecl),
            blocks=of(ast.Block), span=self._span(meta),
            machine=machines[0] if machines else None, roles=of(ast.RoleDecl),
            expects=of(ast.Expect),
        )

    def header(self, meta, children):
        rest = self._typed(children, "RULESET")
        return rest[0], (self._string(rest[1]) if len(rest) > 1 else None)

    def include(self, meta, children):
        (tok,) = self._typed(children, "INCLUDE")
        return ast.Include(self._string(tok), self._span(meta))

    def machine(self, meta, children):
        (tok,) = self._typed(children, "MACHINE")
        return ast.MachineDecl(self._checked_name(tok), self._span(meta))

    def role(self, meta, children):
        role, target = self._typed(children, "ROLE")
        # the two names just transformed are this item's last two NAME tokens
        role_tok, target_tok = self._name_tokens[-2:]
        return ast.RoleDecl(role, target, self._span(meta), self._tok(target_tok),
                            self._tok(role_tok))

    def sensor(self, meta, children):
        (signal,) = self._typed(children, "SENSOR")
        return {"sensor": signal.text, "sensor_span": signal.span}

    def drives(self, meta, children):
        (signal,) = self._typed(children, "DRIVES")
        return {"drives": signal.text, "drives_span": signal.span}

    def signal(self, meta, children):
        part, name = (c for c in children if not isinstance(c, Token))
        return _Spanned(f"{part}.{name}", self._span(meta))

    def operators(self, meta, children):
        return _Operators(tuple(self._typed(children, "OPERATORS")))

    def setting(self, meta, children):
        key, value = children
        if isinstance(value, Token):
            value = self._int(value, f"the value of '{key}'")
        return ast.OperatorSetting(key, value, self._span(meta))

    def op_key(self, meta, children):
        (item,) = children
        return str(item)

    # --- term sets -----------------------------------------------------------------------
    def uniform_termset(self, meta, children):
        name, partition, *body = self._typed(children, "TERMS")
        if body and self._labels[0] is partition:
            self._swallowed_termset(self._labels[1])
        return ast.TermSet(name, partition, tuple(body[0]) if body else (), self._span(meta))

    def _swallowed_termset(self, labels: list[Token]) -> None:
        """`uniform` takes every name after it, so a misspelt `terms NAME { ... }` on a
        later line reads as two more labels and a body of extra terms: refuse that."""
        if len(labels) < 3:
            return
        typo, _ = labels[-2:]
        if typo.line > labels[-3].end_line and typo.line == labels[-1].line:
            keyword = closest_keyword(str(typo), ("terms",))
            if keyword is not None:
                _fail(self._tok(typo), f"unknown keyword '{typo}': did you mean '{keyword}'?",
                      "unknown-keyword", f"as written, '{typo}' is a label of the term set on "
                      f"line {labels[0].line}")

    def listed_termset(self, meta, children):
        name, body = self._typed(children, "TERMS")
        return ast.TermSet(name, None, tuple(body), self._span(meta))

    def uniform(self, meta, children):
        labels = tuple(self._typed(children, "UNIFORM"))
        partition = ast.UniformPartition(labels, self._span(meta))
        self._labels = (partition, self._name_tokens[-len(labels):])
        return partition

    def term_body(self, meta, children):
        return list(children)

    def term(self, meta, children):
        name, shape, *params = children
        values = tuple(self._number(p) for p in params if p is not None)
        return ast.Term(name, shape, values, self._span(meta))

    def formula_term(self, meta, children):
        """`name = function("...")`: the formula is parsed by the checker (check_formulas),
        so every text the grammar accepts parses."""
        name, shape, tok = children
        return ast.Term(name, shape, (), self._span(meta), self._string(tok), self._tok(tok))

    # --- declarations ------------------------------------------------------------------
    def _var_fields(self, children) -> dict:
        fields: dict = {"name": children[0]}
        for item in children[1:]:
            if isinstance(item, Token):  # STRING: the description
                fields["description"] = self._string(item)
            elif isinstance(item, ast.Range):
                fields["universe"] = item
            elif isinstance(item, list):
                fields["terms"] = tuple(item)
            else:
                fields.update(item)
        return fields

    def input(self, meta, children):
        fields = self._var_fields(self._typed(children, "INPUT"))
        return ast.InputVar(span=self._span(meta), **fields)

    def output(self, meta, children):
        fields = self._var_fields(self._typed(children, "OUTPUT"))
        return ast.OutputVar(span=self._span(meta), **fields)

    def universe(self, meta, children):
        return self._typed(children, "IN")[0]

    def scale(self, meta, children):
        rest = self._typed(children, "FROM")
        fields = {"scale": rest[0]}
        if len(rest) > 1:
            fields["unit"], fields["unit_span"] = rest[1].text, rest[1].span
        return fields

    def unit(self, meta, children):
        (unit,) = children
        return _Spanned(self._string(unit) if isinstance(unit, Token) else unit, self._span(meta))

    def uses(self, meta, children):
        return {"uses": tuple(self._typed(children, "USES"))}

    def default(self, meta, children):
        (value,) = self._typed(children, "DEFAULT")
        if isinstance(value, Token) and value.type == "HOLD":
            return {"default": ast.HOLD}
        if isinstance(value, Token) and value.type == "NAN":
            return {"default": ast.NAN}
        return {"default": self._number(value)}

    def defuzz(self, meta, children):
        name, *grid = self._typed(children, "DEFUZZIFIER")
        if not grid:
            return {"defuzzifier": name}
        return {"defuzzifier": name, "grid": self._int(grid[0], "a defuzzifier's grid size")}

    def range(self, meta, children):
        lo, hi = (self._number(c) for c in children)
        return ast.Range(lo, hi, self._span(meta))

    def fact(self, meta, children):
        name, *rest = self._typed(children, "FACT")
        return ast.FactDecl(name, self._string(rest[0]) if rest else None, self._span(meta))

    def event(self, meta, children):
        name, *rest = self._typed(children, "EVENT")
        fields: dict = {}
        for item in rest:
            if isinstance(item, Token):
                fields["description"] = self._string(item)
            else:
                fields["threshold"] = item
        return ast.EventDecl(name, span=self._span(meta), **fields)

    def counter(self, meta, children):
        name, ref, *rest = self._typed(children, "COUNTER", "COUNTS", "RULE")
        fields: dict = {}
        for item in rest:
            if isinstance(item, _Reset):
                fields["reset"] = item.expr
            elif isinstance(item, _Rearm):
                fields["rearm"] = item.value
            elif isinstance(item, _Ticks):  # `gap N ticks` or `repeat N ticks`
                fields[item.clause], fields[f"{item.clause}_span"] = item.value, item.span
            else:
                fields["threshold"] = item
        return ast.CounterDecl(name, ref, span=self._span(meta), **fields)

    def threshold(self, meta, children):
        return self._number(self._typed(children, "ABOVE")[0])

    def rearm(self, meta, children):
        return _Rearm(self._number(self._typed(children, "REARM", "BELOW")[0]))

    def gap(self, meta, children):
        (tok,) = self._typed(children, "GAP", "TICKS")
        return _Ticks("gap", self._whole_or_float(tok), self._tok(tok))

    def repeat(self, meta, children):
        (tok,) = self._typed(children, "REPEAT", "TICKS")
        return _Ticks("repeat", self._whole_or_float(tok), self._tok(tok))

    def reset(self, meta, children):
        return _Reset(self._typed(children, "RESET", "WHEN")[0])

    def rule_ref(self, meta, children):
        (item,) = children
        return self._int(item, "a rule number") if isinstance(item, Token) else item

    # --- rules -----------------------------------------------------------------------
    def block(self, meta, children):
        name, *rules = self._typed(children, "BLOCK")
        activation = rules.pop(0) if rules and isinstance(rules[0], ast.Activation) else None
        return ast.Block(name, tuple(rules), self._span(meta), activation)

    def activation(self, meta, children):
        method, *rest = self._typed(children, "ACTIVATION")
        fields: dict = {}
        for k, item in enumerate(rest):
            if isinstance(item, Token) and item.type == "ABOVE":
                fields["above"] = self._number(rest[k + 1])
            elif isinstance(item, Token) and item.type == "NUMBER" and k == 0:
                fields["count"] = self._whole_or_float(item)
        return ast.Activation(method, span=self._span(meta), **fields)

    def activation_compare(self, meta, children):
        method, op, value = self._typed(children, "ACTIVATION")
        return ast.Activation(method, comparison=str(op), value=self._number(value),
                              span=self._span(meta))

    def rule(self, meta, children):
        fields: dict = {}
        conclusions = []
        premise = None
        seen_then = False
        for item in children:
            if isinstance(item, Token):
                if item.type == "NUMBER":
                    fields["number"] = self._int(item, "a rule number")
                seen_then = seen_then or item.type == "THEN"
            elif isinstance(item, str):
                fields["name"] = item
            elif isinstance(item, ast.Conclusion):
                conclusions.append(item)
            elif isinstance(item, _Weight):
                fields["weight"] = item.value
            elif not seen_then:
                premise = item
        return ast.Rule(premise, tuple(conclusions), span=self._span(meta), **fields)

    def weight(self, meta, children):
        return _Weight(self._number(self._typed(children, "WITH")[0]))

    def conclusion(self, meta, children):
        names = [c for c in self._typed(children, "IS") if not isinstance(c, _Hedge)]
        hedges = tuple(str(c) for c in children if isinstance(c, _Hedge))
        return ast.Conclusion(names[0], names[1] if len(names) > 1 else None, self._span(meta),
                              hedges)

    # --- expressions -------------------------------------------------------------------
    def or_expr(self, meta, children):
        return ast.Or(tuple(self._typed(children, "OR")), self._span(meta))

    def and_expr(self, meta, children):
        return ast.And(tuple(self._typed(children, "AND")), self._span(meta))

    def negation(self, meta, children):
        return ast.Not(self._typed(children, "NOT")[0], self._span(meta))

    def paren(self, meta, children):
        (inner,) = children
        return inner

    def is_expr(self, meta, children):
        var, *rest = self._typed(children, "IS")
        last = rest[-1]
        term = None if isinstance(last, Token) and last.type == "ANY" else last
        return ast.Is(var, term, tuple(str(h) for h in rest[:-1]), self._span(meta))

    def hedge(self, meta, children):
        return _Hedge(str(children[0]))

    def fact_ref(self, meta, children):
        return ast.FactRef(children[0], self._span(meta))

    def counter_cmp(self, meta, children):
        name, op, value = children
        return ast.CounterCmp(name, str(op), self._int(value, "a counter comparison"),
                              self._span(meta))


    # --- properties ------------------------------------------------------------------
    def expect(self, meta, children):
        rest = self._typed(children, "EXPECT")
        name = rest[0].text if isinstance(rest[0], _Label) else None
        claim = rest[-1]
        return replace(claim, name=name, span=self._span(meta))

    def expect_label(self, meta, children):
        return _Label(children[0])

    def expect_where(self, meta, children):
        return _Where(self._typed(children, "WHERE")[0])

    def direction(self, meta, children):
        return _Direction(str(children[0]))

    def _claim_names(self, meta) -> list[Token]:
        """The NAME tokens inside this claim, in source order."""
        return [t for t in self._name_tokens if meta.start_pos <= t.start_pos < meta.end_pos]

    def _premise(self, children):
        """The expression after `when` (None without one)."""
        for i, c in enumerate(children):
            if isinstance(c, Token) and c.type == "WHEN":
                return children[i + 1]
        return None

    def bound_claim(self, meta, children):
        target, op, value = children[-3:]
        tok = self._claim_names(meta)[-1]
        return ast.Expect("bound", target, premise=self._premise(children), op=str(op),
                          value=self._number(value), target_span=self._tok(tok))

    def range_claim(self, meta, children):
        target, rng = [c for c in children if not isinstance(c, Token)][-2:]
        tok = self._claim_names(meta)[-1]
        return ast.Expect("range", target, premise=self._premise(children), range=rng,
                          target_span=self._tok(tok))

    def monotone_claim(self, meta, children):
        target, direction, wrt, *rest = self._typed(children, "IN")
        toks = self._claim_names(meta)
        return ast.Expect("monotone", target, premise=rest[0].expr if rest else None,
                          wrt=wrt, direction=str(direction), target_span=self._tok(toks[0]),
                          wrt_span=self._tok(toks[1]))

    def slope_claim(self, meta, children):
        d_target, d_wrt, op, value, *rest = children
        toks = self._claim_names(meta)[:2]
        for tok in toks:
            if not str(tok).startswith("d") or len(str(tok)) < 2:
                _fail(self._tok(tok), f"'{tok}' is not a derivative: write |dOUTPUT/dINPUT|, "
                      "e.g. |dΔz/dp3|", "bad-derivative",
                      "the d is written against the name: dΔz is the derivative of Δz")
        spans = [Span(self.filename, t.line, t.column + 1, t.end_line, t.end_column) for t in toks]
        return ast.Expect("slope", d_target[1:], premise=rest[0].expr if rest else None,
                          op=str(op), value=self._number(value), wrt=d_wrt[1:],
                          target_span=spans[0], wrt_span=spans[1])

    def never_claim(self, meta, children):
        target, premise = self._typed(children, "NO", "WHILE")
        tok = self._claim_names(meta)[0]
        return ast.Expect("never", target, premise=premise, target_span=self._tok(tok))

    def after_claim(self, meta, children):
        count, counter, ticks, target = self._typed(children, "AFTER", "WITHIN", "TICKS")
        toks = self._claim_names(meta)
        return ast.Expect("after", target, counter=counter,
                          count=self._int(count, "the number of counts after 'after'"),
                          ticks=self._int(ticks, "the number of ticks after 'within'"),
                          target_span=self._tok(toks[-1]), counter_span=self._tok(toks[0]))


class _Label:
    def __init__(self, text):
        self.text = text


class _Where:
    def __init__(self, expr):
        self.expr = expr


class _Direction(str):
    """`increasing` or `decreasing`."""


class _Spanned:
    """A piece of text with the span it came from (a unit, a signal or channel name)."""

    def __init__(self, text, span):
        self.text = text
        self.span = span


class _Hedge(str):
    """A hedge word; a str so that Is.hedges holds plain strings."""


class _Operators:
    def __init__(self, settings):
        self.settings = settings


class _Reset:
    def __init__(self, expr):
        self.expr = expr


class _Rearm:
    def __init__(self, value):
        self.value = value


class _Ticks:
    """A counter clause counted in ticks: ``clause`` is its field name on CounterDecl."""

    def __init__(self, clause, value, span):
        self.clause = clause
        self.value = value
        self.span = span


class _Weight:
    def __init__(self, value):
        self.value = value
