"""`function("...")` terms in the kernel: an encoded formula (lower.py `encode_formula`)
evaluated with jax ops, elementwise over the batch (docs/semantics.md §5.2).

Part of the standalone core: imports only jax. A node is [op, value, args]: ["num", v, []],
["var", input index, []], [op, None, [a, b]] for + - * / ^ and neg, ["call", name, args].
"""

from __future__ import annotations

import jax.numpy as jnp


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


def eval_formula(node, x):
    """The formula's value per row: x (N, n_inputs) clamped inputs -> (N,)."""
    op, value, args = node
    if op == "num":
        return jnp.full(x.shape[:1], value, x.dtype)
    if op == "var":
        return x[:, value]
    vals = [eval_formula(a, x) for a in args]
    fn = FORMULA_FUNCTIONS[value] if op == "call" else FORMULA_OPS[op]
    return jnp.asarray(fn(*vals), x.dtype)
