"""compile_ruleset: RuleSet -> Kernel, a jit-compiled batched step over kernel_core.

One convention: `kernel.step(state, x) -> (state, y)` on arrays is the hot path,
`kernel.step_traced(state, x) -> (state, y, trace)` adds the trace, `kernel.named(y)` the
dict; states and traces are the typed pytrees of contract.kernel_state. A Kernel is itself
a pytree (its leaves are its parameters, the tables of a params.Params). Structure is
traced once per Kernel; `with_params` swaps numbers without retracing (unless new numbers
change which output terms can cross, a structural fact).
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import operator
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from ..contract.kernel_state import SampledSet, State, Trace
from ..contract.signature import Signature
from ..errors import CompileError, Diagnostic, KernelInputError
from . import kernel_core, sparse
from .ir import IR, invalid_ir, table_problems
from .lower import lower, refresh_structure
from .params import Params, map_params
from .signature import signature_of_ir
from .static import Static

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


def cast_params(params: Params, dtype: str) -> Params:
    # cast on the host (numpy rounds to float32 the same way), then a plain transfer of a
    # fresh copy: an eager jnp cast, or jnp.asarray, is an XLA compile per parameter shape
    # (7 for arm_digging, ~0.06 s each)
    return jax.tree.map(lambda v: jax.device_put(np.array(v, dtype=np.dtype(DTYPES[dtype]))),
                        params)


def host_initial_state(static: Static, batch: int, params: Params, dtype) -> State:
    """kernel_core.initial_state in numpy (the same numbers: (lo + hi) / 2 in the kernel's
    dtype); eager jnp there is an XLA compile per op and shape, ~0.7 s for a first state."""
    n_c, n_o = len(static.counters), len(static.outputs)
    dtype = np.dtype(dtype)
    lo, hi = (np.asarray(v).astype(dtype, copy=False) for v in (params.out_lo, params.out_hi))
    mid = (lo + hi) / dtype.type(2)
    return State(counts=np.zeros((batch, n_c), np.int32), prev=np.zeros((batch, n_c), dtype),
                 since=np.full((batch, n_c), kernel_core.SINCE_NONE, np.int32),
                 hold=np.broadcast_to(mid.astype(dtype), (batch, n_o)).copy())


# --- input checks: plain Python on shapes before dispatch (no device transfer) -------------


def input_error(code: str, message: str, hint: str | None = None) -> KernelInputError:
    return KernelInputError(Diagnostic("error", message, hint=hint, code=code))


def _is_number_dtype(dtype) -> bool:
    return np.dtype(dtype).kind in "biuf" or jnp.issubdtype(dtype, jnp.floating)


def _numbers(value, what: str):
    """`value` as an array of real numbers (a jax array stays where it is), else a
    KernelInputError naming `what`."""
    if isinstance(value, (jax.Array, np.ndarray)):
        arr = value
    else:
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError) as e:  # e.g. ragged nested lists
            raise input_error("bad-input-value", f"{what} must be a rectangular array of "
                                                 f"numbers ({e})") from None
    if not _is_number_dtype(arr.dtype):
        got = f"dtype {arr.dtype}" if isinstance(value, (jax.Array, np.ndarray)) else (
            f"{type(value).__name__} {value!r:.40}")
        raise input_error("bad-input-value", f"{what} must be real numbers; got {got}")
    return arr


@dataclass(frozen=True, eq=False)
class Kernel:
    """A compiled ruleset.

    `step(state, x) -> (state, y)`: the hot path, arrays in and out, no trace.
    `step_traced(state, x) -> (state, y, trace)`: the same tick with its Trace.
    `named(y)`: the dict output name -> (N,) column; `kernel(x)` = named outputs of one tick
    from `init_state`. `fn(params, state, x)`: the pure dense step to jit, vmap or grad.
    States and traces are contract.kernel_state's State and Trace. A Kernel is a jax pytree
    whose leaves are its parameters, so it can be passed through jit and vmap.

    Inputs are checked on their shapes (plain Python, before dispatch): a bad shape, name or
    state raises KernelInputError naming the expected (N, n_inputs) shape and the input names."""

    ir: IR
    dtype: str
    trace_sets: bool
    params: Params  # ir.params cast to the kernel's dtype, on the device
    static: Static
    _step: object = field(repr=False)
    # How `step` evaluates: the sparse path's plan, or why the ruleset stays dense.
    path: sparse.SparsePlan | sparse.NotSparse = sparse.NotSparse("not planned")

    @property
    def input_names(self) -> tuple[str, ...]:
        return self.ir.input_names

    @property
    def output_names(self) -> tuple[str, ...]:
        return self.ir.output_names

    @property
    def signature(self) -> Signature:
        """The public contract: ports, bindings, roles, source hash (contract.Signature)."""
        return signature_of_ir(self.ir)

    def init_state(self, batch: int) -> State:
        """The state before the first tick, for a batch of `batch` rows (0 allowed).

        Returns a State (contract.kernel_state), one row per batch row: counts (batch,
        n_counters) int32, prev (batch, n_counters) and hold (batch, n_outputs) in the
        kernel's dtype (hold starts at each output's universe midpoint), since (batch,
        n_counters) int32. Pass it to `step` / `step_traced` with exactly `batch` rows.

        Raises KernelInputError (code "bad-batch") unless `batch` is a whole number >= 0.
        """
        try:
            rows = operator.index(batch)
        except TypeError:
            rows = -1
        if rows < 0:
            raise input_error("bad-batch", f"init_state(batch) takes a whole number of rows "
                                           f">= 0; got {batch!r}")
        state = host_initial_state(self.static, rows, self.params, DTYPES[self.dtype])
        return State(*(jax.device_put(v) for v in state))  # fresh arrays, no compile

    def _expected(self) -> str:
        names = ", ".join(self.input_names) or "no inputs"
        return f"expected inputs of shape (N, {len(self.input_names)}) for {names}"

    def _shape_error(self, shape, where: str = "", one_row: bool = True) -> KernelInputError:
        """The error for an input array of `shape` that is not (N, n_inputs)."""
        n = len(self.input_names)
        head = f"{where}{self._expected()}; got {tuple(shape)}"
        hint = None
        if len(shape) == 0:
            head += ", a scalar"
            hint = "pass one row per batch element, one column per input, or a dict name -> values"
        elif len(shape) == 1:
            if one_row:
                head += f": a 1-D input is one row of {n} values"
            else:
                hint = "step takes 2-D arrays only; for one row pass x[None, :]"
            if n == 1:
                hint = f"for a batch of {shape[0]} rows pass shape ({shape[0]}, 1)"
        elif len(shape) == 2 and shape[0] == n:
            head += ", which looks transposed: one row per input, not per batch row"
            hint = f"pass x.T, shape ({shape[1]}, {n})"
        elif len(shape) == 2:
            head += f": {shape[1]} column(s) for {n} input(s)"
        else:
            head += f", a {len(shape)}-D array"
            hint = "one row per batch element, one column per input"
        return input_error("bad-input-shape", head, hint)

    def _check_state(self, state, rows: int, where: str = "") -> None:
        """Raise KernelInputError unless `state` is an init_state(rows)-shaped State."""
        shape = getattr(state.hold, "shape", None) if isinstance(state, State) else None
        if shape is None:
            got = f"a dict with keys {sorted(state)}" if isinstance(state, dict) else \
                type(state).__name__
            raise input_error("bad-state", f"{where}state must be the State init_state(N) returns "
                                           f"(fields {', '.join(State._fields)}); got {got}")
        if len(shape) != 2 or shape[1] != len(self.output_names) or (
                getattr(state.counts, "shape", (0, -1))[1:] != (len(self.static.counters),)):
            raise input_error("bad-state", f"{where}state is not one of this kernel's states "
                                           f"(hold {tuple(shape)}, expected (N, "
                                           f"{len(self.output_names)})): make it with init_state")
        if shape[0] != rows:
            raise input_error(
                "state-batch", f"{where}state is for a batch of {shape[0]} rows but the inputs "
                               f"have {rows} rows", hint=f"use init_state({rows}) for this batch")

    def _dict_matrix(self, x: dict):
        names = self.input_names
        unknown = [k for k in x if k not in names]
        missing = [n for n in names if n not in x]
        problems = []
        if unknown:  # a close match among the missing names is the likely typo
            close = [difflib.get_close_matches(str(k), missing, n=1, cutoff=0.6) for k in unknown]
            hint = ", ".join(f"{c[0]!r} for {k!r}" for k, c in zip(unknown, close) if c)
            problems.append(Diagnostic(
                "error", f"unknown input(s): {', '.join(map(str, unknown))}; the inputs are "
                         f"{', '.join(names)}", hint=f"did you mean {hint}?" if hint else None,
                code="unknown-input"))
        if missing:
            problems.append(Diagnostic("error", f"missing input(s): {', '.join(missing)} "
                                                f"(the inputs are {', '.join(names)})",
                                       code="missing-input"))
        if problems:
            raise KernelInputError(problems)
        cols = [_numbers(x[n], f"input {n}") for n in names]
        lengths = {}
        for n, c in zip(names, cols):
            if c.ndim > 1:
                raise input_error("bad-input-shape", f"input {n} must be a scalar or a 1-D (N,) "
                                                     f"array; got shape {tuple(c.shape)}")
            if c.ndim == 1:
                lengths[n] = c.shape[0]
        if len(set(lengths.values())) > 1:
            each = ", ".join(f"{n} has {k} value{'s' * (k != 1)}" for n, k in lengths.items())
            raise input_error("input-lengths", f"inputs of unequal length: {each} (every array "
                                               f"input needs the same N; scalars broadcast)")
        rows = next(iter(lengths.values()), 1)
        dtype = DTYPES[self.dtype]
        if any(isinstance(c, jax.Array) for c in cols):
            return jnp.stack([jnp.broadcast_to(jnp.asarray(c, dtype), (rows,)) for c in cols],
                             axis=1)
        out = np.empty((rows, len(names)), np.dtype(dtype))
        for j, c in enumerate(cols):
            out[:, j] = c
        return jnp.asarray(out)

    def as_matrix(self, x) -> jnp.ndarray:
        """The (N, n_inputs) matrix in the kernel's dtype from what `step` accepts: an (N,
        n_inputs) array or nested list, one row (n_inputs,), or a dict name -> scalar or (N,)
        values (scalars broadcast). Raises KernelInputError for anything else."""
        if isinstance(x, dict):
            return self._dict_matrix(x)
        x = _numbers(x, "inputs")
        n = len(self.input_names)
        if not (x.ndim == 2 and x.shape[1] == n or x.ndim == 1 and x.shape[0] == n):
            raise self._shape_error(x.shape)
        x = jnp.asarray(x, DTYPES[self.dtype])
        return x[None, :] if x.ndim == 1 else x

    def step(self, state: State, x) -> tuple[State, jax.Array]:
        """The hot path: one tick for a batch of N rows, without the trace (writing the trace
        costs more than computing the outputs on large batches) and without dict building.

        On the sparse path (`evaluation == "sparse"`: partitioned inputs, rule tables,
        closed-form cells, docs/semantics.md §10) the values agree with `step_traced`'s to
        within the kernel's rounding bound (§5.3); on the dense path they are its bits. Per
        row the same bits whatever the batch.

        Args:
            state: `init_state(N)` or the state a previous step returned for the same N rows.
            x: an (N, n_inputs) numpy or jax array (any real dtype; cast to the kernel's) or
                nested list, columns in `input_names` order, universe units; N = 0 allowed.
                Not a dict and not a 1-D row (pass x[None, :]): the checks are plain Python
                on `x.shape`, so the call costs no extra transfer.

        Returns:
            (state, y): the new State; y an (N, n_outputs) array in the kernel's dtype,
            columns in `output_names` order (`named(y)` for a dict).

        Rows with any NaN or ±inf input are faulted (docs/semantics.md §1): their outputs
        take the no-rule-fired value (the output's default, or its held value for `default
        hold`) and their state is left unchanged; the status bits are in `step_traced`.

        Raises:
            KernelInputError: a dict (use `kernel(x)` or `step_traced`), any shape other than
                (N, n_inputs) (named with the input names; a transposed matrix is called so),
                non-numeric values, or a state for another batch size or another kernel.
        """
        if isinstance(x, dict):
            raise input_error(
                "step-dict", f"step takes an (N, {len(self.input_names)}) array with columns "
                             f"in input_names order ({', '.join(self.input_names)}), not a dict",
                hint="use kernel(x) or kernel.step_traced(state, x) for a dict name -> values")
        if not isinstance(x, (jax.Array, np.ndarray)) or not _is_number_dtype(x.dtype):
            x = _numbers(x, "step's x")  # lists become numpy; non-numbers raise
        shape = x.shape
        if len(shape) != 2 or shape[1] != len(self.input_names):
            raise self._shape_error(shape, "step: ", one_row=False)
        self._check_state(state, shape[0], "step: ")
        return self._fast(self.params, state, x)[:2]

    def step_traced(self, state: State, x) -> tuple[State, jax.Array, Trace]:
        """One tick with its trace, always on the dense path (the trace's every rule).

        Args:
            state: as for `step`.
            x: what `step` takes, or one (n_inputs,) row (N = 1), or a dict name -> scalar or
                (N,) values with exactly the names of `input_names` (scalars broadcast to N;
                every array needs the same N). Universe units.

        Returns:
            (state, y, trace): state and y as `step` gives them; trace a Trace
            (contract.kernel_state): rules (N, n_rules), facts (N, n_facts), events (N,
            n_events) bool, counters (N, n_counters) int32, status (N, n_outputs) int32 bits
            (compiler.status: 1 no_rule_fired, 2 sensor_fault, 4 clamped), and with
            trace_sets `sets`, a dict output name -> SampledSet(mu (N, G), grid (G,)).

        A faulted row (any NaN or ±inf input) has status 3 (no_rule_fired | sensor_fault).

        Raises:
            KernelInputError: as `step`, and for a dict: missing or unknown names (with the
                likely typo), arrays of unequal lengths.
        """
        x = self.as_matrix(x)
        self._check_state(state, x.shape[0])
        state, y, trace = self._step(self.params, state, x)
        if self.trace_sets:
            trace = trace._replace(sets={self.output_names[o]: SampledSet(mu, grid)
                                         for o, (mu, grid) in trace.sets.items()})
        return state, y, trace

    def named(self, y) -> dict:
        """The (N, n_outputs) outputs `step` returns as a dict output name -> (N,) column."""
        return {name: y[:, o] for o, name in enumerate(self.output_names)}

    @functools.cached_property
    def fn(self):
        """The pure dense step, `fn(params, state, x) -> (State, y, Trace)` with y an (N,
        n_outputs) array: no shape checks, no padding, nothing cached. Jit, vmap or
        differentiate it, e.g. `jax.grad` of an output with respect to `params["in_p0"]`
        (term parameters; docs/semantics.md §11); pass `kernel.params` or a pytree of the
        same structure and dtype."""
        return kernel_core.make_step(self.static)

    @property
    def evaluation(self) -> str:
        """How `step` evaluates: "sparse", or "dense: <why the sparse path does not apply>"
        (docs/semantics.md §10)."""
        if isinstance(self.path, sparse.SparsePlan):
            return "sparse"
        return f"dense: {self.path.reason}"

    @functools.cached_property
    def _fast(self):
        if isinstance(self.path, sparse.SparsePlan):
            return _sparse_step(self.path, DTYPES[self.dtype])
        core = kernel_core.make_step(self.static)
        return jax.jit(chunked(lambda p, s, x: core(p, s, x)[:2] + (None,), CHUNK))

    def tick(self, batch: int, rules: bool = True) -> Tick:
        """The controller's single-call path for a fixed batch of `batch` rows: one jitted
        call per tick on one packed parameter array and one packed state, returning one
        packed readout (outputs, facts, events, counters, status and, with `rules`, the
        rule strengths), so a tick is one dispatch and one device-to-host copy. Same bits
        as `step_traced` (tests/compiler/test_kernel_tick.py). Cached per (batch, rules)."""
        try:
            rows = operator.index(batch)
        except TypeError:
            rows = -1
        if rows < 0:
            raise input_error("bad-batch", f"tick(batch) takes a whole number of rows >= 0; "
                                           f"got {batch!r}")
        key = (rows, bool(rules))
        if key not in self._ticks:
            self._ticks[key] = Tick(self, rows, bool(rules))
        return self._ticks[key]

    @functools.cached_property
    def _ticks(self) -> dict:
        return {}

    def __call__(self, x) -> dict:
        """Outputs of one tick from `init_state(N)`: `named(step_traced(init_state(N), x)[1])`.

        Args:
            x: as for `step_traced`: an (N, n_inputs) array or nested list with columns in
                `input_names` order, one (n_inputs,) row, or a dict name -> scalar or (N,)
                values (exactly the input names; scalars broadcast). Universe units.

        Returns:
            dict output name -> (N,) array in the kernel's dtype (float32 unless compiled
            with dtype="float64"). An empty batch ((0, n_inputs), or a dict of empty lists)
            gives (0,) arrays.

        Rows with any NaN or ±inf input are faulted (docs/semantics.md §1): each output takes
        its no-rule-fired value (its default; for `default hold`, the universe midpoint
        `init_state` holds), never a non-finite number, and the row's status (in
        `step_traced`'s trace) is 3 = no_rule_fired | sensor_fault.

        Raises:
            KernelInputError: as `step_traced` (wrong shape, names, values).
        """
        x = self.as_matrix(x)
        return self.named(self.step_traced(self.init_state(x.shape[0]), x)[1])

    def with_params(self, params: Params) -> Kernel:
        """Same structure, new numbers; no retrace unless the numbers change which output
        terms overlap.

        Args:
            params: a whole params.Params in universe units, shaped like `ir.params`
                (float64; any real array or nested list per table). Change some tables
                with `kernel.with_params(kernel.ir.params._replace(weights=w))`; an
                output's with `outputs=...` of `OutputParams._replace`.

        Raises:
            CompileError: "bad-params" for anything but a Params (a dict of the older
                string-keyed layout included), "invalid-ir" for tables of the wrong shape
                or values the kernel cannot take (e.g. a gap that is not a whole number).
        """
        if not isinstance(params, Params):
            got = f"a dict with keys {sorted(params)}" if isinstance(params, dict) else \
                type(params).__name__
            raise CompileError(Diagnostic(
                "error", f"with_params takes a compiler.params.Params, not {got}",
                hint="change tables of the current ones: "
                     "kernel.with_params(kernel.ir.params._replace(weights=w))",
                code="bad-params"))
        merged = _as_tables(params)
        layout = list(table_problems(self.static, merged))  # what refresh_structure reads
        if layout:
            raise invalid_ir(layout)
        ir = dataclasses.replace(self.ir, params=merged)
        static = refresh_structure(ir, merged)
        ir = dataclasses.replace(ir, static=static).validate()
        step = self._step if static == self.static else jit_step(static, self.trace_sets)
        path = self.path if isinstance(self.path, sparse.NotSparse) and \
            self.path.reason == SPARSE_OFF else sparse.plan(ir)  # the numbers decide it too
        return Kernel(ir, self.dtype, self.trace_sets, cast_params(merged, self.dtype), static,
                      step, path)


def _as_tables(params: Params) -> Params:
    """Every table as a float64 numpy array (what an IR holds); a table that is not an
    array of numbers raises an invalid-ir CompileError naming it."""
    def table(value):
        try:
            return np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise invalid_ir([f"a parameter table is not an array of real numbers ({e})"]) \
                from None

    return map_params(table, params)


def _kernel_leaves(kernel: Kernel):
    return (kernel.params,), kernel


def _kernel_from_leaves(template: Kernel, leaves) -> Kernel:
    """A kernel with the template's structure over new parameter leaves (tracers under jit
    or grad): dense, since the sparse plan holds the numbers it was planned for."""
    return dataclasses.replace(template, params=leaves[0], path=sparse.NotSparse(FROM_LEAVES))


jax.tree_util.register_pytree_node(Kernel, _kernel_leaves, _kernel_from_leaves)
FROM_LEAVES = "rebuilt from its pytree leaves (use with_params to re-plan new numbers)"


class Tick:
    """`Kernel.tick(batch, rules)`: one tick for a fixed batch as one jitted call.

    `state = tick.init_state()`, then per tick `state, r = tick(state, x)` with x an
    (batch, n_inputs) numpy array in the kernel's dtype (input_names order). `state` is one
    packed device array (it never comes back to the host); `r` is one numpy (batch, width)
    array in the kernel's dtype whose columns `tick.columns` names: "outputs", "facts",
    "events" (1 or 0), "counters" and "status" (int32 bits, read them with `tick.ints`),
    and "rules" when built with rules=True. The parameters are one flat array passed to
    every call (not closed over: XLA would constant-fold them, and a folded a*b+c need not
    round like the compiled one)."""

    def __init__(self, kernel: Kernel, batch: int, rules: bool):
        self.kernel, self.batch, self.rules = kernel, batch, rules
        dtype = np.dtype(DTYPES[kernel.dtype])
        self.dtype = dtype
        # the leaves in jax's flattening order (Params' field order), one after another
        leaves, treedef = jax.tree_util.tree_flatten(kernel.params)
        shapes = [tuple(np.shape(leaf)) for leaf in leaves]
        sizes = [int(np.prod(shape, dtype=np.int64)) for shape in shapes]
        offsets = np.cumsum([0] + sizes).tolist()
        flat = [np.asarray(leaf).astype(dtype, copy=False).ravel() for leaf in leaves]
        self._params = jax.device_put(np.concatenate(flat) if flat else np.zeros(0, dtype))
        static = kernel.static
        n_o, n_c = len(static.outputs), len(static.counters)
        n_f, n_e = len(static.fact_rules), len(static.event_rules)
        widths = [("outputs", n_o), ("facts", n_f), ("events", n_e), ("counters", n_c),
                  ("status", n_o)] + ([("rules", static.n_rules)] if rules else [])
        ends = np.cumsum([w for _, w in widths]).tolist()
        self.columns = {name: slice(end - w, end) for (name, w), end in zip(widths, ends)}
        self.width = ends[-1]
        # packed state: counts, prev, since, hold (ints as their bits)
        cuts = np.cumsum([n_c, n_c, n_c, n_o]).tolist()
        self._state_cols = State(*(slice(e - w, e) for e, w in zip(cuts, (n_c, n_c, n_c, n_o))))
        self.state_width = cuts[-1]
        self._shape = (batch, len(kernel.input_names))
        core = chunked(kernel_core.make_step(static, kernel.trace_sets), CHUNK)
        to_bits, from_bits = _int_codec(dtype)

        def unflatten(flat):
            return jax.tree_util.tree_unflatten(treedef, [
                flat[start:start + size].reshape(shape)
                for start, size, shape in zip(offsets, sizes, shapes)])

        def run(flat, packed, x):
            cols = self._state_cols
            state = State(from_bits(packed[:, cols.counts]), packed[:, cols.prev],
                          from_bits(packed[:, cols.since]), packed[:, cols.hold])
            state, outputs, trace = core(unflatten(flat), state, x)
            packed = jnp.concatenate([to_bits(state.counts), state.prev,
                                      to_bits(state.since), state.hold], axis=1)
            parts = [outputs, trace.facts, trace.events.astype(dtype),
                     to_bits(trace.counters), to_bits(trace.status)]
            if rules:
                parts.append(trace.rules)
            return packed, jnp.concatenate([p.astype(dtype) if p.dtype != dtype else p
                                            for p in parts], axis=1)

        self._run = jax.jit(run)
        self._to_bits_host = _host_int_codec(dtype)

    def init_state(self):
        """The packed state of `Kernel.init_state(batch)`, on the device."""
        state = host_initial_state(self.kernel.static, self.batch, self.kernel.params, self.dtype)
        return jax.device_put(self.pack_state(state))

    def pack_state(self, state: State) -> np.ndarray:
        """A `Kernel.init_state`-style State as this tick's packed state (numpy)."""
        enc = self._to_bits_host[0]
        cols = [enc(np.asarray(state.counts, np.int32)), np.asarray(state.prev, self.dtype),
                enc(np.asarray(state.since, np.int32)), np.asarray(state.hold, self.dtype)]
        return np.concatenate(cols, axis=1).astype(self.dtype, copy=False)

    def unpack_state(self, packed) -> State:
        """The packed state as the State `Kernel.step` takes and returns (numpy arrays)."""
        packed, cols, dec = np.asarray(packed), self._state_cols, self._to_bits_host[1]
        return State(dec(packed[:, cols.counts]), packed[:, cols.prev],
                     dec(packed[:, cols.since]), packed[:, cols.hold])

    def _shape_error(self, shape) -> KernelInputError:
        if len(shape) != 2 or shape[1] != self._shape[1]:
            return self.kernel._shape_error(shape, f"tick({self.batch}): ", one_row=False)
        return input_error("tick-batch", f"tick({self.batch}) takes exactly {self.batch} rows; "
                                         f"got {shape[0]}", hint=f"use kernel.tick({shape[0]})")

    def ints(self, readout: np.ndarray, name: str) -> np.ndarray:
        """An int32 block of the readout ("counters" or "status")."""
        return self._to_bits_host[1](readout[:, self.columns[name]])

    def __call__(self, state, x):
        """(packed state, readout) of one tick. x: a (batch, n_inputs) numpy array in
        universe units, cast on the host to the kernel's dtype if it is not in it (as `step`
        casts); any other shape raises KernelInputError."""
        if x.shape != self._shape:
            raise self._shape_error(x.shape)
        if x.dtype != self.dtype:
            x = x.astype(self.dtype)
        state, readout = self._run(self._params, state, x)
        return state, np.asarray(readout)

    def warm(self) -> Tick:
        """Compile now (one tick on zeros, result dropped) rather than on the first call."""
        self(self.init_state(), np.zeros(self._shape, self.dtype))
        return self


def _sparse_step(plan: sparse.SparsePlan, dtype):
    """step's function on the sparse path: (params, state, x) -> (state, y, None). A
    batch above SPARSE_PIECE rows runs as calls of that many rows (the same bits per row)."""
    fn = sparse.make_fn(plan)
    params = jax.device_put(plan.arrays(dtype))

    def keep_faulted(x, y, hold):  # a faulted row keeps its state (semantics.md §1.1)
        return jnp.where(jnp.all(jnp.isfinite(x), axis=1)[:, None], y, hold)

    whole = jax.jit(lambda x, hold: (y := fn(params, x), keep_faulted(x, y, hold)))
    piece, hold_of = jax.jit(lambda x: fn(params, x)), jax.jit(keep_faulted)

    def run(_, state, x):
        n = x.shape[0]
        if n <= SPARSE_PIECE:
            y, hold = whole(x, state.hold)
        else:
            y = jnp.concatenate([piece(x[i:i + SPARSE_PIECE]) for i in range(0, n, SPARSE_PIECE)])
            hold = hold_of(x, y, state.hold)
        return state._replace(hold=hold), y, None

    return run


def _int_codec(dtype: np.dtype):
    """int32 <-> the kernel's float dtype, exactly: the bits for float32, the value for
    float64 (every int32 is a float64)."""
    if dtype.itemsize == 4:
        return (lambda a: jax.lax.bitcast_convert_type(a.astype(jnp.int32), dtype),
                lambda a: jax.lax.bitcast_convert_type(a, jnp.int32))
    return (lambda a: a.astype(dtype), lambda a: a.astype(jnp.int32))


def _host_int_codec(dtype: np.dtype):
    if dtype.itemsize == 4:  # a view of the same itemsize needs no copy, strided or not
        return (lambda a: np.asarray(a, np.int32).view(dtype), lambda a: a.view(np.int32))
    return (lambda a: np.asarray(a, dtype), lambda a: np.asarray(a).astype(np.int32))


CHUNK = 2048  # rows per slice of a large batch: keeps each slice's temporaries in cache
TILE = 16  # every batch is padded to a multiple of this many rows (see `chunked`)
# Rows per call of a large batch on the sparse path: one call over 10^6 rows streams its
# temporaries through memory; calls of 2^18 ran dig9 1.5x faster (benchmarks/README.md).
SPARSE_PIECE = 1 << 18


def _pad_rows(a, pad):
    return jnp.concatenate([a, jnp.zeros((pad,) + a.shape[1:], a.dtype)]) if pad else a


def _per_row(out, rows, grid):
    """Apply `rows` to every per-row array of a step's result and `grid` to the traced
    sets' grids (one per output, not per row)."""
    state, outputs, trace = out
    sets = trace.sets if trace is not None else None
    if sets is not None:
        trace = trace._replace(sets=None)
    state, outputs, trace = jax.tree.map(rows, (state, outputs, trace))
    if sets is not None:
        trace = trace._replace(sets={o: (rows(mu), grid(g)) for o, (mu, g) in sets.items()})
    return state, outputs, trace


def chunked(step, chunk: int, tile: int = TILE):
    """step over a batch padded with zero rows (ordinary finite rows, cut off afterwards)
    to a multiple of `tile`, and above `chunk` rows as lax.map over slices of `chunk` rows
    (measured ~3x faster at 10^6 rows on CPU: temporaries stay in cache). Padding means no
    row ever falls in a loop's scalar remainder, so a row gives the same bits alone or in
    any batch (XLA CPU would otherwise run the tail of a vectorised loop differently)."""

    def run(params, state, x):
        n = x.shape[0]
        width = chunk if n > chunk else max(1, -(-n // tile)) * tile  # an empty batch: one tile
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


def jit_step(static: Static, trace_sets: bool, chunk: int = CHUNK):
    return jax.jit(chunked(kernel_core.make_step(static, trace_sets), chunk))


def compile_ruleset(ruleset, dtype="float32", trace_sets=False, *, use_sparse=True) -> Kernel:
    """Lower a checked RuleSet (or take an IR) and build its jit-compiled kernel.

    Args:
        ruleset: a checked `dsl.ast.RuleSet` (from `digfuzz.load` / `digfuzz.parse`) or an IR.
        dtype: "float32" (default) or "float64" (needs JAX_ENABLE_X64=1); a numpy dtype works.
        trace_sets: also trace each output's aggregated set on its grid (`Trace.sets`).
        use_sparse: let `step` take the sparse path where the ruleset allows it
            (`kernel.evaluation` says which path and why); False keeps it dense.

    Returns:
        A Kernel: `kernel(x)` for named outputs, `kernel.step(state, x) -> (state, y)` the
        hot path, `kernel.step_traced(state, x) -> (state, y, trace)`, `init_state(N)`.
        Nothing is traced until the first call with a given batch shape.

    Raises:
        CompileError: an unsupported dtype ("bad-dtype"), float64 without x64
            ("x64-disabled"), or a ruleset that cannot be lowered (e.g. a fact cycle).
    """
    dtype = resolve_dtype(dtype)
    ir = ruleset if isinstance(ruleset, IR) else lower(ruleset)
    params = cast_params(ir.params, dtype)
    path = sparse.plan(ir) if use_sparse else sparse.NotSparse(SPARSE_OFF)
    return Kernel(ir, dtype, trace_sets, params, ir.static, jit_step(ir.static, trace_sets), path)


SPARSE_OFF = "compiled with use_sparse=False"
