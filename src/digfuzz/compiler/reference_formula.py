"""`function("...")` and `membership("...")` terms for the reference interpreter: the
formula's tree (dsl/formula.py) evaluated one row at a time with floats and ``math``
(dsl/formula_values.py), written apart from the kernel's compiler/formula_ops.py."""

from __future__ import annotations

from ..dsl.formula_values import FUNCTIONS, OPS, evaluate_formula, evaluate_node

__all__ = ["FUNCTIONS", "OPS", "evaluate_formula", "evaluate_node"]
