"""Readable dumps of the compiled stages, for `digfuzz explain --stage ir|jaxpr`."""

from __future__ import annotations

import jax
import numpy as np

from . import sparse
from .ir import IR
from .lower import lower


def _ir(ruleset_or_ir) -> IR:
    return ruleset_or_ir if isinstance(ruleset_or_ir, IR) else lower(ruleset_or_ir)


def _expr_text(expr, ir: IR) -> str:
    kind = expr[0]
    if kind == "is":
        hedges = "".join(f"{h} " for h in expr[2])
        return f"{hedges}mu[{expr[1]}:{ir.input_term_names[expr[1]]}]"
    if kind == "any":
        return "".join(f"{h} " for h in expr[1]) + "1"
    if kind == "fact":
        return f"fact[{expr[1]}:{ir.fact_names[expr[1]]}]"
    if kind == "cmp":
        return f"(count[{expr[1]}:{ir.counter_names[expr[1]]}] {expr[2]} {expr[3]})"
    if kind == "not":
        return f"not {_expr_text(expr[1], ir)}"
    return "(" + f" {kind} ".join(_expr_text(e, ir) for e in expr[1]) + ")"


def _table(name: str, arr) -> str:
    body = np.array2string(np.asarray(arr), precision=6, separator=", ", threshold=60)
    return f"  {name} {tuple(np.shape(arr))} = {body}"


def _rearm_gap_text(ir: IR, c: int) -> str:
    """Counter c's re-arm level and gap, always printed."""
    p = ir.params
    repeat = int(p["counter_repeat"][c])
    again = f" repeat {repeat} ticks" if repeat else ""
    return f" rearm below {float(p['counter_rearm'][c]):g} gap {int(p['counter_gap'][c])} ticks{again}"


def ir_text(ruleset_or_ir) -> str:
    """The IR: operators, tables, the premise program in topological order, outputs."""
    ir = _ir(ruleset_or_ir)
    st = ir.static
    lines = [f"ir {ir.name!r}", f"operators {st['ops']}",
             f"inputs {list(ir.input_names)}", f"outputs {list(ir.output_names)}", "input terms:"]
    for g, (shape, ids, var_ids) in enumerate(st["in_groups"]):
        lines.append(f"  group {g} {shape}: terms {ids} of inputs {var_ids}")
        lines.append(_table(f"in_p{g}", ir.params[f"in_p{g}"]))
    lines.append(f"rules (topological order {st['order']}):")
    for level, rule_ids in enumerate(st["levels"]):
        for r in rule_ids:
            w = float(ir.params["weights"][r])
            lines.append(f"  L{level} r{r} [{ir.rule_labels[r]}] w={w:g}: "
                         f"{_expr_text(st['exprs'][r], ir)}")
        if st["facts_after"][level]:
            lines.append(f"  -> facts ready: {st['facts_after'][level]}")
    for k, (method, ids, count, compare) in enumerate(st.get("activations", ())):
        thr = float(ir.params["activation_thr"][k])
        lines.append(f"activation {method} of rules {ids}: count {count}, threshold {thr:g}"
                     + (f" ({compare})" if method == "threshold" else ""))
    n_rules = st["n_rules"]
    for k, (rule, hedges) in enumerate(st.get("concl_rows", ())):
        lines.append(f"conclusion row {n_rules + k} = {' '.join(hedges)} r{rule}")
    for f, rules in enumerate(st["fact_rules"]):
        lines.append(f"fact {f} {ir.fact_names[f]!r} <- rules {rules}")
    for e, rules in enumerate(st["event_rules"]):
        lines.append(f"event {e} {ir.event_names[e]!r} <- rules {rules} "
                     f"threshold {float(ir.params['event_thr'][e]):g}")
    for c, (rule, reset) in enumerate(st["counters"]):
        reset_text = _expr_text(st["exprs"][reset], ir) if reset >= 0 else "never"
        lines.append(f"counter {c} {ir.counter_names[c]!r} counts r{rule} above "
                     f"{float(ir.params['counter_thr'][c]):g}{_rearm_gap_text(ir, c)}, "
                     f"reset when {reset_text}")
    for o, out in enumerate(st["outputs"]):
        lines.append(f"output {o} {ir.output_names[o]!r}: {out['kind']} {out['defuzzifier']} "
                     f"hold={out['hold']} default={float(ir.params['out_default'][o]):g} "
                     f"terms {list(ir.output_term_names[o])}")
        lines.append(f"  conclusions (rule or conclusion row, term) {out['conclusions']}")
        if out["kind"] == "exact":
            lines.append(f"  crossing pairs {out['pairs']}")
        for key in sorted(k for k in ir.params if k.startswith(f"o{o}_")):
            lines.append(_table(key, ir.params[key]))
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
