"""compile_ruleset: RuleSet -> Kernel, a jit-compiled batched step over kernel_core.

Structure is traced once per Kernel; `with_params` swaps numbers without retracing
(unless new numbers change which output terms can cross, a structural fact).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import CompileError, Diagnostic
from . import kernel_core
from .ir import IR
from .lower import lower, refresh_structure

DTYPES = {"float32": jnp.float32, "float64": jnp.float64}


def resolve_dtype(dtype) -> str:
    name = np.dtype(dtype).name if not isinstance(dtype, str) else dtype
    if name not in DTYPES:
        raise CompileError(Diagnostic("error", f"unsupported dtype {dtype!r} (float32 or float64)",
                                      code="bad-dtype"))
    if name == "float64" and not jax.config.read("jax_enable_x64"):
        raise CompileError(Diagnostic(
            "error", "float64 kernels need JAX_ENABLE_X64=1 (jax would silently use float32)",
            code="x64-disabled"))
    return name


def cast_params(params: dict, dtype: str) -> dict:
    return {k: jnp.asarray(np.asarray(v), DTYPES[dtype]) for k, v in params.items()}


@dataclass(frozen=True, eq=False)
class Kernel:
    """A compiled ruleset. `step(state, x) -> (state, outputs, trace)`; `kernel(x)` = outputs
    of one step from `init_state`."""

    ir: IR
    dtype: str
    trace_sets: bool
    params: dict
    static: dict
    _step: object = field(repr=False)

    @property
    def input_names(self) -> tuple[str, ...]:
        return self.ir.input_names

    @property
    def output_names(self) -> tuple[str, ...]:
        return self.ir.output_names

    def init_state(self, batch: int) -> dict:
        return kernel_core.initial_state(self.static, batch, self.params, DTYPES[self.dtype])

    def as_matrix(self, x) -> jnp.ndarray:
        """(N, n_inputs) from a matrix or a dict name -> (N,) (scalars broadcast)."""
        if isinstance(x, dict):
            missing = [n for n in self.input_names if n not in x]
            if missing:
                raise CompileError(Diagnostic("error", f"missing input(s): {', '.join(missing)}",
                                              code="missing-input"))
            cols = [jnp.atleast_1d(jnp.asarray(x[n], DTYPES[self.dtype])) for n in self.input_names]
            n = max(c.shape[0] for c in cols) if cols else 1
            return jnp.stack([jnp.broadcast_to(c, (n,)) for c in cols], axis=1)
        x = jnp.asarray(x, DTYPES[self.dtype])
        return x[None, :] if x.ndim == 1 else x

    def step(self, state, x):
        state, outputs, trace = self._step(self.params, state, self.as_matrix(x))
        named = {name: outputs[:, o] for o, name in enumerate(self.output_names)}
        if self.trace_sets:
            trace = dict(trace)
            trace["sets"] = {self.output_names[o]: {"mu": mu, "grid": grid}
                             for o, (mu, grid) in trace["sets"].items()}
        return state, named, trace

    @functools.cached_property
    def _fast(self):
        core = kernel_core.make_step(self.static)
        return jax.jit(chunked(lambda p, s, x: core(p, s, x)[:2] + ({},), CHUNK))

    def step_array(self, state, x):
        """The hot path: x an (N, n_inputs) array in input order -> (state, (N, n_outputs)
        outputs), no trace (writing the trace costs more than computing the outputs on
        large batches) and no per-call dict building. Same bits as `step`."""
        return self._fast(self.params, state, x)[:2]

    def __call__(self, x):
        x = self.as_matrix(x)
        return self.step(self.init_state(x.shape[0]), x)[1]

    def with_params(self, params: dict) -> Kernel:
        """Same structure, new numbers (merged over the current ones); no retrace unless
        the numbers change which output terms overlap."""
        merged = {**{k: np.asarray(v) for k, v in self.ir.params.items()},
                  **{k: np.asarray(v) for k, v in params.items()}}
        ir = IR(**{**self.ir.__dict__, "params": merged})
        static = refresh_structure(ir, merged)
        ir.static = static
        ir.validate()
        step = self._step if static == self.static else jit_step(static, self.trace_sets)
        return Kernel(ir, self.dtype, self.trace_sets, cast_params(merged, self.dtype), static, step)


CHUNK = 2048  # rows per slice of a large batch: keeps each slice's temporaries in cache
TILE = 16  # every batch is padded to a multiple of this many rows (see `chunked`)


def _pad_rows(a, pad):
    return jnp.concatenate([a, jnp.zeros((pad,) + a.shape[1:], a.dtype)]) if pad else a


def _per_row(out, rows, grid):
    """Apply `rows` to every per-row array of a step's result and `grid` to the traced
    sets' grids (one per output, not per row)."""
    state, outputs, trace = out
    trace = dict(trace)
    sets = trace.pop("sets", None)
    state, outputs, trace = jax.tree.map(rows, (state, outputs, trace))
    if sets is not None:
        trace["sets"] = {o: (rows(mu), grid(g)) for o, (mu, g) in sets.items()}
    return state, outputs, trace


def chunked(step, chunk: int, tile: int = TILE):
    """step over a batch padded with zero rows (ordinary finite rows, cut off afterwards)
    to a multiple of `tile`, and above `chunk` rows as lax.map over slices of `chunk` rows
    (measured ~3x faster at 10^6 rows on CPU: temporaries stay in cache). Padding means no
    row ever falls in a loop's scalar remainder, so a row gives the same bits alone or in
    any batch (XLA CPU would otherwise run the tail of a vectorised loop differently)."""

    def run(params, state, x):
        n = x.shape[0]
        width = chunk if n > chunk else -(-n // tile) * tile
        pad = -n % width

        def split(a):
            a = _pad_rows(a, pad)
            return a.reshape((a.shape[0] // width, width) + a.shape[1:])

        def merge(a):
            return a.reshape((a.shape[0] * a.shape[1],) + a.shape[2:])[:n]

        if n <= chunk:
            out = step(params, jax.tree.map(lambda a: _pad_rows(a, pad), state), _pad_rows(x, pad))
            return _per_row(out, lambda a: a[:n], lambda g: g)
        out = jax.lax.map(lambda sx: step(params, sx[0], sx[1]),
                          (jax.tree.map(split, state), split(x)))
        return _per_row(out, merge, lambda g: g[0])

    return run


def jit_step(static: dict, trace_sets: bool, chunk: int = CHUNK):
    return jax.jit(chunked(kernel_core.make_step(static, trace_sets), chunk))


def compile_ruleset(ruleset, dtype="float32", trace_sets=False) -> Kernel:
    """Lower a checked RuleSet (or take an IR) and build its jit-compiled kernel."""
    dtype = resolve_dtype(dtype)
    ir = ruleset if isinstance(ruleset, IR) else lower(ruleset)
    params = cast_params(ir.params, dtype)
    return Kernel(ir, dtype, trace_sets, params, ir.static, jit_step(ir.static, trace_sets))
