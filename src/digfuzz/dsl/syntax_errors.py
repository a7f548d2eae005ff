"""Lark's parse errors -> DslSyntaxError in plain words, at file:line:col with a caret.

Two layers: a generic message built from what the parser would have accepted (terminal
names mapped to words), and, for the usual confusions, a specific message chosen by
lark's `match_examples`, which replays labelled malformed snippets and picks the label
whose parser state matches the failing one.
"""

from __future__ import annotations

from functools import lru_cache

from ..errors import Diagnostic, DslSyntaxError
from ..span import Span

DECLARATIONS = ("INCLUDE", "OPERATORS", "TERMS", "INPUT", "OUTPUT", "FACT", "EVENT", "COUNTER",
                "BLOCK")
HEDGES = ("NOT", "VERY", "SOMEWHAT", "EXTREMELY", "SELDOM")

WORDS = {
    "NAME": "a name", "NUMBER": "a number", "STRING": 'a quoted string ("...")',
    "CMP": "a comparison (>=, >, <=, <, ==)", "$END": "end of file",
}

# label -> (code, message, hint). Each example is a whole file that fails at the
# confusing spot; the first error state of an example is what gets matched.
EXAMPLES: dict[tuple[str, str, str | None], list[str]] = {
    ("missing-then", "expected 'then' (or 'and' / 'or') after the premise of a rule",
     "a rule reads: rule N: if PREMISE then OUTPUT is TERM"): [
        "ruleset r block b { rule: if x is A y is B }",
        "ruleset r block b { rule: if x is A }",
        "ruleset r block b { rule: if x is A and z is B y is B }",
        "ruleset r block b { rule: if (x is A) y is B }",
    ],
    ("missing-is", "expected 'is' between a variable and its term",
     "write 'x is TERM'; a bare name is a fact"): [
        "ruleset r block b { rule: if x L then y is B }",
        "ruleset r block b { rule: if x is A and z L then y is B }",
    ],
    ("equals-for-is", "'=' is not a comparison here; a variable takes a term with 'is'",
     "write 'x is TERM'"): [
        "ruleset r block b { rule: if x = A then y is B }",
        "ruleset r block b { rule: if x is A then y = B }",
    ],
    ("unclosed-paren", "unclosed '(': expected ')'", None): [
        "ruleset r block b { rule: if (x is A then y is B }",
        "ruleset r block b { rule: if (x is A and (z is B) then y is B }",
    ],
    ("missing-universe", "a variable needs its universe: 'in [lo, hi]'",
     "e.g. input x in [0, 1] uses levels7"): [
        "ruleset r input x uses t",
        "ruleset r input x from [0, 1]",
        "ruleset r input x { a = triangle(0, 1, 2) }",
        "ruleset r input x block b {}",
        "ruleset r output y default 0",
        "ruleset r output y uses t",
        'ruleset r input x "d" uses t',
        'ruleset r output y "d" default 0',
    ],
    ("missing-term", "expected a term after 'is'", "e.g. 'x is L', or 'x is any'"): [
        "ruleset r block b { rule: if x is then y is B }",
        "ruleset r block b { rule: if x is A then y is }",
    ],
    ("missing-colon", "expected ':' after the rule's number and name",
     "a rule reads: rule 1: if ... or rule 2 name: if ..."): [
        "ruleset r block b { rule 1 if x is A then y is B }",
        "ruleset r block b { rule 1 r if x is A then y is B }",
        "ruleset r block b { rule if x is A then y is B }",
    ],
    ("rule-outside-block", "a rule must be inside a block", "wrap it: block NAME { rule ... }"): [
        "ruleset r rule 1: if x is A then y is B",
        'ruleset r "d" rule 1: if x is A then y is B',
        "ruleset r input x in [0, 1] rule 1: if x is A then y is B",
        "ruleset r input x in [0, 1] uses t rule 1: if x is A then y is B",
        "ruleset r input x in [0, 1] from [0, 1] rule 1: if x is A then y is B",
        "ruleset r input x in [0, 1] { a = triangle(0, 1, 2) } rule 1: if x is A then y is B",
        "ruleset r output y in [0, 1] default 0 rule 1: if x is A then y is B",
        "ruleset r output y in [0, 1] default hold rule 1: if x is A then y is B",
        "ruleset r fact f rule 1: if x is A then y is B",
        "ruleset r block b { } rule 1: if x is A then y is B",
    ],
    ("missing-header", "a ruleset file starts with 'ruleset NAME'",
     'e.g. ruleset arm_digging "description"'): [
        "input x in [0, 1]",
        "block b { }",
        "terms t = uniform A B",
    ],
}


