"""Comments for the formatter: where each one sits, and what it is attached to.

The lexer reports every COMMENT token (see `parser.parse_with_comments`); this module
places each one on the parse tree, whose nodes start where the AST spans start:

- a comment alone on its line *leads* the next declaration, rule, setting or term of
  the list it is in, or *dangles* at the end of that list (before `}`, or at the end of
  the file) when nothing follows;
- a comment after code on its line *trails* the item that ends on that line, or the
  opening line of a block (`block b {  # ...`);
- a comment inside a single item that the formatter prints on one line (a rule split
  over several lines, say) leads that item.

Blank lines survive where they carry meaning: a comment paragraph followed by a blank line
is *detached* (a heading, a note about the file) and keeps one blank line on each side;
blank lines between paragraphs of one comment run are kept (one each). Trailing
whitespace of a comment is dropped; its text is otherwise kept verbatim.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from functools import cached_property

HEADER = "header"
OPERATORS = "operators"
END = "end of file"

# Declarations whose last child may be a `{ term... }` body.
_TERM_HOLDERS = {"uniform_termset", "listed_termset", "input", "output"}


@dataclass(frozen=True)
class Comment:
    text: str          # from '#', trailing whitespace removed
    line: int
    pos: int           # character offset of the '#'
    own_line: bool     # nothing but blanks before it on its line
    gap_before: bool   # a blank line right above it


@dataclass
class Place:
    """An item comments can attach to; `body` is where its list of children begins."""

    key: object
    start: int
    end: int
    line: int
    end_line: int
    body: int | None = None
    body_line: int = 0
    children: list[Place] = field(default_factory=list)
    kind: str = ""

    @cached_property
    def starts(self) -> list[int]:
        return [ch.start for ch in self.children]


@dataclass
class Notes:
    """Comments by the key of the item they belong to: (line, col) of its AST span,
    HEADER, OPERATORS (all `operators` groups, merged as the formatter merges them), END."""

    leading: dict = field(default_factory=dict)    # key -> [Comment]
    detached: set = field(default_factory=set)     # keys whose leading run ends in a blank line
    trailing: dict = field(default_factory=dict)   # key -> Comment
    head: dict = field(default_factory=dict)       # key -> Comment on the `{` line
    dangling: dict = field(default_factory=dict)   # key -> [Comment] before `}` / end of file

    def __bool__(self) -> bool:
        return bool(self.leading or self.trailing or self.head or self.dangling)

    def inside(self, key, children) -> bool:
        """Whether the body of `key` holds any comment (then it cannot print inline)."""
        if key in self.head or key in self.dangling:
            return True
        return any(self.leading.get(k) or k in self.trailing for k in children)


def collect(tokens, text: str) -> list[Comment]:
    lines = text.split("\n")
    out = []
    for tok in tokens:
        before = text[text.rfind("\n", 0, tok.start_pos) + 1 : tok.start_pos]
        above = lines[tok.line - 2] if tok.line > 1 else "x"
        out.append(Comment(str(tok).rstrip(), tok.line, tok.start_pos, not before.strip(),
                           not above.strip()))
    return out


# --- the tree as places ---------------------------------------------------------------


def _is_tree(node) -> bool:
    return hasattr(node, "data")


def _place(node, key=None, children=(), body=None) -> Place:
    m = node.meta
    return Place(key if key is not None else (m.line, m.column), m.start_pos, m.end_pos,
                 m.line, m.end_line, body, 0, list(children), node.data)


def _token_end(node) -> tuple[int, int]:
    if _is_tree(node):
        return node.meta.end_pos, node.meta.end_line
    return node.end_pos, node.end_line


def item_place(node, index: int) -> Place:
    kind = node.data
    if kind in ("header", "properties_header"):
        return _place(node, HEADER)
    if kind == "operators":
        p = _place(node, (OPERATORS, index), [_place(s) for s in node.children if _is_tree(s)])
        p.body, p.body_line = _token_end(node.children[0])
        return p
    if kind == "block":
        name = node.children[1]
        p = _place(node, None, [_place(r) for r in node.children[2:] if _is_tree(r)])
        p.body, p.body_line = _token_end(name)
        return p
    last = node.children[-1]
    if kind in _TERM_HOLDERS and _is_tree(last) and last.data == "term_body":
        p = _place(node, None, [_place(t) for t in last.children if _is_tree(t)])
        p.body, p.body_line = last.meta.start_pos, last.meta.line
        return p
    return _place(node)


def root_place(tree) -> Place:
    items = [item_place(n, i) for i, n in enumerate(tree.children) if _is_tree(n)]
    return Place(END, 0, 1 << 62, 0, 1 << 62, 0, 0, items)


# --- attaching ---------------------------------------------------------------------------


def attach(tree, tokens, text: str) -> Notes:
    notes = Notes()
    root = root_place(tree)
    comments = collect(tokens, text)
    for c in comments:
        _attach(root, c, notes)
    _mark_detached(root, notes, text)
    _merge_operator_groups(root, notes)
    _fold_empty_bodies(root, notes)
    return notes


def _attach(box: Place, c: Comment, notes: Notes) -> None:
    # Children do not overlap and are in source order: the one starting last before the
    # comment either holds it or is the item just before it (bisect: files may be large).
    i = bisect.bisect_left(box.starts, c.pos)
    before = box.children[i - 1] if i else None
    if before is not None and c.pos < before.end:
        if before.body is not None and c.pos > before.body:
            _attach(before, c, notes)
        else:  # inside an item printed as one piece: before it
            notes.leading.setdefault(before.key, []).append(_attached(c))
        return
    if not c.own_line:
        if before is not None and before.end_line == c.line and before.key not in notes.trailing:
            notes.trailing[before.key] = c
            return
        if box.key != END and c.line == box.body_line and box.key not in notes.head:
            notes.head[box.key] = c
            return
    if i < len(box.children):
        notes.leading.setdefault(box.children[i].key, []).append(c)
    else:
        notes.dangling.setdefault(box.key, []).append(c)


def _attached(c: Comment) -> Comment:
    return Comment(c.text, c.line, c.pos, True, False)


def _walk(box: Place):
    for child in box.children:
        yield child
        yield from _walk(child)


def _mark_detached(root: Place, notes: Notes, text: str) -> None:
    lines = text.split("\n")
    for place in _walk(root):
        run = notes.leading.get(place.key)
        if run and run[-1].pos < place.start and any(
                not lines[i].strip() for i in range(run[-1].line, place.line - 1)):
            notes.detached.add(place.key)


def _merge_operator_groups(root: Place, notes: Notes) -> None:
    """All `operators { }` groups print as one: the first group's comments lead and
    open it; a later group's own comments go before its first setting."""
    groups = [p for p in root.children if isinstance(p.key, tuple) and p.key[0] == OPERATORS]
    pending: list[Comment] = []
    for i, group in enumerate(groups):
        lead = notes.leading.pop(group.key, [])
        head = notes.head.pop(group.key, None)
        was_detached = group.key in notes.detached
        notes.detached.discard(group.key)
        if i == 0:
            if lead:
                notes.leading[OPERATORS] = lead
            if was_detached:
                notes.detached.add(OPERATORS)
            if head:
                notes.head[OPERATORS] = head
        else:
            pending += lead + ([head] if head else [])
        if pending and group.children:
            first = group.children[0].key
            notes.leading[first] = [_attached(c) for c in pending] + notes.leading.get(first, [])
            pending = []
        pending += notes.dangling.pop(group.key, [])
        trail = notes.trailing.pop(group.key, None)
        if trail and i + 1 < len(groups):
            pending.append(_attached(trail))
        elif trail:
            notes.trailing[OPERATORS] = trail
    if pending:
        notes.dangling[OPERATORS] = pending


def _fold_empty_bodies(root: Place, notes: Notes) -> None:
    """An empty term list prints without its braces: its comments go before the item."""
    for place in _walk(root):
        if place.kind in _TERM_HOLDERS and place.body is not None and not place.children:
            inner = [notes.head.pop(place.key)] if place.key in notes.head else []
            inner += notes.dangling.pop(place.key, [])
            if inner:
                notes.leading.setdefault(place.key, []).extend(_attached(c) for c in inner)
