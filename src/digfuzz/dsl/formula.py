"""`function("...")` and `membership("...")` terms: the formula language, parsed by its
own lark grammar (formula.lark) into typed nodes; never `eval`. The kernel compiles the
nodes to jax ops (compiler/formula_ops.py), the reference interpreter and the checker
evaluate them in plain Python (dsl/formula_values.py). A function term is a Sugeno value
and reads inputs by name; a membership term is a membership function of `x`, its
variable's own value, clamped to [0, 1].
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

# name -> number of arguments. fuzzylite's names, so its Function terms read unchanged
# (`fabs` is `abs`; the comparisons give 1 or 0).
FUNCTIONS: dict[str, int] = {
    "sin": 1, "cos": 1, "tan": 1, "asin": 1, "acos": 1, "atan": 1, "sinh": 1, "cosh": 1,
    "tanh": 1, "exp": 1, "log": 1, "log10": 1, "sqrt": 1, "abs": 1, "fabs": 1, "floor": 1,
    "ceil": 1, "round": 1, "atan2": 2, "pow": 2, "min": 2, "max": 2, "fmod": 2,
    "eq": 2, "neq": 2, "lt": 2, "le": 2, "gt": 2, "ge": 2,
}
BINARY_OPS = ("add", "sub", "mul", "div", "pow")
FORMULA_SHAPES = ("function", "membership")  # the shapes written with a formula string
MEMBERSHIP_VARIABLE = "x"  # the one name a membership formula reads: its variable's value
# Longer formulas are refused: the tree is walked recursively, one level per operation at
# worst (1+1+1+...), far below Python's recursion limit at this length.
MAX_FORMULA_CHARS = 400


class Node(NamedTuple):
    """One operation: op is "num" (value: the number), "var" (value: the input's name),
    "neg", one of BINARY_OPS, or "call" (value: the function's name); offset is where
    it starts in the formula text (0-based)."""

    op: str
    args: tuple[Node, ...]
    value: float | str | None
    offset: int


class FormulaError(ValueError):
    """A formula that does not parse or names what it may not; offset into its text."""

    def __init__(self, message: str, offset: int, hint: str | None = None):
        super().__init__(message)
        self.message, self.offset, self.hint = message, offset, hint


@lru_cache(maxsize=1)
def _parser():
    from lark import Lark

    return Lark.open("formula.lark", rel_to=__file__, parser="lalr", propagate_positions=True,
                     maybe_placeholders=False)


def _node(tree) -> Node:
    from lark import Token

    if isinstance(tree, Token):  # not reached: every token sits under a rule
        raise FormulaError(f"unexpected {tree}", tree.start_pos)
    offset = tree.meta.start_pos if not tree.meta.empty else 0
    kids = tree.children
    if tree.data == "num":
        return Node("num", (), float(kids[0]), offset)
    if tree.data == "var":
        return Node("var", (), str(kids[0]), offset)
    if tree.data == "call":
        name, args = kids[0], tuple(_node(k) for k in kids[1:] if k is not None)
        return Node("call", args, str(name), offset)
    return Node(str(tree.data), tuple(_node(k) for k in kids), None, offset)


def parse_formula(text: str) -> Node:
    """The formula's tree, or a FormulaError at the offending character."""
    from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedToken

    if not text.strip():
        raise FormulaError("empty formula", 0, 'write an expression, e.g. "2 * x + 1"')
    if len(text) > MAX_FORMULA_CHARS:
        raise FormulaError(f"formula of {len(text)} characters, over the limit of "
                           f"{MAX_FORMULA_CHARS}", MAX_FORMULA_CHARS)
    try:
        tree = _parser().parse(text)
    except UnexpectedToken as e:
        at = len(text) if e.token.type == "$END" else e.token.start_pos
        what = "end of the formula" if e.token.type == "$END" else f"'{e.token}'"
        raise FormulaError(f"unexpected {what}", at) from None
    except UnexpectedCharacters as e:
        raise FormulaError(f"unexpected character '{text[e.pos_in_stream]}'",
                           e.pos_in_stream) from None
    except UnexpectedEOF:
        raise FormulaError("unexpected end of the formula", len(text)) from None
    if tree.__class__.__name__ == "Token":  # a lone number or name: ?start inlined it
        return _lone(tree)
    return _node(tree)


def _lone(tok) -> Node:
    if tok.type == "NUMBER":
        return Node("num", (), float(tok), tok.start_pos)
    return Node("var", (), str(tok), tok.start_pos)


def walk(node: Node):
    yield node
    for a in node.args:
        yield from walk(a)


class OutputReads(NamedTuple):
    """Which outputs a function term's formula may read: those declared before its own
    output `owner` (their value in this tick); every other output is refused by name."""

    owner: str | None = None  # None: a term not on an output (a term set's)
    earlier: frozenset[str] = frozenset()


NO_OUTPUTS = OutputReads()


def problems(node: Node, names: set[str], outputs: frozenset[str] = frozenset(),
             membership: bool = False, reads: OutputReads = NO_OUTPUTS) -> list[FormulaError]:
    """Unknown names and functions, wrong argument counts, in the order written. A
    membership formula (membership=True) reads MEMBERSHIP_VARIABLE alone; a function
    formula reads inputs and the outputs in `reads.earlier`."""
    out = []
    for n in walk(node):
        if membership and n.op == "var" and n.value != MEMBERSHIP_VARIABLE:
            out.append(FormulaError(f"a membership formula reads only {MEMBERSHIP_VARIABLE} "
                                    f"(its variable's own value), not '{n.value}'", n.offset,
                                    f"write the membership degree as a formula of "
                                    f"{MEMBERSHIP_VARIABLE}"))
        elif n.op == "var" and (membership or n.value in reads.earlier):
            continue
        elif n.op == "var" and n.value in outputs:
            out.append(_late_output(str(n.value), n.offset, reads))
        elif n.op == "var" and n.value not in names:
            known = ", ".join(sorted(names)) or "none"
            out.append(FormulaError(f"unknown input '{n.value}' in the formula", n.offset,
                                    f"a formula reads the inputs by name ({known})"))
        elif n.op == "call" and n.value not in FUNCTIONS:
            out.append(FormulaError(f"unknown function '{n.value}'", n.offset,
                                    f"one of {', '.join(sorted(FUNCTIONS))}"))
        elif n.op == "call" and len(n.args) != FUNCTIONS[str(n.value)]:
            k = FUNCTIONS[str(n.value)]
            out.append(FormulaError(f"{n.value} takes {k} argument{'s' * (k != 1)}, got "
                                    f"{len(n.args)}", n.offset))
    return out


def _late_output(name: str, offset: int, reads: OutputReads) -> FormulaError:
    hint = "a formula reads inputs and the outputs declared before its own"
    if reads.owner is None:
        return FormulaError(f"the formula reads the output '{name}' outside an output",
                            offset, "a term set's formula reads inputs only")
    if name == reads.owner:
        return FormulaError(f"the formula of output '{name}' reads '{name}' itself", offset,
                            hint)
    return FormulaError(f"the formula of output '{reads.owner}' reads the output '{name}', "
                        f"declared after '{reads.owner}'", offset,
                        f"{hint}: declare '{name}' before '{reads.owner}'")
