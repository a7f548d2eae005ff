"""AST -> canonical text. `parse(format_ruleset(r)) == r` for every valid RuleSet, and
formatting formatted text changes nothing. `format_source(text)` also keeps the text's
comments, each beside the item it was written beside (placement: format_comments.py).

Numbers: whole floats print as integers (`0`, `24`), the rest with `repr`, which
round-trips exactly. Nested `and`/`or` operands are always parenthesised, so the
tree shape survives (the parser flattens only `a and b and c`).
"""

from __future__ import annotations

import re
import unicodedata
from collections import Counter

from . import ast
from .format_comments import END, HEADER, OPERATORS, Notes
from .names import name_problem
from .vocabulary import EVENT_THRESHOLD, KEYWORDS

LINE_WIDTH = 96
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
    """Whether `text` reads back as this name: one NAME token the transformer accepts."""
    return bool(_NAME.fullmatch(text)) and text not in KEYWORDS and \
        unicodedata.is_normalized("NFC", text) and name_problem(text) is None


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
    if t.formula is not None:
        return f"{t.name} = {t.shape}({string(t.formula)})"
    return f"{t.name} = {t.shape}({', '.join(number(p) for p in t.params)})"


# --- comments around items -----------------------------------------------------------------


def key(node):
    """How Notes name an AST node: the start of its span (the span of its parse-tree node)."""
    return (node.span.line, node.span.col)


def leading(notes: Notes, k, indent: str, first: bool) -> list[str]:
    run = notes.leading.get(k, ())
    if not run:
        return []
    detached = k in notes.detached
    out = [""] if detached and not first else []
    for i, c in enumerate(run):
        if i and c.gap_before:
            out.append("")
        out.append(indent + c.text)
    return out + ([""] if detached else [])


def dangling(notes: Notes, k, indent: str, after_items: bool) -> list[str]:
    out: list[str] = []
    for i, c in enumerate(notes.dangling.get(k, ())):
        if c.gap_before and (i or after_items):
            out.append("")
        out.append(indent + c.text)
    return out


def annotated(lines: list[str], notes: Notes, k, indent: str = "", first: bool = False):
    """`lines` of one item with its leading, opening-line and trailing comments."""
    lines = list(lines)
    if k in notes.head:
        lines[0] += "  " + notes.head[k].text
    if k in notes.trailing:
        lines[-1] += "  " + notes.trailing[k].text
    return leading(notes, k, indent, first) + lines


def listed(head: str, items, render, notes: Notes, k) -> list[str]:
    """`head {`, one item a line (indented, with comments), `}`."""
    lines = [head + " {"]
    for i, item in enumerate(items):
        lines += annotated(["  " + render(item)], notes, key(item), "  ", i == 0)
    return lines + dangling(notes, k, "  ", bool(items)) + ["}"]


# --- items ---------------------------------------------------------------------------------


def term_body(terms: tuple[ast.Term, ...], head: str, notes: Notes, k) -> list[str]:
    if not terms:
        return [head]
    inline = head + " { " + "  ".join(term(t) for t in terms) + " }"
    if len(inline) <= LINE_WIDTH and not notes.inside(k, [key(t) for t in terms]):
        return [inline]
    return listed(head, terms, term, notes, k)


def termset(ts: ast.TermSet, notes: Notes) -> list[str]:
    head = f"terms {ts.name}"
    if ts.partition is not None:
        head += " = uniform " + " ".join(ts.partition.labels)
        return term_body(ts.terms, head, notes, key(ts))
    if not ts.terms:
        return [head + " { }"]
    return listed(head, ts.terms, term, notes, key(ts))


def variable(var, notes: Notes) -> list[str]:
    kind = "input" if isinstance(var, ast.InputVar) else "output"
    parts = [kind, var.name]
    if var.description is not None:
        parts.append(string(var.description))
    parts.append(f"in [{number(var.universe.lo)}, {number(var.universe.hi)}]")
    if var.scale is not None:
        parts.append(f"from [{number(var.scale.lo)}, {number(var.scale.hi)}]")
        if var.unit is not None:
            parts.append(var.unit if is_plain_name(var.unit) else string(var.unit))
    if isinstance(var, ast.InputVar) and var.sensor is not None:
        parts.append(f"sensor {var.sensor}")
    if isinstance(var, ast.OutputVar):
        if var.drives is not None:
            parts.append(f"drives {var.drives}")
        if var.default is not None:
            parts.append("default " + (var.default if var.default in (ast.HOLD, ast.NAN)
                                       else number(var.default)))
        if var.defuzzifier is not None:
            parts.append(f"defuzzifier {var.defuzzifier}" +
                         (f" {var.grid}" if var.grid is not None else ""))
    if var.uses:
        parts.append("uses " + ", ".join(var.uses))
    return term_body(var.terms, " ".join(parts), notes, key(var))


def described(head: str, description: str | None) -> str:
    return head if description is None else f"{head} {string(description)}"


def counter(c: ast.CounterDecl) -> str:
    text = f"counter {c.name} counts rule {c.rule}"
    if c.threshold != EVENT_THRESHOLD:
        text += f" above {number(c.threshold)}"
    if c.rearm is not None:
        text += f" rearm below {number(c.rearm)}"
    if c.gap is not None:
        text += f" gap {c.gap if isinstance(c.gap, int) else number(c.gap)} ticks"
    if c.repeat is not None:
        text += f" repeat {c.repeat if isinstance(c.repeat, int) else number(c.repeat)} ticks"
    if c.reset is not None:
        text += f" reset when {expr(c.reset)}"
    return text


def event(e: ast.EventDecl) -> str:
    text = described(f"event {e.name}", e.description)
    return text if e.threshold == EVENT_THRESHOLD else f"{text} above {number(e.threshold)}"


