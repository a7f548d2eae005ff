"""Lark's parse errors -> DslSyntaxError in plain words, at file:line:col with a caret.

Two layers: a generic message built from what the parser would have accepted (terminal
names mapped to words), and, for the usual confusions, a specific message chosen by
lark's `match_examples`, which replays labelled malformed snippets and picks the label
whose parser state matches the failing one. Before both, a name where a keyword belongs
is read as a typo of the nearest keyword (`inptu` -> `input`, `vry` -> `very`), and a
character the lexer stops at, or a name it took, is checked for the invisible and
compatibility characters that names.py refuses.
"""

from __future__ import annotations

from functools import lru_cache

from ..errors import Diagnostic, DslSyntaxError
from ..span import Span
from .names import char_problem, closest_keyword, difference, fold, name_problem
from .vocabulary import HEDGES as HEDGE_WORDS
from .vocabulary import ITEM_KEYWORDS

DECLARATIONS = ("INCLUDE", "MACHINE", "ROLE", "OPERATORS", "TERMS", "INPUT", "OUTPUT", "FACT",
                "EVENT", "COUNTER", "BLOCK")
HEDGES = tuple(h.upper() for h in HEDGE_WORDS)  # the grammar's token names

# What may follow `from [s0, s1]` on an input or output, where a name is the unit.
SCALE_FOLLOWERS = ("sensor", "drives", "uses", "default", "defuzzifier")

# A binding keyword out of its place: where it goes, and the declaration's order.
BINDINGS = {
    "SENSOR": ("it binds an input, after its universe and scale and before 'uses'",
               'input NAME "..." in [lo, hi] from [s0, s1] UNIT sensor SIGNAL uses SET'),
    "DRIVES": ("it binds an output, after its universe and scale and before 'default'",
               'output NAME "..." in [lo, hi] from [s0, s1] UNIT drives CHANNEL default 0 uses SET'),
}