def describe(terminal: str, terminals: dict[str, str]) -> str:
    if terminal in WORDS:
        return WORDS[terminal]
    return f"'{terminals.get(terminal, terminal.lower())}'"


def expected_words(accepts: set[str], terminals: dict[str, str]) -> str:
    names = set(accepts)
    parts = []
    if set(DECLARATIONS) <= names:
        names -= set(DECLARATIONS)
        parts.append("a declaration (include, operators, terms, input, output, fact, event, "
                     "counter, block)")
    if set(HEDGES) <= names:
        names -= set(HEDGES)
        parts.append("a hedge (not, very, somewhat, extremely, seldom)")
    parts += sorted(describe(t, terminals) for t in names if t != "$END")
    if "$END" in names:
        parts.append("end of file")
    if not parts:
        return "nothing more"
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " or " + parts[-1]


@lru_cache(maxsize=1)
def terminal_texts() -> dict[str, str]:
    """Terminal name -> what the user types (keywords and punctuation)."""
    from .parser import lark_parser

    out = {}
    for term in lark_parser().terminals:
        value = term.pattern.value
        if type(term.pattern).__name__ == "PatternStr":
            out[term.name] = value
        elif value.endswith(r"\b") and value[:-2].isalpha():  # a keyword: /if\b/
            out[term.name] = value[:-2]
    return out


def is_keyword(terminal: str, terminals: dict[str, str]) -> bool:
    return terminals.get(terminal, "").isalpha()


def end_span(text: str, filename: str) -> Span:
    lines = text.rstrip("\n").split("\n")  # just after the last character, so a caret shows
    line, col = len(lines), len(lines[-1]) + 1
    return Span(filename, line, col, line, col + 1)


@lru_cache(maxsize=2)
def example_states(start: str) -> tuple[tuple[int, str, tuple], ...]:
    """(LALR state number, offending token type, label) of every labelled example."""
    from lark.exceptions import UnexpectedInput

    from .parser import lark_parser

    found = []
    for label, snippets in EXAMPLES.items():
        for snippet in snippets:
            try:
                lark_parser().parse(snippet, start=start)
            except UnexpectedInput as exc:
                if exc.state is not None:
                    token = getattr(exc, "token", None)
                    found.append((exc.state.position, getattr(token, "type", ""), label))
    return tuple(found)


def classify(exc, start: str):
    """The label of the example failing in the same parser state, preferring one that
    also fails on the same kind of token. Like lark's `match_examples`, but keyed on the
    LALR state alone: that compares whole stacks, so it would miss the same mistake
    made one parenthesis deeper."""
    if exc.state is None or start != "start":  # the examples are whole ruleset files
        return None
    token = getattr(getattr(exc, "token", None), "type", "")
    same_state = [(t, label) for pos, t, label in example_states(start)
                  if pos == exc.state.position]
    for t, label in same_state:
        if t == token:
            return label
    return same_state[0][1] if same_state else None


def syntax_error(exc, text: str, filename: str, start: str = "start") -> DslSyntaxError:
    from lark.exceptions import UnexpectedCharacters, UnexpectedToken

    terminals = terminal_texts()
    if isinstance(exc, UnexpectedCharacters):
        char = text[exc.pos_in_stream]
        span = Span(filename, exc.line, exc.column, exc.line, exc.column + 1)
        hint = "a string ends at a '\"' on the same line" if char == '"' else (
            "names are letters, digits and '_'; comments start with '#'")
        message = f"unexpected character {char!r}"
        return DslSyntaxError(Diagnostic("error", message, span, hint, "syntax"), text)

    tok = exc.token if isinstance(exc, UnexpectedToken) else None
    at_end = tok is None or tok.type == "$END"
    if at_end:
        span, found = end_span(text, filename), "end of file"
    else:
        span = Span(filename, tok.line, tok.column, tok.end_line, tok.end_column)
        found = ("keyword " if is_keyword(tok.type, terminals) else "") + repr(str(tok))
        if tok.type == "NAME":
            found = f"name {str(tok)!r}"
    accepts = getattr(exc, "accepts", None) or getattr(exc, "expected", set())
    message = f"unexpected {found}; expected {expected_words(accepts, terminals)}"
    code, hint = "syntax", None
    label = classify(exc, start)
    if label is not None:
        code, specific, hint = label
        message = f"{specific} (found {found})"
    elif tok is not None and is_keyword(tok.type, terminals) and "NAME" in accepts:
        hint = f"'{str(tok)}' is a keyword and cannot be used as a name"
        code = "keyword-as-name"
    return DslSyntaxError(Diagnostic("error", message, span, hint, code), text)
