"""Caps that keep hostile or runaway input from costing more than a clear error.

Each cap gives a positioned DslSyntaxError before any work that could grow without
bound: the size is checked before lexing, the nesting depth on the parse tree
(iteratively) before the recursive transformer runs, the rule count after it.
"""

from __future__ import annotations

from ..errors import Diagnostic, DslSyntaxError
from ..span import Span

MAX_FILE_BYTES = 1 << 20  # 1 MiB of UTF-8 text
MAX_TOTAL_BYTES = 8 << 20  # a file and all it includes, read by one load()
MAX_INCLUDED_FILES = 256  # distinct files included by one load()
MAX_INCLUDE_DEPTH = 32  # a library including a library including ...
MAX_INCLUDE_PATH = 4096  # characters of one include path (PATH_MAX on Linux)
MAX_DEPTH = 64  # nesting of parentheses / not / and / or in one expression
MAX_RULES = 10_000
MAX_NAME_LENGTH = 128  # characters, of the NFC text

# Tree nodes that are one level of expression nesting.
_NESTING = frozenset({"paren", "negation", "and_expr", "or_expr"})


def limit_error(span: Span, message: str, code: str) -> DslSyntaxError:
    return DslSyntaxError(Diagnostic("error", message, span, None, code))


def check_size(text: str, filename: str) -> None:
    size = len(text.encode("utf-8", "surrogatepass"))
    if size > MAX_FILE_BYTES:
        raise limit_error(Span(filename, 1, 1, 1, 2),
                          f"file is {size} bytes, over the limit of {MAX_FILE_BYTES}", "limit-size")


def check_depth(tree, filename: str) -> None:
    """Walk the lark tree with an explicit stack; raise at the first too-deep expression."""
    stack = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        data = getattr(node, "data", None)
        if data is None:
            continue
        depth += data in _NESTING
        if depth > MAX_DEPTH:
            meta = node.meta
            raise limit_error(Span(filename, meta.line, meta.column, meta.line, meta.column + 1),
                              f"expression nested more than {MAX_DEPTH} levels deep", "limit-depth")
        stack.extend((child, depth) for child in node.children)


def check_rule_count(ruleset) -> None:
    rules = ruleset.rules
    if len(rules) > MAX_RULES:
        raise limit_error(rules[MAX_RULES].span,
                          f"more than {MAX_RULES} rules in one file", "limit-rules")
