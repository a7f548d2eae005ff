"""When the sparse path applies: `plan(ir) -> SparsePlan | NotSparse`, decided once at
compile time from the IR's structure and numbers."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..static import EXACT
from .inputs import InputPartition, input_partitions
from .outputs import OutputCell, output_cells, term_coefficients
from .rules import NO_RULE, OutputTable, output_table, premise_terms

CONJUNCTIONS = ("min", "product")  # `and` operators the corners' strengths fold with


@dataclass(frozen=True)
class NotSparse:
    """Why a ruleset stays on the dense kernel."""

    reason: str


class PartitionArrays(NamedTuple):
    """One partitioned input's numbers."""

    trapezoids: np.ndarray  # (n_terms, 4) each term's trapezoid corners
    bounds: np.ndarray  # (n_pairs - 1,) switch points between pairs of active terms
    peaks: np.ndarray | None  # (n_terms,) Ruspini triangles' peaks; None: terms in order


class OutputArrays(NamedTuple):
    """One output's numbers."""

    table: np.ndarray | None  # int32 packed conclusion codes; None: no rule concludes it
    area: np.ndarray  # (n_terms, 2) the area's polynomial in a term's strength, per term
    moment: np.ndarray  # (n_terms, 3) the moment's, per term
    overlap: np.ndarray  # (n_overlaps, 2) area and moment of each meeting of two ramps


class SparseArrays(NamedTuple):
    """The parameter pytree of `make_fn(plan)`'s function (`SparsePlan.arrays`)."""

    in_lo: np.ndarray  # (n_inputs,) universes
    in_hi: np.ndarray
    out_lo: np.ndarray  # (n_outputs,)
    out_hi: np.ndarray
    out_default: np.ndarray  # (n_outputs,) the value when no rule fires
    partitions: tuple[PartitionArrays, ...]  # in SparsePlan.partitions' order
    outputs: tuple[OutputArrays, ...]  # in SparsePlan.outputs' order


@dataclass(frozen=True, eq=False)
class SparseOutput:
    index: int
    name: str
    table: OutputTable | None  # None: no rule concludes it (it never fires)
    cells: tuple[OutputCell, ...]
    nan_default: bool
    n_terms: int

    @property
    def overlaps(self) -> tuple[tuple[int, int], ...]:
        """(falling, rising) terms of each cell where two ramps meet."""
        return term_coefficients(self.cells, self.n_terms)[3]


@dataclass(frozen=True, eq=False)
class SparsePlan:
    """What the sparse evaluation needs: partitions of the inputs the rules read, one rule
    table and one list of closed-form cells per output, and the numbers (float64; cast by
    `arrays(dtype)`)."""

    n_inputs: int
    conjunction: str
    partitions: tuple[InputPartition, ...]
    outputs: tuple[SparseOutput, ...]
    in_lo: tuple[float, ...]
    in_hi: tuple[float, ...]
    out_lo: tuple[float, ...]
    out_hi: tuple[float, ...]
    out_default: tuple[float, ...]

    def arrays(self, dtype) -> SparseArrays:
        """The parameter pytree of `make_fn(plan)`'s function, in `dtype` (tables int32)."""
        f = lambda v: np.asarray(v, dtype=dtype)
        partitions = tuple(
            PartitionArrays(f(part.trapezoids).reshape(-1, 4), f(part.bounds).reshape(-1),
                            None if part.peaks is None else f(part.peaks))
            for part in self.partitions)
        outputs = []
        for out in self.outputs:
            area, moment, overlap, _ = term_coefficients(out.cells, out.n_terms)
            table = out.table.words if out.table is not None else None
            outputs.append(OutputArrays(table, f(area), f(moment), f(overlap)))
        return SparseArrays(f(self.in_lo), f(self.in_hi), f(self.out_lo), f(self.out_hi),
                            f(self.out_default), partitions, tuple(outputs))

    def describe(self) -> str:
        """One line per input and output, for `explain --stage ir`."""
        lines = [(f"sparse: {len(self.partitions)} partitioned inputs, {len(self.outputs)} "
                  f"outputs, and = {self.conjunction}")]
        for part in self.partitions:
            kind = "Ruspini triangles" if part.peaks is not None else "terms in order"
            lines.append(f"  input {part.name}: {len(part.terms)} {kind}, {part.n_pairs} pairs")
        for out in self.outputs:
            if out.table is None:
                lines.append(f"  output {out.name}: no rules (never fires)")
                continue
            t = out.table
            names = " x ".join(self.partitions[self._slot(v)].name for v in t.inputs)
            lines.append(f"  output {out.name}: {t.n_rules} rules as a table over {names} "
                         f"({len(t.words)} pair cells, {t.n_corners} corners x {t.slots} "
                         f"slot(s)), {len(out.cells)} closed-form cells")
        return "\n".join(lines)

    def _slot(self, var: int) -> int:
        return next(k for k, p in enumerate(self.partitions) if p.var == var)


