"""Checks of a block's activation method (semantics.md §4.1): known method, the numbers it
takes, and no facts, events or counted rules under a method other than general (their
degrees are the runtime's, read every tick whatever the block triggers)."""

from __future__ import annotations

import math

from ..errors import DiagnosticSink
from . import ast
from .names import did_you_mean
from .vocabulary import ABOVE_ACTIVATIONS, ACTIVATIONS, COUNTED_ACTIVATIONS

GENERAL = ACTIVATIONS[0]


def check_activation(block: ast.Block, ruleset: ast.RuleSet, sink: DiagnosticSink) -> None:
    a = block.activation
    if a is None:
        return
    if a.method not in ACTIVATIONS:
        sink.error("unknown-activation", f"unknown activation method '{a.method}' of block "
                   f"'{block.name}'", a.span, did_you_mean(a.method, ACTIVATIONS)
                   or f"the methods are {', '.join(ACTIVATIONS)}")
        return
    _check_numbers(a, block.name, sink)
    if a.method != GENERAL:
        _check_runtime_targets(block, ruleset, sink)


def _bad(sink: DiagnosticSink, a: ast.Activation, message: str, hint: str | None = None) -> None:
    sink.error("bad-activation", message, a.span, hint)


def _check_numbers(a: ast.Activation, block: str, sink: DiagnosticSink) -> None:
    where = f"activation {a.method} of block '{block}'"
    if a.count is not None:
        if a.method not in COUNTED_ACTIVATIONS:
            _bad(sink, a, f"{where} takes no number of rules",
                 f"only {', '.join(COUNTED_ACTIVATIONS)} take one")
        elif not isinstance(a.count, int) or a.count < 1:
            _bad(sink, a, f"{where}: the number of rules {a.count} is not a whole number >= 1")
    if a.above is not None:
        if a.method not in ABOVE_ACTIVATIONS:
            _bad(sink, a, f"{where} takes no 'above'", "only first and last take one")
        elif not (math.isfinite(a.above) and 0 <= a.above <= 1):
            _bad(sink, a, f"{where}: above {a.above} is outside [0, 1]")
    if a.comparison is not None:
        if a.method != "threshold":
            _bad(sink, a, f"{where} takes no comparison", "only threshold compares, e.g. "
                 "'activation threshold >= 0.3'")
        elif a.value is None or not math.isfinite(a.value):
            _bad(sink, a, f"{where}: the value {a.value} is not a finite number")


def _check_runtime_targets(block: ast.Block, ruleset: ast.RuleSet, sink: DiagnosticSink) -> None:
    outputs = {o.name for o in ruleset.outputs}
    method = block.activation.method
    for rule in block.rules:
        for c in rule.conclusions:
            if c.target not in outputs:
                sink.error("activation-runtime", f"rule {rule.label} of block '{block.name}' "
                           f"concludes '{c.target}', a fact or event, under activation {method}",
                           c.span, "facts and events are concluded in blocks with the general "
                           "activation: move the rule to one")
    by_ref = {}
    for rule in block.rules:
        for key in (rule.number, rule.name):
            if key is not None:
                by_ref[key] = rule
    for counter in ruleset.counters:
        if counter.rule in by_ref:
            sink.error("activation-runtime", f"counter '{counter.name}' counts rule "
                       f"{counter.rule} of block '{block.name}', whose activation is {method}",
                       counter.span, "a counted rule belongs in a block with the general "
                       "activation")
