"""A ruleset's public Signature (digfuzz.contract.signature), read off the checked AST
when it is lowered: ports with universes, scales, units and bindings; facts, events,
counters; role bindings; and the counter gates of each event (the give-up count).
"""

from __future__ import annotations

from ..contract.signature import Gate, Port, RoleBinding, Signature
from ..dsl import ast


def _port(v, binding) -> Port:
    scale = None if v.scale is None else (float(v.scale.lo), float(v.scale.hi))
    return Port(v.name, float(v.universe.lo), float(v.universe.hi), scale, v.unit, binding,
                v.description)


def _kinds(rs: ast.RuleSet) -> dict[str, str]:
    kinds = {f.name: "fact" for f in rs.facts}
    kinds.update({e.name: "event" for e in rs.events})
    kinds.update({c.name: "counter" for c in rs.counters})
    return kinds


def _required_counts(expr) -> list[tuple[str, int]]:
    """(counter, smallest count) that ``expr`` needs to hold: comparisons joined by ``and``
    (one under ``or`` or ``not`` is not required, so it gates nothing)."""
    if isinstance(expr, ast.CounterCmp):
        at_least = {">=": expr.value, "==": expr.value, ">": expr.value + 1}.get(expr.op)
        return [] if at_least is None else [(expr.counter, int(at_least))]
    if isinstance(expr, ast.And):
        return [g for operand in expr.operands for g in _required_counts(operand)]
    return []


def gates(rs: ast.RuleSet) -> tuple[Gate, ...]:
    """Per event and counter, the smallest count every rule raising the event requires
    (none if one of its rules does without)."""
    out = []
    for event in rs.events:
        raising = [r for r in rs.rules if any(c.target == event.name for c in r.conclusions)]
        if not raising:
            continue
        needs = [dict(_smallest(_required_counts(r.premise))) for r in raising]
        for counter in rs.counters:
            if all(counter.name in n for n in needs):
                out.append(Gate(event.name, counter.name, min(n[counter.name] for n in needs)))
    return tuple(out)


def _smallest(pairs):
    best: dict[str, int] = {}
    for name, value in pairs:
        best[name] = max(best.get(name, value), value)  # all must hold: the largest binds
    return best.items()


def signature_of(rs: ast.RuleSet) -> Signature:
    """The Signature of a checked (expanded) RuleSet."""
    kinds = _kinds(rs)
    return Signature(
        ruleset=rs.name, machine=None if rs.machine is None else rs.machine.name,
        inputs=tuple(_port(v, v.sensor) for v in rs.inputs),
        outputs=tuple(_port(v, v.drives) for v in rs.outputs),
        facts=tuple(f.name for f in rs.facts), events=tuple(e.name for e in rs.events),
        counters=tuple(c.name for c in rs.counters),
        roles=tuple(RoleBinding(r.role, r.target, kinds.get(r.target, "?")) for r in rs.roles),
        gates=gates(rs), source_sha256=rs.source_sha256)


def signature_of_ir(ir) -> Signature:
    """The signature an IR carries; for an IR made by hand (no AST behind it), one built
    from its names, universes and scales, with nothing bound."""
    if ir.signature is not None:
        return ir.signature
    p = ir.params

    def ports(names, lo, hi, scale, units):
        out = []
        for i, name in enumerate(names):
            s = scale[i] if len(scale) > i else (float("nan"), float("nan"))
            finite = all(x == x for x in s)  # NaN marks "no scale"
            out.append(Port(name, float(lo[i]), float(hi[i]),
                            (float(s[0]), float(s[1])) if finite else None,
                            units[i] if len(units) > i else None))
        return tuple(out)

    return Signature(ir.name, None,
                     ports(ir.input_names, p.in_lo, p.in_hi, ir.input_scale, ir.input_units),
                     ports(ir.output_names, p.out_lo, p.out_hi, ir.output_scale, ir.output_units),
                     tuple(ir.fact_names), tuple(ir.event_names), tuple(ir.counter_names))
