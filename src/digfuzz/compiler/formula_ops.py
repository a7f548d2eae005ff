"""`function("...")` and `membership("...")` terms in the kernel: an encoded formula
evaluated with jax ops, elementwise (docs/semantics.md §2.2, §5.2).

Part of the standalone core: imports only jax. A node is (op, value, args): ("num", v, ()),
("var", input index, ()), ("out", output index, ()) (an output declared before the term's
own, its value in this tick), (op, None, (a, b)) for + - * / ^ and neg, ("call", name, args).
A function term's formula (lower.py `encode_formula`) reads the inputs by index and sits in
its output's static node (static.Formula); a membership term's (compiler/formula_keys.py)
reads its variable's value, ("var", "x", ()), and travels as its shape key: FORMULA_KEY,
then the encoded tree as JSON (lists for tuples; the evaluation reads either).
"""

from __future__ import annotations

import json

import jax.numpy as jnp

FORMULA_KEY = "membership:"  # a membership term's shape key: this, then its formula as JSON


def _c_round(x):
    """C's round: halves away from zero (jnp.round rounds them to even)."""
    return jnp.sign(x) * jnp.floor(jnp.abs(x) + 0.5)


def _flag(cond):
    return jnp.where(cond, 1.0, 0.0)


FORMULA_FUNCTIONS = {
    "sin": jnp.sin, "cos": jnp.cos, "tan": jnp.tan, "asin": jnp.arcsin, "acos": jnp.arccos,
    "atan": jnp.arctan, "sinh": jnp.sinh, "cosh": jnp.cosh, "tanh": jnp.tanh, "exp": jnp.exp,
    "log": jnp.log, "log10": jnp.log10, "sqrt": jnp.sqrt, "abs": jnp.abs, "fabs": jnp.abs,
    "floor": jnp.floor, "ceil": jnp.ceil, "round": _c_round, "atan2": jnp.arctan2,
    "pow": jnp.power, "min": jnp.minimum, "max": jnp.maximum, "fmod": jnp.fmod,
    "eq": lambda a, b: _flag(a == b), "neq": lambda a, b: _flag(a != b),
    "lt": lambda a, b: _flag(a < b), "le": lambda a, b: _flag(a <= b),
    "gt": lambda a, b: _flag(a > b), "ge": lambda a, b: _flag(a >= b),
}
FORMULA_OPS = {"add": jnp.add, "sub": jnp.subtract, "mul": jnp.multiply, "div": jnp.divide,
               "pow": jnp.power, "neg": jnp.negative}


def eval_formula(node, x, outputs=()):
    """The formula's value per row: x (N, n_inputs) clamped inputs, outputs the (N,) values
    of the outputs declared before this one, in this tick -> (N,)."""
    op, value, args = node
    if op == "num":
        return jnp.full(x.shape[:1], value, x.dtype)
    if op == "var":
        return x[:, value]
    if op == "out":
        return jnp.asarray(outputs[value], x.dtype)
    vals = [eval_formula(a, x, outputs) for a in args]
    fn = FORMULA_FUNCTIONS[value] if op == "call" else FORMULA_OPS[op]
    return jnp.asarray(fn(*vals), x.dtype)


def is_formula_key(shape) -> bool:
    return isinstance(shape, str) and shape.startswith(FORMULA_KEY)


def key_formula(shape: str) -> list:
    """The encoded formula of a membership term's shape key."""
    return json.loads(shape[len(FORMULA_KEY):])


def _at(node, x):
    op, value, args = node
    if op == "num":
        return jnp.full(jnp.shape(x), value, x.dtype)
    if op == "var":
        return x
    vals = [_at(a, x) for a in args]
    fn = FORMULA_FUNCTIONS[value] if op == "call" else FORMULA_OPS[op]
    return jnp.asarray(fn(*vals), x.dtype)


def eval_membership(node, x):
    """A membership formula's degree at x (any shape): clamped to [0, 1], NaN read as 0."""
    v = _at(node, x)
    return jnp.where(jnp.isnan(v), 0, jnp.clip(v, 0, 1)).astype(x.dtype)
