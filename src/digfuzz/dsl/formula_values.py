"""A formula's value in plain Python, one point at a time: floats and ``math``, IEEE 754
results where ``math`` raises (1/0 = inf, log(-1) = nan). The reference interpreter
(compiler/reference_formula.py) evaluates function terms with it, and the checker samples
membership formulas with it; the kernel's is compiler/formula_ops.py, written apart."""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import lru_cache

from .formula import MEMBERSHIP_VARIABLE, Node, parse_formula

NAN, INF = math.nan, math.inf


def _div(a: float, b: float) -> float:
    if b != 0.0:
        return a / b
    if a == 0.0 or math.isnan(a):
        return NAN
    return math.copysign(INF, a) * math.copysign(1.0, b)


def _pow(a: float, b: float) -> float:
    try:
        r = a ** b
    except OverflowError:
        return INF if a > 0 or float(b).is_integer() and b % 2 == 0 else -INF
    except ZeroDivisionError:  # 0 ** negative
        return INF
    return NAN if isinstance(r, complex) else float(r)


def _guard(fn):
    """math's domain and range errors as IEEE results: nan or +-inf."""
    def call(*args: float) -> float:
        try:
            return float(fn(*args))
        except OverflowError:
            return INF
        except ValueError:
            return NAN
    return call


def _log(x: float) -> float:
    return -INF if x == 0.0 else NAN if x < 0 else math.log(x)


def _log10(x: float) -> float:
    return -INF if x == 0.0 else NAN if x < 0 else math.log10(x)


def _round(x: float) -> float:
    return math.copysign(math.floor(abs(x) + 0.5), x) if math.isfinite(x) else x


def _minmax(pick):
    def call(a: float, b: float) -> float:
        return NAN if math.isnan(a) or math.isnan(b) else pick(a, b)
    return call


def _fmod(a: float, b: float) -> float:
    return NAN if b == 0.0 or math.isinf(a) else math.fmod(a, b)


FUNCTIONS = {
    "sin": _guard(math.sin), "cos": _guard(math.cos), "tan": _guard(math.tan),
    "asin": _guard(math.asin), "acos": _guard(math.acos), "atan": _guard(math.atan),
    "sinh": _guard(math.sinh), "cosh": _guard(math.cosh), "tanh": _guard(math.tanh),
    "exp": _guard(math.exp), "log": _log, "log10": _log10, "sqrt": lambda x: NAN if x < 0
    else math.sqrt(x), "abs": abs, "fabs": abs, "floor": lambda x: float(math.floor(x))
    if math.isfinite(x) else x, "ceil": lambda x: float(math.ceil(x)) if math.isfinite(x) else x,
    "round": _round, "atan2": _guard(math.atan2), "pow": _pow, "min": _minmax(min),
    "max": _minmax(max), "fmod": _fmod,
    "eq": lambda a, b: float(a == b), "neq": lambda a, b: float(a != b),
    "lt": lambda a, b: float(a < b), "le": lambda a, b: float(a <= b),
    "gt": lambda a, b: float(a > b), "ge": lambda a, b: float(a >= b),
}
OPS = {"add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b,
       "div": _div, "pow": _pow, "neg": lambda a: -a}


def evaluate_node(node: Node, x: Mapping[str, float]) -> float:
    if node.op == "num":
        return float(node.value)
    if node.op == "var":
        return float(x[str(node.value)])
    vals = [evaluate_node(a, x) for a in node.args]
    if any(math.isnan(v) for v in vals) and node.op != "call":
        return NAN
    fn = FUNCTIONS[str(node.value)] if node.op == "call" else OPS[node.op]
    return fn(*vals)


def evaluate_formula(text: str, x: Mapping[str, float]) -> float:
    return evaluate_node(parse_formula(text), x)


def degree(v: float) -> float:
    """A membership formula's value as a degree: clamped to [0, 1], NaN read as 0."""
    return 0.0 if math.isnan(v) else min(1.0, max(0.0, v))


@lru_cache(maxsize=256)
def _tree(formula: str) -> Node:
    return parse_formula(formula)


def membership_value(formula: str, x: float) -> float:
    """A membership formula's value at x, before clamping."""
    return evaluate_node(_tree(formula), {MEMBERSHIP_VARIABLE: x})


def membership_degree(formula: str, x: float) -> float:
    return degree(membership_value(formula, x))
