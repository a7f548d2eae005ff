"""FLL's `activation:` line of a RuleBlock (fuzzylite's activation methods) to a digfuzz
block's `activation` clause and back (semantics.md §4.1)."""

from __future__ import annotations

from ..dsl import ast
from ..dsl.vocabulary import ACTIVATION_COMPARISONS, ACTIVATION_DEFAULTS, ACTIVATIONS
from ..span import Span
from .common import fail, number, spell

FLL_ACTIVATIONS = {"General": "general", "First": "first", "Last": "last", "Highest": "highest",
                   "Lowest": "lowest", "Proportional": "proportional", "Threshold": "threshold"}
TO_FLL = {v: k for k, v in FLL_ACTIVATIONS.items()}
# how many parameters each method's line may carry (fuzzylite writes all or none)
PARAMETERS = {"general": (0,), "proportional": (0,), "first": (0, 1, 2), "last": (0, 1, 2),
              "highest": (0, 1), "lowest": (0, 1), "threshold": (0, 2)}


def read_activation(text: str, span: Span, source: str) -> ast.Activation | None:
    """The method of `activation: TEXT` (None: General, also written empty or `none`)."""
    words = text.split()
    if not words or words == ["none"]:
        return None
    method = FLL_ACTIVATIONS.get(words[0])
    if method is None:
        raise fail("unsupported", f"activation {words[0]}: digfuzz's activation methods are "
                   f"{', '.join(FLL_ACTIVATIONS)}", span, f"unsupported: activation {words[0]}",
                   source)
    params = words[1:]
    if len(params) not in PARAMETERS[method]:
        raise fail("fll-syntax", f"activation {words[0]} takes "
                   f"{' or '.join(map(str, PARAMETERS[method]))} parameters, not {len(params)}",
                   span, source=source)
    if method == "general":
        return None
    if method == "threshold":
        if not params:
            return ast.Activation(method, span=span)
        if params[0] not in ACTIVATION_COMPARISONS:
            raise fail("fll-syntax", f"activation Threshold: '{params[0]}' is not one of "
                       f"{' '.join(ACTIVATION_COMPARISONS)}", span, source=source)
        return ast.Activation(method, comparison=params[0],
                              value=number(params[1], "the activation threshold", span, source),
                              span=span)
    fields: dict = {}
    if params:
        count = number(params[0], "the activation's number of rules", span, source)
        fields["count"] = int(count) if count.is_integer() else count
    if len(params) > 1:
        fields["above"] = number(params[1], "the activation threshold", span, source)
    return ast.Activation(method, span=span, **fields)


def write_activation(a: ast.Activation | None) -> str:
    """The `activation:` value fuzzylite reads back to the same method (every parameter
    written: its First and Last read both or none)."""
    if a is None or a.method == ACTIVATIONS[0]:
        return "General"
    name = TO_FLL[a.method]
    get = lambda key: ACTIVATION_DEFAULTS[key] if getattr(a, key) is None else getattr(a, key)  # noqa: E731
    if a.method in ("first", "last"):
        return f"{name} {int(get('count'))} {spell(float(get('above')))}"
    if a.method in ("highest", "lowest"):
        return f"{name} {int(get('count'))}"
    if a.method == "threshold":
        return f"{name} {get('comparison')} {spell(float(get('value')))}"
    return name
