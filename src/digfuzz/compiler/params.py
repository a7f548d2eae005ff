"""The numeric half of the IR: every number the kernel reads, as a typed pytree.

Part of the standalone core (module.py copies it verbatim): imports only numpy and the
standard library. `Params` and `OutputParams` are NamedTuples, so jax treats them as
pytrees whose leaves are exactly the tables (a None field, where an output's kind has no
such table, is an empty subtree). Every table is in universe units unless said otherwise.
`params_to_json` / `params_from_json` carry them as plain JSON (the standalone module
embeds them so: data, never code).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# Annotations are plain builtins: the standalone module evaluates them.


class OutputParams(NamedTuple):
    """One output's term tables; None (or ()) where its kind has no such table.

    xs     exact: (n_terms, k) breakpoints of each piecewise-linear term, sorted per row,
           padded to k by repeating the last one
    ys     exact: (n_terms, k) membership at each breakpoint, in [0, 1]
    yl     exact: (n_terms,) membership left of the first breakpoint
    yr     exact: (n_terms,) membership right of the last breakpoint
    groups grid and tsukamoto: one (len(group.terms), arity) table per Static TermGroup,
           each row a term's shape parameters
    coef   sugeno: (n_terms, 1 + n_inputs) constant then one coefficient per input (a
           `function` term's row is zeros: its value comes from the output's formulas)
    """

    xs: object = None
    ys: object = None
    yl: object = None
    yr: object = None
    groups: tuple = ()
    coef: object = None


class Params(NamedTuple):
    """Every number of a lowered ruleset (float64 in an IR, the kernel's dtype in a Kernel).

    in_lo, in_hi    (n_inputs,) each input's universe
    in_terms        one (n_g, arity) table per Static InputGroup g, a row per term
    weights         (n_rules,) each rule's weight, 1 where none is written
    event_thr       (n_events,) the strength an event is raised at
    counter_thr     (n_counters,) the strength a counter's rule counts at (T, §6)
    counter_rearm   (n_counters,) the strength it re-arms below (R; T where none is given)
    counter_gap     (n_counters,) ticks between counts (whole numbers, 0 where none)
    counter_repeat  (n_counters,) ticks between counts of a held rule (whole, 0: none)
    activation_thr  (n_activation_blocks,) each non-general block's threshold (§4.1)
    out_lo, out_hi  (n_outputs,) each output's universe
    out_default     (n_outputs,) the no-rule-fired value (the midpoint for hold and nan)
    outputs         one OutputParams per output
    """

    in_lo: object
    in_hi: object
    in_terms: tuple
    weights: object
    event_thr: object
    counter_thr: object
    counter_rearm: object
    counter_gap: object
    counter_repeat: object
    activation_thr: object
    out_lo: object
    out_hi: object
    out_default: object
    outputs: tuple


OUTPUT_TABLES = ("xs", "ys", "yl", "yr", "coef")  # OutputParams' single-table fields
PARAM_VECTORS = tuple(f for f in Params._fields if f not in ("in_terms", "outputs"))


def map_params(fn, params: Params) -> Params:
    """Params with fn applied to every table (a list given for a table is one table, not
    a subtree, so this also normalizes hand-written numbers)."""
    def output(op: OutputParams) -> OutputParams:
        tables = {f: None if getattr(op, f) is None else fn(getattr(op, f)) for f in OUTPUT_TABLES}
        return OutputParams(groups=tuple(fn(t) for t in op.groups), **tables)

    return params._replace(**{f: fn(getattr(params, f)) for f in PARAM_VECTORS},
                           in_terms=tuple(fn(t) for t in params.in_terms),
                           outputs=tuple(output(op) for op in params.outputs))


def _table_json(arr) -> dict:
    arr = np.asarray(arr, dtype=np.float64)
    return {"shape": list(arr.shape), "data": arr.ravel().tolist()}


def params_to_json(params: Params) -> dict:
    """Params as JSON-able data: each table as {"shape", "data"} (row-major, so empty
    tables keep their shape), None as null, tuples as lists."""
    p = map_params(_table_json, params)
    data = {f: getattr(p, f) for f in PARAM_VECTORS}
    data["in_terms"] = list(p.in_terms)
    data["outputs"] = [{**{f: getattr(op, f) for f in OUTPUT_TABLES}, "groups": list(op.groups)}
                       for op in p.outputs]
    return data


def params_from_json(data: dict, dtype=np.float64) -> Params:
    """`params_to_json`'s inverse, every table as a numpy array of `dtype`."""
    def table(t):
        return np.asarray(t["data"], dtype=dtype).reshape(t["shape"])

    outputs = tuple(OutputParams(groups=tuple(table(t) for t in op["groups"]),
                                 **{f: None if op[f] is None else table(op[f])
                                    for f in OUTPUT_TABLES})
                    for op in data["outputs"])
    return Params(**{f: table(data[f]) for f in PARAM_VECTORS},
                  in_terms=tuple(table(t) for t in data["in_terms"]), outputs=outputs)
