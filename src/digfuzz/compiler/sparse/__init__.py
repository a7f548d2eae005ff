"""The sparse fast path of the fuzzy kernel (docs/semantics.md, "The sparse path").

With inputs partitioned so that at most two adjacent terms are non-zero at any x, only
2^d of the rules of a d-input table can fire; with outputs whose cells have closed-form
centroids, a row costs a few hundred operations instead of thousands.

    p = sparse.plan(ir)                      # SparsePlan, or NotSparse(reason)
    fn = jax.jit(sparse.make_fn(p))
    y = fn(p.arrays("float32"), x)           # x (N, n_inputs) -> y (N, n_outputs)
"""

from __future__ import annotations

from .evaluate import make_fn as make_fn
from .plan import NotSparse as NotSparse
from .plan import SparsePlan as SparsePlan
from .plan import plan as plan