WORDS = {
    "NAME": "a name", "NUMBER": "a number", "STRING": 'a quoted string ("...")',
    "CMP": "a comparison (>=, >, <=, <, ==)", "$END": "end of file",
    "MACHINE_NAME": "a machine name such as lab",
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
        parts.append("a declaration (include, machine, role, operators, terms, input, output, "
                     "fact, event, counter, block)")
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
    """(label, whether its example failed on the same kind of token) of the example failing
    in the same parser state, preferring one that also fails on the same kind of token.
    Like lark's `match_examples`, but keyed on the LALR state alone: that compares whole
    stacks, so it would miss the same mistake made one parenthesis deeper."""
    if exc.state is None or start != "start":  # the examples are whole ruleset files
        return None, False
    token = getattr(getattr(exc, "token", None), "type", "")
    same_state = [(t, label) for pos, t, label in example_states(start)
                  if pos == exc.state.position]
    for t, label in same_state:
        if t == token:
            return label, True
    return (same_state[0][1], False) if same_state else (None, False)


@lru_cache(maxsize=1)
def _lexer():
    """The grammar's terminals as one context-free lexer, built once (`Lark.lex` builds
    one per call). The keyword/NAME split does not depend on the parser state."""
    from .parser import lark_parser

    return lark_parser()._build_lexer()


def tokens_before(text: str, pos: int) -> list:
    """The tokens of `text` that start before offset `pos` (comments left out)."""
    from lark.lexer import LexerThread

    out = []
    try:
        for tok in LexerThread.from_text(_lexer(), text).lex(None):
            if tok.start_pos >= pos:
                break
            out.append(tok)
    except Exception:  # noqa: BLE001, S110 - a lexer error past what parsed: keep the rest
        pass
    return out


def misspelt(what: str, tok, keyword: str, filename: str, code: str,
             hint: str | None = None) -> Diagnostic:
    """`unknown keyword 'inptu': did you mean 'input'?`, at the word; the hint says why a
    word that looks right is wrong (case, a look-alike letter)."""
    word = str(tok)
    if word.casefold() == keyword:
        hint = "keywords are lower case"
    elif fold(word) == keyword:
        hint = difference(word, keyword) or hint
    return Diagnostic("error", f"unknown {what} '{word}': did you mean '{keyword}'?",
                      _span_of(filename, tok), hint, code)


def _ordered(keywords) -> list[str]:
    """Item keywords in the grammar's order first, then the rest alphabetically."""
    keywords = set(keywords)
    return [k for k in ITEM_KEYWORDS if k in keywords] + sorted(keywords - set(ITEM_KEYWORDS))


def _span_of(filename: str, tok) -> Span:
    return Span(filename, tok.line, tok.column, tok.end_line, tok.end_column)


def typo_diagnostic(tok, accepts: set[str], terminals: dict[str, str], text: str,
                    filename: str) -> Diagnostic | None:
    """A diagnostic for a misspelt keyword or hedge near the unexpected token `tok`."""
    before = tokens_before(text, tok.start_pos) if tok.type != "$END" else \
        tokens_before(text, len(text))
    if tok.type == "NAME" and len(before) >= 2 and before[-1].type == "NAME" and \
            before[-2].type in ("IS",) + HEDGES and _in_premise(before):
        # `x is vry L`: the hedge was taken for the term, and the term is what fails.
        hedge = closest_keyword(str(before[-1]), [h.lower() for h in HEDGES])
        if hedge is not None:
            return misspelt("hedge", before[-1], hedge, filename, "unknown-hedge",
                            "the hedges are not, very, somewhat, extremely and seldom")
    # `from [0, 1]` takes a unit name and `uniform` any number of labels, so a misspelt
    # keyword at the start of the next line is swallowed and the parse fails a little later.
    for i in range(len(before) - 1, max(len(before) - 5, 0), -1):
        cand, prev = before[i], before[i - 1]
        if cand.type == "NAME" and prev.type in ("RSQB", "NAME") and prev.end_line < cand.line:
            keyword = closest_keyword(str(cand), ITEM_KEYWORDS)
            if keyword is not None:
                return misspelt("keyword", cand, keyword, filename, "unknown-keyword")
    if tok.type in ("NAME", "NUMBER") and len(before) >= 2 and before[-1].type == "NAME" and \
            before[-2].type == "RSQB" and before[-1].line == tok.line:
        # `from [0, 1] sensr arm.p_head`: the misspelt keyword was taken for the scale's unit
        keyword = closest_keyword(str(before[-1]), SCALE_FOLLOWERS)
        if keyword is not None:
            return misspelt("keyword", before[-1], keyword, filename, "unknown-keyword",
                            f"as written, '{before[-1]}' is the unit of the scale before it")
    if tok.type == "NAME":
        offered = _ordered(terminals[t] for t in accepts if is_keyword(t, terminals))
        if set(DECLARATIONS) <= accepts:  # an item starts here: `rule`, `defuzzifier` too
            offered += [k for k in ITEM_KEYWORDS + ("defuzzifier",) if k not in offered]
        keyword = closest_keyword(str(tok), offered)  # on a tie, one the parser accepts
        if keyword is not None:
            return misspelt("keyword", tok, keyword, filename, "unknown-keyword")
    return None


def _in_premise(before) -> bool:
    """Whether the tokens end inside a premise (`if ...`, `reset when ...`)."""
    for tok in reversed(before):
        if tok.type in ("IF", "WHEN"):
            return True
        if tok.type in ("THEN", "RULE", "COUNTER", "LBRACE", "RBRACE"):
            return False
    return False


def unexpected_character(text: str, pos: int, line: int, col: int,
                         filename: str) -> DslSyntaxError:
    char = text[pos]
    span = Span(filename, line, col, line, col + 1)
    problem = char_problem(char)
    if problem is not None:
        code, message, hint = problem
        return DslSyntaxError(Diagnostic("error", message, span, hint, code), text)
    hint = "a string ends at a '\"' on the same line" if char == '"' else (
        "names are letters, digits and '_'; comments start with '#'")
    message = f"unexpected character {char!r}"
    return DslSyntaxError(Diagnostic("error", message, span, hint, "syntax"), text)


def syntax_error(exc, text: str, filename: str, start: str = "start") -> DslSyntaxError:
    from lark.exceptions import UnexpectedCharacters, UnexpectedToken

    terminals = terminal_texts()
    tok = exc.token if isinstance(exc, UnexpectedToken) else None
    if tok is not None and tok.type == "MACHINE_NAME":
        # Only the context-free fallback lexer reads `3r` or `１` as a machine name outside
        # `machine NAME`: no terminal that fits there starts at its first character.
        return unexpected_character(text, tok.start_pos, tok.line, tok.column, filename)
    if isinstance(exc, UnexpectedCharacters):
        return unexpected_character(text, exc.pos_in_stream, exc.line, exc.column, filename)

    at_end = tok is None or tok.type == "$END"
    if at_end:
        span, found = end_span(text, filename), "end of file"
    else:
        span = Span(filename, tok.line, tok.column, tok.end_line, tok.end_column)
        found = ("keyword " if is_keyword(tok.type, terminals) else "") + repr(str(tok))
        if tok.type == "NAME":
            found = f"name {str(tok)!r}"
    accepts = getattr(exc, "accepts", None) or getattr(exc, "expected", set())
    if tok is not None and tok.type == "NAME":
        problem = name_problem(str(tok))
        if problem is not None:  # `ｉｎｐｕｔ x`: a fullwidth keyword is a name, and a bad one
            i, code, message, hint = problem
            col = tok.column + i
            return DslSyntaxError(Diagnostic("error", message, Span(filename, tok.line, col,
                                                                   tok.line, col + 1), hint, code),
                                  text)
    if tok is not None:
        typo = typo_diagnostic(tok, set(accepts), terminals, text, filename)
        if typo is not None:
            return DslSyntaxError(typo, text)
    if tok is not None and tok.type in BINDINGS and tok.type not in accepts:
        where, order = BINDINGS[tok.type]
        return DslSyntaxError(Diagnostic("error", f"unexpected keyword '{tok}': {where}", span,
                                         order, "misplaced-binding"), text)
    message = f"unexpected {found}; expected {expected_words(accepts, terminals)}"
    code, hint = "syntax", None
    label, same_token = classify(exc, start)
    if label is not None and not same_token and tok is not None and tok.type == "NAME" and \
            set(DECLARATIONS) <= set(accepts):
        label = None  # a name where an item starts is no misplaced rule
    if label is not None:
        code, specific, hint = label
        message = f"{specific} (found {found})"
    elif set(accepts) == {"DOT"}:
        hint = "a signal or channel is written part.name, e.g. arm.p_head or tip.dz"
    elif tok is not None and is_keyword(tok.type, terminals) and "NAME" in accepts:
        hint = f"'{str(tok)}' is a keyword and cannot be used as a name"
        code = "keyword-as-name"
    return DslSyntaxError(Diagnostic("error", message, span, hint, code), text)
