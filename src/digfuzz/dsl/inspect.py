"""Text views of the front end's stages, for `digfuzz explain --stage tree|ast`."""

from __future__ import annotations

import pprint

from . import ast


def tree_text(text: str, filename: str = "<string>") -> str:
    """The lark parse tree, indented (the depth limit keeps `pretty()` from recursing far)."""
    from .parser import parse_tree

    return parse_tree(text, filename).pretty()


def ast_text(ruleset: ast.RuleSet) -> str:
    """The AST as constructor calls, spans left out (they never take part in equality)."""
    return pprint.pformat(ruleset, width=100, sort_dicts=False) + "\n"
