"""Readable dumps of the compiled stages, for `digfuzz explain --stage ir|jaxpr`."""

from __future__ import annotations

import jax
import numpy as np

from . import sparse
from .ir import IR
from .lower import lower
from .param_names import named_tables
from .static import EXACT, And, CounterCmp, FactIs, Is, IsAny, Not, transform


def _ir(ruleset_or_ir) -> IR:
    return ruleset_or_ir if isinstance(ruleset_or_ir, IR) else lower(ruleset_or_ir)


def _premise_text(premise, ir: IR) -> str:
    def text(node, parts):
        if isinstance(node, Is):
            hedges = "".join(f"{h} " for h in node.hedges)
            return f"{hedges}mu[{node.term}:{ir.input_term_names[node.term]}]"
        if isinstance(node, IsAny):
            return "".join(f"{h} " for h in node.hedges) + "1"
        if isinstance(node, FactIs):
            return f"fact[{node.fact}:{ir.fact_names[node.fact]}]"
        if isinstance(node, CounterCmp):
            return f"(count[{node.counter}:{ir.counter_names[node.counter]}] {node.op} {node.value})"
        if isinstance(node, Not):
            return f"not {parts[0]}"
        return "(" + (" and " if isinstance(node, And) else " or ").join(parts) + ")"

    return transform(premise, text)


def _table(name: str, arr) -> str:
    body = np.array2string(np.asarray(arr), precision=6, separator=", ", threshold=60)
    return f"  {name} {tuple(np.shape(arr))} = {body}"


def _rearm_gap_text(ir: IR, c: int) -> str:
    """Counter c's re-arm level and gap, always printed."""
    p = ir.params
    repeat = int(p.counter_repeat[c])
    again = f" repeat {repeat} ticks" if repeat else ""
    return f" rearm below {float(p.counter_rearm[c]):g} gap {int(p.counter_gap[c])} ticks{again}"


def ir_text(ruleset_or_ir) -> str:
    """The IR: operators, tables, the premise program in topological order, outputs."""
    ir = _ir(ruleset_or_ir)
    st = ir.static
    ops = st.ops
    operators = (f"operators and={ops.conjunction} or={ops.disjunction} "
                 f"implication={ops.implication} aggregation={ops.aggregation}")
    lines = [f"ir {ir.name!r}", operators,
             f"inputs {list(ir.input_names)}", f"outputs {list(ir.output_names)}", "input terms:"]
    for g, group in enumerate(st.in_groups):
        lines.append(f"  group {g} {group.shape}: terms {list(group.terms)} of inputs "
                     f"{list(group.inputs)}")
        lines.append(_table(f"in_terms[{g}]", ir.params.in_terms[g]))
    lines.append(f"rules (topological order {list(st.order)}):")
    for level, rule_ids in enumerate(st.levels):
        for r in rule_ids:
            w = float(ir.params.weights[r])
            lines.append(f"  L{level} r{r} [{ir.rule_labels[r]}] w={w:g}: "
                         f"{_premise_text(st.premises[r], ir)}")
        if st.facts_after[level]:
            lines.append(f"  -> facts ready: {list(st.facts_after[level])}")
    for k, block in enumerate(st.activations):
        thr = float(ir.params.activation_thr[k])
        lines.append(f"activation {block.method} of rules {list(block.rules)}: count "
                     f"{block.count}, threshold {thr:g}"
                     + (f" ({block.comparison})" if block.method == "threshold" else ""))
    n_rules = st.n_rules
    for k, row in enumerate(st.hedged_rows):
        lines.append(f"conclusion row {n_rules + k} = {' '.join(row.hedges)} r{row.rule}")
    for f, rules in enumerate(st.fact_rules):
        lines.append(f"fact {f} {ir.fact_names[f]!r} <- rules {list(rules)}")
    for e, rules in enumerate(st.event_rules):
        lines.append(f"event {e} {ir.event_names[e]!r} <- rules {list(rules)} "
                     f"threshold {float(ir.params.event_thr[e]):g}")
    for c, counter in enumerate(st.counters):
        reset_text = "never" if counter.reset is None else _premise_text(counter.reset, ir)
        lines.append(f"counter {c} {ir.counter_names[c]!r} counts r{counter.rule} above "
                     f"{float(ir.params.counter_thr[c]):g}{_rearm_gap_text(ir, c)}, "
                     f"reset when {reset_text}")
    for o, out in enumerate(st.outputs):
        default = "nan" if out.nan else f"{float(ir.params.out_default[o]):g}"
        lines.append(f"output {o} {ir.output_names[o]!r}: {out.kind} {out.defuzzifier} "
                     f"hold={out.hold} default={default} aggregation={out.aggregation} "
                     f"terms {list(ir.output_term_names[o])}")
        lines.append(f"  conclusions (rule or conclusion row, term) "
                     f"{[list(c) for c in out.conclusions]}")
        if out.kind == EXACT:
            lines.append(f"  crossing pairs {[list(p) for p in out.pairs]}")
            if out.cells is not None:
                lines.append(f"  fast path: {len(out.cells.lo)} cells of "
                             f"{len(out.cells.terms[0])} slot(s)"
                             f"{', monotone' if out.cells.monotone else ''}")
        for g, group in enumerate(out.groups):
            lines.append(f"  group {g} {group.shape}: terms {list(group.terms)}")
        for f in out.formulas:
            lines.append(f"  term {f.term} formula {f.tree}")
        for key, table in named_tables(ir.params.outputs[o]):
            lines.append(_table(f"outputs[{o}].{key}", table))
    path = sparse.plan(ir)  # what Kernel.step runs (docs/semantics.md §10)
    lines.append(path.describe() if isinstance(path, sparse.SparsePlan)
                 else f"step: dense ({path.reason})")
    return "\n".join(lines)


def jaxpr_text(ruleset_or_ir, batch: int = 2, dtype: str = "float32") -> str:
    """`jax.make_jaxpr` of one kernel step for a small batch."""
    from .kernel import compile_ruleset

    kernel = compile_ruleset(_ir(ruleset_or_ir), dtype=dtype)
    x = np.zeros((batch, len(kernel.input_names)), dtype=dtype)
    step = jax.make_jaxpr(kernel._step.__wrapped__ if hasattr(kernel._step, "__wrapped__")
                          else kernel._step)
    return str(step(kernel.params, kernel.init_state(batch), x))


def signature_text(ruleset_or_ir) -> str:
    """The kernel's public Signature (contract.Signature.describe)."""
    from .signature import signature_of_ir

    return signature_of_ir(_ir(ruleset_or_ir)).describe()