def _operator_problem(ops) -> str | None:
    if ops.conjunction not in CONJUNCTIONS:
        return f"operator and = {ops.conjunction} (the sparse path folds min or product)"
    if ops.implication != "min":
        return f"implication = {ops.implication} (the sparse path integrates min)"
    if ops.aggregation != "max":
        return f"aggregation = {ops.aggregation} (the sparse path integrates max)"
    return None


def _state_problem(ir) -> str | None:
    st = ir.static
    for what, names in (("fact", ir.fact_names), ("event", ir.event_names),
                        ("counter", ir.counter_names)):
        if names:
            return f"the ruleset has {what}s ({', '.join(names)})"
    if np.any(ir.params.weights != 1):
        return "a rule has a weight other than 1"
    if st.hedged_rows:
        return "a conclusion has hedges"
    for block in st.activations:
        return f"a block has activation {block.method} (rule " \
            f"{ir.rule_labels[block.rules[0]]})" if block.rules \
            else f"a block has activation {block.method}"
    for o, out in enumerate(st.outputs):
        name = ir.output_names[o]
        if out.kind != EXACT:
            return f"output {name!r} is a {out.kind} output (the sparse path is closed-form Mamdani)"
        if out.defuzzifier != "centroid":
            return f"output {name!r} uses {out.defuzzifier} (the sparse path computes centroids)"
        if out.hold:
            return f"output {name!r} has default hold (state)"
        if out.n_terms >= NO_RULE:
            return f"output {name!r} has {out.n_terms} terms (at most {NO_RULE - 1})"
    return None


def _rules(ir) -> list[dict[int, int]] | str:
    """Per rule, input -> input term id, or why a premise is not a plain conjunction."""
    var_of = {t: v for g in ir.static.in_groups for t, v in zip(g.terms, g.inputs)}
    found = []
    for r in range(ir.n_rules):
        terms = premise_terms(ir.static.premises[r])
        label = ir.rule_labels[r]
        if isinstance(terms, str):
            return f"rule {label} has {terms} in its premise"
        premise: dict[int, int] = {}
        for t in terms:
            v = var_of[t]
            if v in premise:
                return f"rule {label} reads input {ir.input_names[v]!r} twice"
            premise[v] = t
        found.append(premise)
    return found


def plan(ir) -> SparsePlan | NotSparse:
    """The sparse plan of an IR, or the reason it stays dense."""
    problem = _operator_problem(ir.static.ops) or _state_problem(ir)
    if problem:
        return NotSparse(problem)
    premises = _rules(ir)
    if isinstance(premises, str):
        return NotSparse(premises)
    used = sorted({v for premise in premises for v in premise})
    parts = input_partitions(ir, used)
    if isinstance(parts, str):
        return NotSparse(parts)
    ranks = {v: {t: k for k, t in enumerate(p.terms)} for v, p in parts.items()}
    pairs = {v: p.n_pairs for v, p in parts.items()}
    outputs = []
    p = ir.params
    for o, out in enumerate(ir.static.outputs):
        name = ir.output_names[o]
        rules = [({v: ranks[v][t] for v, t in premises[r].items()}, term)
                 for r, term in out.conclusions]
        table = output_table(o, rules, pairs, name) if rules else None
        if isinstance(table, str):
            return NotSparse(table)
        op = p.outputs[o]
        cells = output_cells(op.xs, op.ys, op.yl, op.yr, float(p.out_lo[o]), float(p.out_hi[o]),
                             ir.output_term_names[o])
        if isinstance(cells, str):
            return NotSparse(f"output {name!r}: {cells}")
        outputs.append(SparseOutput(o, name, table, cells, out.nan, out.n_terms))
    return SparsePlan(
        ir.n_inputs, ir.static.ops.conjunction, tuple(parts[v] for v in used), tuple(outputs),
        *(tuple(float(v) for v in values) for values in (p.in_lo, p.in_hi, p.out_lo, p.out_hi,
                                                         p.out_default)))
