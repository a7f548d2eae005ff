"""The rule text of FLL (`if x is very A and (y is B or z is not C) then w is D with 0.5`)
and FCL (`IF x IS A AND y IS NOT B THEN w IS D WITH 0.5`), read into digfuzz premises by one
small recursive-descent parser: `and` binds tighter than `or`, as in digfuzz and fuzzylite."""

from __future__ import annotations

import re
from dataclasses import dataclass

from ..dsl import ast
from ..dsl.limits import MAX_DEPTH
from ..span import Span
from .common import check_name, fail, number, span_at

_TOKEN = re.compile(r"\(|\)|[^\s()]+")


@dataclass(frozen=True)
class Words:
    """How one format spells the words of a rule (compared case-folded where `fold`)."""

    if_: str = "if"
    then: str = "then"
    is_: str = "is"
    and_: str = "and"
    or_: str = "or"
    with_: str = "with"
    hedges: dict[str, str] | None = None  # the format's hedge -> digfuzz hedge ("any": any)
    fold: bool = False  # keywords are case-insensitive (FCL)
    conclusion_hedges: bool = False  # `then y is very z` (FLL)
    fmt: str = "FLL"


@dataclass(frozen=True)
class Token:
    text: str
    span: Span


class RuleReader:
    def __init__(self, text: str, file: str, line: int, col: int, words: Words, source: str,
                 renames: dict[str, str]):
        self.words, self.source, self.file, self.renames = words, source, file, renames
        self.tokens = [Token(m.group(), span_at(file, line, col + m.start(), len(m.group())))
                       for m in _TOKEN.finditer(text)]
        self.pos = 0
        self.end = span_at(file, line, col + len(text))

    def _key(self, text: str) -> str:
        return text.lower() if self.words.fold else text

    def peek(self) -> Token | None:
        return self.tokens[self.pos] if self.pos < len(self.tokens) else None

    def take(self) -> Token:
        tok = self.peek()
        if tok is None:
            raise fail(f"{self.words.fmt.lower()}-syntax", "the rule ends too soon", self.end,
                       source=self.source)
        self.pos += 1
        return tok

    def expect(self, word: str) -> Token:
        tok = self.take()
        if self._key(tok.text) != word:
            raise fail(f"{self.words.fmt.lower()}-syntax", f"expected '{word}' in the rule, found "
                       f"'{tok.text}'", tok.span, source=self.source)
        return tok

    def at(self, word: str) -> bool:
        tok = self.peek()
        return tok is not None and self._key(tok.text) == word

    def rule(self) -> tuple[ast.Expr, list[tuple[Token, Token, tuple[str, ...]]], float | None]:
        w = self.words
        self.expect(w.if_)
        premise = self.disjunction(0)
        self.expect(w.then)
        conclusions = [self.conclusion()]
        while self.at(w.and_):
            self.take()
            conclusions.append(self.conclusion())
        weight = None
        if self.at(w.with_):
            self.take()
            value = self.take()
            weight = number(value.text, "the rule's weight", value.span, self.source)
        extra = self.peek()
        if extra is not None:
            raise fail(f"{w.fmt.lower()}-syntax", f"unexpected '{extra.text}' after the rule",
                       extra.span, source=self.source)
        return premise, conclusions, weight

    def disjunction(self, depth: int) -> ast.Expr:
        first = self.peek()
        parts = [self.conjunction(depth)]
        while self.at(self.words.or_):
            self.take()
            parts.append(self.conjunction(depth))
        return parts[0] if len(parts) == 1 else ast.Or(tuple(parts), first.span)

    def conjunction(self, depth: int) -> ast.Expr:
        first = self.peek()
        parts = [self.atom(depth)]
        while self.at(self.words.and_):
            self.take()
            parts.append(self.atom(depth))
        return parts[0] if len(parts) == 1 else ast.And(tuple(parts), first.span)

    def atom(self, depth: int) -> ast.Expr:
        tok = self.peek()
        if tok is not None and tok.text == "(":
            if depth >= MAX_DEPTH:
                raise fail("limit-depth", f"expression nested more than {MAX_DEPTH} levels deep",
                           tok.span, source=self.source)
            self.take()
            inner = self.disjunction(depth + 1)
            self.expect(")")
            return inner
        var = self.take()
        name = check_name(var.text, "variable", var.span, self.source, self.renames)
        self.expect(self.words.is_)
        hedges, term = self.hedged()
        return ast.Is(name, term.text if term is not None else None, tuple(hedges), var.span)

    def name(self, tok: Token, what: str) -> str:
        return check_name(tok.text, what, tok.span, self.source, self.renames)

    def hedged(self) -> tuple[list[str], Token | None]:
        table = self.words.hedges or {}
        hedges: list[str] = []
        while True:
            tok = self.take()
            mapped = table.get(self._key(tok.text))
            if mapped == "any":
                return hedges, None
            if mapped is None:
                return hedges, Token(self.name(tok, "term"), tok.span)
            if mapped.startswith("!"):
                raise fail("unsupported-hedge", f"the hedge '{tok.text}' has no digfuzz "
                           f"counterpart ({mapped[1:]})", tok.span, source=self.source)
            hedges.append(mapped)

    def conclusion(self) -> tuple[Token, Token, tuple[str, ...]]:
        """(variable, term, hedges as written); a format without conclusion hedges refuses them."""
        tok = self.take()
        var = Token(self.name(tok, "variable"), tok.span)
        self.expect(self.words.is_)
        hedges, term = self.hedged()
        if term is None:
            raise fail("unsupported-hedge", f"'{var.text} is any' as a conclusion: a conclusion "
                       "names a term", var.span, "unsupported: 'any' in a conclusion",
                       source=self.source)
        if hedges and not self.words.conclusion_hedges:
            raise fail("unsupported-hedge", f"a hedge on a conclusion ('{var.text} is "
                       f"{' '.join(hedges)} {term.text}'): {self.words.fmt} has none", var.span,
                       "unsupported: hedge on a conclusion", source=self.source)
        return var, term, tuple(hedges)
