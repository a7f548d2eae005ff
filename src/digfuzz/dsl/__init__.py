"""digfuzz.dsl: the rule language front end (text -> checked AST).

    parse(text, filename)          syntax only -> RuleSet
    check(ruleset, machine=None)   every problem -> list[Diagnostic] (the machine contract too)
    check_contract(ruleset, profile)  the bindings and roles against one machine profile
    parse_checked(text, filename)  parse + check; raises SemanticError on any error
    load(path, machine=None)       read a .fz file, resolve includes, check; raises DslError
    format_ruleset(ruleset)        canonical text
    format_source(text, filename)  canonical text of a file, its comments kept
    expand(ruleset)                term sets materialised on every variable
    parse_tree(text, filename)     the lark parse tree (for `digfuzz explain`)

lark is imported on first use, never at import time.
"""

from __future__ import annotations

from .expand import expand as expand


def parse(text: str, filename: str = "<string>"):
    from .parser import parse as _parse

    return _parse(text, filename)


def parse_tree(text: str, filename: str = "<string>"):
    from .parser import parse_tree as _parse_tree

    return _parse_tree(text, filename)


def check(ruleset, machine=None):
    """Every diagnostic of `ruleset`; the contract with `machine` (a profile name such as
    "lab", or a contract.MachineProfile), else with the machine of its `machine` line."""
    from .check_pass import check as _check

    return _check(ruleset, machine)


def check_contract(ruleset, profile):
    """The diagnostics of `ruleset`'s machine line, bindings and roles against `profile`
    (a contract.MachineProfile or a shipped profile's name)."""
    from .check_contract import check_contract as _check_contract

    return _check_contract(ruleset, profile)


def parse_checked(text: str, filename: str = "<string>", machine=None):
    from .check_pass import raise_on_errors

    ruleset = parse(text, filename)
    raise_on_errors(check(ruleset, machine), {filename: text})
    return ruleset


def load(path, *, include_root=None, machine=None):
    """A checked RuleSet from a .fz file (loader.load): includes inside the file's folder
    or `include_root`; the contract with `machine`, or with the file's own machine line."""
    from .loader import load as _load

    return _load(path, include_root=include_root, machine=machine)


def format_ruleset(ruleset) -> str:
    from .format import format_ruleset as _format

    return _format(ruleset)


def format_source(text: str, filename: str = "<string>") -> str:
    from .format import format_source as _format_source

    return _format_source(text, filename)
