"""digfuzz.compiler: RuleSet -> IR -> jit-compiled batched JAX kernel.

    kernel = compile_ruleset(ruleset)            # float32; dtype="float64" on request
    state, y = kernel.step(kernel.init_state(n), x)             # the hot path
    state, y, trace = kernel.step_traced(state, x)              # with the Trace
    kernel.with_params(kernel.ir.params._replace(weights=w))    # new numbers (a Params)
"""

from __future__ import annotations

from .ir import IR as IR
from .kernel import Kernel as Kernel
from .kernel import compile_ruleset as compile_ruleset
from .lower import lower as lower
from .param_names import named_tables as named_tables
from .param_names import with_table as with_table
from .params import OutputParams as OutputParams
from .params import Params as Params
