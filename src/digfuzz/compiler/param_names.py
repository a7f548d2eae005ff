"""Tables of a params.Params by name: the path of each leaf, as dumps and messages write it.

A name is the leaf's path in the pytree without its leading dot: `in_lo`, `in_terms[0]`,
`outputs[1].xs`, `outputs[2].groups[0]` (jax.tree_util's key paths, in flattening order).
"""

from __future__ import annotations

import jax

from .params import Params


def named_tables(params) -> list[tuple[str, object]]:
    """(name, table) of every leaf of a Params (or an OutputParams), in flattening order."""
    leaves = jax.tree_util.tree_flatten_with_path(params)[0]
    return [(jax.tree_util.keystr(path).lstrip("."), leaf) for path, leaf in leaves]


def with_table(params: Params, name: str, table) -> Params:
    """params with the table called `name` replaced by `table` (KeyError naming the known
    tables for any other name): e.g. `with_table(p, "outputs[0].xs", xs)`."""
    names = [n for n, _ in named_tables(params)]
    if name not in names:
        raise KeyError(f"no table {name!r}; the tables are {', '.join(names)}")
    leaves, treedef = jax.tree_util.tree_flatten(params)
    leaves[names.index(name)] = table
    return jax.tree_util.tree_unflatten(treedef, leaves)
