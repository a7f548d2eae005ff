"""A compiled kernel's public signature: what it reads, what it yields, which machine it
is written for and what its parts mean to a controller. One frozen value, carried alike
by a compiled ``Kernel``, a standalone module (``digfuzz compile -o``) and an export
artifact, as JSON in the latter two; ``digfuzz explain --stage signature`` prints it.

The runtime builds a controller from a Signature and a machine profile only, so anything
that is ``KernelLike`` (a signature, ``init_state`` and ``step``) can drive the machine.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from typing import Any, Protocol, runtime_checkable

from . import units

FORMAT = 1  # bump when the JSON layout changes; from_json refuses other versions


@dataclass(frozen=True)
class Port:
    """One input or output: universe [lo, hi]; ``scale`` (s0, s1) in ``unit`` mapped onto
    it (None: the universe is the physical value); ``binding``: the profile signal an input
    reads or the channel an output drives (None: unbound)."""

    name: str
    lo: float
    hi: float
    scale: tuple[float, float] | None = None
    unit: str | None = None
    binding: str | None = None
    description: str | None = None

    def to_universe(self, x):
        """A physical value in SI onto the universe (clamping is the kernel's job)."""
        x = x / units.si_factor(self.unit)
        if self.scale is None:
            return x
        s0, s1 = self.scale
        return self.lo + (x - s0) * (self.hi - self.lo) / (s1 - s0)

    def to_physical(self, u, gain: float = 1.0):
        """An output in SI: through its scale and unit, or universe x ``gain`` without one."""
        if self.scale is None:
            return u * gain
        s0, s1 = self.scale
        return (s0 + (u - self.lo) * (s1 - s0) / (self.hi - self.lo)) * units.si_factor(self.unit)


@dataclass(frozen=True)
class RoleBinding:
    """``role give_up = return_to_start``: the profile's role and the ruleset part bound to
    it, with that part's kind (fact, event or counter)."""

    role: str
    target: str
    kind: str


@dataclass(frozen=True)
class Gate:
    """Event ``event`` can only be raised by rules whose premise requires
    ``counter >= at_least`` (read off the rules by the compiler): the give-up count."""

    event: str
    counter: str
    at_least: int


@dataclass(frozen=True)
class Signature:
    ruleset: str
    machine: str | None
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    facts: tuple[str, ...] = ()
    events: tuple[str, ...] = ()
    counters: tuple[str, ...] = ()
    roles: tuple[RoleBinding, ...] = ()
    gates: tuple[Gate, ...] = ()
    source_sha256: str | None = None

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.inputs)

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.outputs)

    def role(self, name: str) -> RoleBinding | None:
        return next((r for r in self.roles if r.role == name), None)

    def gate(self, event: str, counter: str) -> int | None:
        """The smallest count at which ``event`` can be raised, if its rules gate it on
        ``counter``."""
        found = [g.at_least for g in self.gates if g.event == event and g.counter == counter]
        return min(found) if found else None

    def to_json(self) -> str:
        return json.dumps({"format": FORMAT, **asdict(self)}, ensure_ascii=True, sort_keys=True)

    @classmethod
    def from_json(cls, text: str | dict) -> Signature:
        d = json.loads(text) if isinstance(text, str) else dict(text)
        if d.get("format") != FORMAT:
            raise ValueError(f"signature format {d.get('format')!r}, this digfuzz reads {FORMAT}")

        def port(p):
            scale = p.get("scale")
            return Port(p["name"], float(p["lo"]), float(p["hi"]),
                        None if scale is None else (float(scale[0]), float(scale[1])),
                        p.get("unit"), p.get("binding"), p.get("description"))

        return cls(d["ruleset"], d.get("machine"), tuple(map(port, d["inputs"])),
                   tuple(map(port, d["outputs"])), tuple(d.get("facts", ())),
                   tuple(d.get("events", ())), tuple(d.get("counters", ())),
                   tuple(RoleBinding(**r) for r in d.get("roles", ())),
                   tuple(Gate(**g) for g in d.get("gates", ())), d.get("source_sha256"))

    def describe(self) -> str:
        """The signature as text, one line per part (``explain --stage signature``)."""
        lines = [f"ruleset {self.ruleset}" + (f" for machine {self.machine}" if self.machine else ""),
                 f"source sha256 {self.source_sha256 or '-'}"]

        def port_line(kind, p):
            scale = "" if p.scale is None else f" from [{p.scale[0]:g}, {p.scale[1]:g}] {p.unit or ''}".rstrip()
            bind = "" if p.binding is None else (" sensor " if kind == "input" else " drives ") + p.binding
            return f"{kind} {p.name} in [{p.lo:g}, {p.hi:g}]{scale}{bind}"

        lines += [port_line("input", p) for p in self.inputs]
        lines += [port_line("output", p) for p in self.outputs]
        lines += [f"fact {n}" for n in self.facts] + [f"event {n}" for n in self.events]
        lines += [f"counter {n}" for n in self.counters]
        lines += [f"role {r.role} = {r.target} ({r.kind})" for r in self.roles]
        lines += [f"gate {g.event} when {g.counter} >= {g.at_least}" for g in self.gates]
        return "\n".join(lines)


@runtime_checkable
class KernelLike(Protocol):
    """What the runtime needs of a kernel: its signature, a batched initial state and one
    step, in the one convention of every kernel form (a compiled Kernel, a standalone
    module, a loaded export): ``step(state, x) -> (state, y)`` and ``step_traced(state, x)
    -> (state, y, trace)`` take (N, n_inputs) universe values in signature order and give y
    (N, n_outputs) in signature order, state and trace the State and Trace of
    kernel_state."""

    signature: Signature

    def init_state(self, batch: int) -> Any: ...

    def step(self, state: Any, x: Any) -> tuple[Any, Any]: ...

    def step_traced(self, state: Any, x: Any) -> tuple[Any, Any, Any]: ...
