"""AST -> canonical text. `parse(format_ruleset(r)) == r` for every valid RuleSet, and
formatting formatted text changes nothing.

Numbers: whole floats print as integers (`0`, `24`), the rest with `repr`, which
round-trips exactly. Nested `and`/`or` operands are always parenthesised, so the
tree shape survives (the parser flattens only `a and b and c`).
"""

from __future__ import annotations

import re
import unicodedata

from . import ast
from .vocabulary import EVENT_THRESHOLD

LINE_WIDTH = 96
KEYWORDS = frozenset(
    "ruleset include operators terms uniform input output in from uses default hold defuzzifier "
    "fact event above counter counts rule reset when block if then is not and or with any very "
    "somewhat extremely seldom".split()
)
_NAME = re.compile(r"[^\W\d]\w*")
_PRINTABLE_ESCAPES = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\t": "\\t", "\r": "\\r"}


def number(x: float) -> str:
    if float(x).is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(float(x))


def string(text: str) -> str:
    out = []
    for ch in text:
        if ch in _PRINTABLE_ESCAPES:
            out.append(_PRINTABLE_ESCAPES[ch])
        elif ch.isprintable() and unicodedata.category(ch) != "Cf":
            out.append(ch)
        else:  # controls, bidi and other format characters: keep them visible
            out.append(f"\\u{ord(ch):04x}" if ord(ch) <= 0xFFFF else f"\\U{ord(ch):08x}")
    return '"' + "".join(out) + '"'


def is_plain_name(text: str) -> bool:
    return bool(_NAME.fullmatch(text)) and text not in KEYWORDS and \
        unicodedata.normalize("NFKC", text) == text


def expr(e, nested: bool = False) -> str:
    if isinstance(e, ast.Is):
        words = [e.var, "is", *e.hedges, e.term if e.term is not None else "any"]
        return " ".join(words)
    if isinstance(e, ast.FactRef):
        return e.name
    if isinstance(e, ast.CounterCmp):
        return f"{e.counter} {e.op} {e.value}"
    if isinstance(e, ast.Not):
        return "not " + expr(e.operand, nested=True)
    joiner = " and " if isinstance(e, ast.And) else " or "
    text = joiner.join(expr(o, nested=True) for o in e.operands)
    return f"({text})" if nested else text


def term(t: ast.Term) -> str:
    return f"{t.name} = {t.shape}({', '.join(number(p) for p in t.params)})"


def term_body(terms: tuple[ast.Term, ...], head: str) -> str:
    if not terms:
        return head
    inline = head + " { " + "  ".join(term(t) for t in terms) + " }"
    if len(inline) <= LINE_WIDTH:
        return inline
    return head + " {\n" + "".join(f"  {term(t)}\n" for t in terms) + "}"


def termset(ts: ast.TermSet) -> str:
    head = f"terms {ts.name}"
    if ts.partition is not None:
        head += " = uniform " + " ".join(ts.partition.labels)
        return term_body(ts.terms, head)
    return head + " {" + ("\n" + "".join(f"  {term(t)}\n" for t in ts.terms) if ts.terms else " ") + "}"


def variable(var) -> str:
    kind = "input" if isinstance(var, ast.InputVar) else "output"
    parts = [kind, var.name]
    if var.description is not None:
        parts.append(string(var.description))
    parts.append(f"in [{number(var.universe.lo)}, {number(var.universe.hi)}]")
    if var.scale is not None:
        parts.append(f"from [{number(var.scale.lo)}, {number(var.scale.hi)}]")
        if var.unit is not None:
            parts.append(var.unit if is_plain_name(var.unit) else string(var.unit))
    if isinstance(var, ast.OutputVar):
        if var.default is not None:
            parts.append("default " + (ast.HOLD if var.default == ast.HOLD else number(var.default)))
        if var.defuzzifier is not None:
            parts.append(f"defuzzifier {var.defuzzifier}")
    if var.uses:
        parts.append("uses " + ", ".join(var.uses))
    return term_body(var.terms, " ".join(parts))


def described(head: str, description: str | None) -> str:
    return head if description is None else f"{head} {string(description)}"


def counter(c: ast.CounterDecl) -> str:
    text = f"counter {c.name} counts rule {c.rule}"
    if c.threshold != EVENT_THRESHOLD:
        text += f" above {number(c.threshold)}"
    if c.reset is not None:
        text += f" reset when {expr(c.reset)}"
    return text


def event(e: ast.EventDecl) -> str:
    text = described(f"event {e.name}", e.description)
    return text if e.threshold == EVENT_THRESHOLD else f"{text} above {number(e.threshold)}"


def rule(r: ast.Rule) -> str:
    head = "rule" + "".join(f" {x}" for x in (r.number, r.name) if x is not None)
    then = " and ".join(c.target if c.term is None else f"{c.target} is {c.term}"
                        for c in r.conclusions)
    text = f"{head}: if {expr(r.premise)} then {then}"
    return text if r.weight is None else f"{text} with {number(r.weight)}"


def block(b: ast.Block) -> str:
    return f"block {b.name} {{\n" + "".join(f"  {rule(r)}\n" for r in b.rules) + "}"


def operators(settings: tuple[ast.OperatorSetting, ...]) -> str:
    lines = "".join(f"  {s.key} = {s.value}\n" for s in settings)
    return "operators {\n" + lines + "}"


def format_ruleset(r: ast.RuleSet) -> str:
    sections = [[described(f"ruleset {r.name}", r.description)]]
    sections.append([f"include {string(i.path)}" for i in r.includes])
    sections.append([operators(r.operators)] if r.operators else [])
    sections.append([termset(ts) for ts in r.termsets])
    sections.append([variable(v) for v in r.inputs])
    sections.append([variable(v) for v in r.outputs])
    sections.append([described(f"fact {f.name}", f.description) for f in r.facts]
                    + [event(e) for e in r.events] + [counter(c) for c in r.counters])
    sections.append(["\n\n".join(block(b) for b in r.blocks)] if r.blocks else [])
    return "\n\n".join("\n".join(s) for s in sections if s) + "\n"