def rule(r: ast.Rule) -> str:
    head = "rule" + "".join(f" {x}" for x in (r.number, r.name) if x is not None)
    then = " and ".join(conclusion(c) for c in r.conclusions)
    text = f"{head}: if {expr(r.premise)} then {then}"
    return text if r.weight is None else f"{text} with {number(r.weight)}"


def conclusion(c: ast.Conclusion) -> str:
    if c.term is None:
        return c.target
    return " ".join([c.target, "is", *c.hedges, c.term])


def activation(a: ast.Activation | None) -> str:
    if a is None:
        return ""
    words = ["activation", a.method]
    if a.count is not None:
        words.append(str(a.count) if isinstance(a.count, int) else number(a.count))
    if a.above is not None:
        words += ["above", number(a.above)]
    if a.comparison is not None:
        words += [a.comparison, number(a.value)]
    return " " + " ".join(words)


def block(b: ast.Block, notes: Notes) -> list[str]:
    return listed(f"block {b.name}{activation(b.activation)}", b.rules, rule, notes, key(b))


def operators(settings: tuple[ast.OperatorSetting, ...], notes: Notes) -> list[str]:
    if settings:
        return annotated(listed("operators", settings, lambda s: f"{s.key} = {s.value}", notes,
                                OPERATORS), notes, OPERATORS, first=True)
    # No settings to print, only comments (of empty groups): they stand on their own.
    found = [*notes.leading.get(OPERATORS, ()), *notes.dangling.get(OPERATORS, ())]
    found += [n[OPERATORS] for n in (notes.head, notes.trailing) if OPERATORS in n]
    out: list[str] = []
    for i, c in enumerate(sorted(found, key=lambda c: c.pos)):
        out += ([""] if i and c.gap_before else []) + [c.text]
    return out


def section(items, notes: Notes, apart: bool = False) -> list[str]:
    """(item, render) pairs one after the other (`apart`: a blank line between items)."""
    lines: list[str] = []
    for i, (item, render) in enumerate(items):
        if apart and i:
            lines.append("")
        lines += annotated(render(item, notes), notes, key(item), first=apart or i == 0)
    return lines


def of(items, render, one_line: bool = True):
    return [(item, (lambda x, _: [render(x)]) if one_line else render) for item in items]


def fact(f: ast.FactDecl) -> str:
    return described(f"fact {f.name}", f.description)


def include(i: ast.Include) -> str:
    return f"include {string(i.path)}"


def machine(m: ast.MachineDecl) -> str:
    return f"machine {m.name}"


def role(r: ast.RoleDecl) -> str:
    return f"role {r.role} = {r.target}"


def expect(e: ast.Expect) -> str:
    """One property on one line (docs/language.md §9)."""
    when = f"when {expr(e.premise)} then " if e.premise is not None else ""
    where = f" where {expr(e.premise)}" if e.premise is not None else ""
    if e.kind == "bound":
        claim = f"{when}{e.target} {e.op} {number(e.value)}"
    elif e.kind == "range":
        claim = f"{when}{e.target} in [{number(e.range.lo)}, {number(e.range.hi)}]"
    elif e.kind == "monotone":
        claim = f"{e.target} {e.direction} in {e.wrt}{where}"
    elif e.kind == "slope":
        claim = f"|d{e.target}/d{e.wrt}| {e.op} {number(e.value)}{where}"
    elif e.kind == "never":
        claim = f"no {e.target} while {expr(e.premise)}"
    else:
        claim = f"after {e.count} {e.counter} within {e.ticks} ticks: {e.target}"
    return "expect " + (f"{e.name}: " if e.name else "") + claim


def format_ruleset(r: ast.RuleSet, notes: Notes | None = None) -> str:
    """Canonical text of `r`; with `notes` (see format_source), its comments too."""
    notes = notes if notes is not None else Notes()
    header = described(f"ruleset {r.name}", r.description)
    if r.properties_for is not None:
        header = f"properties for {string(r.properties_for.path)}"
    head = annotated([header], notes, HEADER, first=True)
    if r.machine is not None:  # part of the header: what the ruleset is written for
        head += annotated([machine(r.machine)], notes, key(r.machine))
    sections = [
        head,
        section(of(r.includes, include), notes),
        operators(r.operators, notes),
        section(of(r.termsets, termset, False), notes),
        section(of(r.inputs, variable, False), notes),
        section(of(r.outputs, variable, False), notes),
        section(of(r.facts, fact) + of(r.events, event) + of(r.counters, counter), notes),
        section(of(r.roles, role), notes),
        section(of(r.blocks, block, False), notes, apart=True),
        section(of(r.expects, expect), notes),
    ]
    text = "\n\n".join("\n".join(s) for s in sections if s) + "\n"
    tail = dangling(notes, END, "", True)
    return text + "".join(line + "\n" for line in tail)


def format_source(text: str, filename: str = "<string>") -> str:
    """Canonical text of a ruleset file, with every comment of `text` kept."""
    from ..span import normalise
    from .format_comments import attach
    from .parser import parse_with_comments

    tree, ruleset, comments = parse_with_comments(text, filename)
    return format_ruleset(ruleset, attach(tree, comments, normalise(text)))  # as tokens count


def lost_in_formatting(text: str, canonical: str, filename: str = "<string>") -> str | None:
    """What `canonical` fails to keep of `text` (None: nothing): a guard before a rewrite."""
    from .parser import parse_with_comments

    _, before, old = parse_with_comments(text, filename)
    _, after, new = parse_with_comments(canonical, filename)
    if before != after:
        return "the declarations differ"
    missing = Counter(c.rstrip() for c in old) - Counter(c.rstrip() for c in new)
    return f"comment {next(iter(missing))!r} is missing" if missing else None
