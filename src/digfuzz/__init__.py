"""digfuzz: excavation strategies written as fuzzy rules, compiled to batched JAX kernels.

    import digfuzz
    ruleset = digfuzz.load("arm_digging.fz")      # parse + check (raises DslError)
    kernel = digfuzz.compile(ruleset)             # jit-compiled min-max kernel
    outputs = kernel({"p3": [0.8], ...})

Heavy parts (lark, jax, pybullet) are imported on first use, so `import digfuzz` is cheap.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from .errors import CompileError as CompileError
from .errors import Diagnostic as Diagnostic
from .errors import DslError as DslError
from .errors import DslSyntaxError as DslSyntaxError
from .errors import KernelInputError as KernelInputError
from .errors import SemanticError as SemanticError
from .span import Span as Span

try:
    __version__ = version("digfuzz")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0"


def parse(text: str, filename: str = "<string>", *, machine=None):
    """Parse and check ruleset text; raises DslError listing every problem."""
    from .dsl import parse_checked

    return parse_checked(text, filename, machine)


def load(path, *, include_root=None, machine=None):
    """Read, parse (with includes) and check a .fz file; raises DslError. Includes must
    lie inside the file's folder, or inside `include_root` when given. The contract with a
    machine is checked when one is known: `machine` (a profile name such as "lab"), else
    the file's `machine` line; its errors raise too, its warnings do not."""
    from .dsl import load as _load

    return _load(path, include_root=include_root, machine=machine)


def compile(ruleset, *, dtype="float32", trace_sets=False, use_sparse=True):  # noqa: A001 - the verb users expect
    """Compile a checked RuleSet to a jit-compiled Kernel (digfuzz.compiler.compile_ruleset).

    Args:
        ruleset: a checked RuleSet from `digfuzz.load` / `digfuzz.parse` (or a lowered IR).
        dtype: "float32" (default) or "float64" (needs JAX_ENABLE_X64=1).
        trace_sets: also trace each output's aggregated set on its grid.
        use_sparse: let `step` take the sparse path where the ruleset allows it
            (partitioned inputs, rule tables, closed-form cells: docs/semantics.md §10);
            `kernel.evaluation` says which path it takes and why.

    Returns:
        A Kernel: `kernel(x)` -> dict output name -> (N,) array; `kernel.step(state, x)` ->
        (state, y), the hot path on (N, n_inputs) arrays in `kernel.input_names` order, with
        `state = kernel.init_state(N)` and y (N, n_outputs) (`kernel.named(y)` for a dict);
        `kernel.step_traced(state, x)` -> (state, y, trace), trace a digfuzz.contract.Trace.

    Raises:
        CompileError: an unsupported dtype, float64 without x64, or a ruleset that cannot be
            lowered. Calling the kernel with bad inputs raises KernelInputError (a
            CompileError) naming the expected (N, n_inputs) shape and the input names.
    """
    from .compiler import compile_ruleset

    return compile_ruleset(ruleset, dtype=dtype, trace_sets=trace_sets, use_sparse=use_sparse)
