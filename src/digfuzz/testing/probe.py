"""The probe: the user's ruleset compiled with a few read-outs added, so that one
`step` call gives, per row, the outputs *and* what the properties need to know.

For each property the probe adds Sugeno outputs on [0, 1] with one `constant(1)` term and
the `weighted_sum` defuzzifier: Σ w·1 clamped to [0, 1] is exactly the aggregated strength
of the rules concluding it, and 0 (the default) where none fires (docs/semantics.md §5.2):

- a premise P: a new rule `if P then READ is one` (so P is evaluated by the kernel itself,
  with the ruleset's operators, facts and counters, as a rule premise would be);
- an event E: a fact concluded by every rule concluding E (so it is E's level: facts and
  events fold alike) and a rule `if LEVEL then READ is one` (the kernel raises E where the
  level reaches its threshold; thresholds are <= 1);
- a counted rule R: a conclusion `READ is one` added to R, so READ is R's strength.

Adding conclusions changes no strength, and new outputs are read by no premise, so the
user's outputs, facts, events and counters are the same numbers (tests/testing checks it).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..contract import State
from ..dsl import ast


@dataclass
class Reads:
    """Column indices (into the probe's outputs) of one property's read-outs."""

    premise: int | None = None
    event: int | None = None
    rule: int | None = None


@dataclass
class ProbePlan:
    ruleset: ast.RuleSet  # the augmented ruleset
    reads: list[Reads] = field(default_factory=list)  # one per property, in order
    n_outputs: int = 0  # the user's outputs come first


def _fresh(base: str, taken: set[str]) -> str:
    name = base
    while name in taken:
        name = "_" + name
    taken.add(name)
    return name


def rule_index(ruleset: ast.RuleSet, ref) -> int:
    for i, r in enumerate(ruleset.rules):
        if (isinstance(ref, int) and r.number == ref) or (isinstance(ref, str) and r.name == ref):
            return i
    raise KeyError(ref)


def augment(ruleset: ast.RuleSet) -> ProbePlan:
    taken = {v.name for v in ruleset.inputs + ruleset.outputs} | \
        {d.name for d in ruleset.facts + ruleset.events + ruleset.counters}
    one = (ast.Term("one", "constant", (1.0,)),)
    extra_outputs: list[ast.OutputVar] = []
    extra_rules: list[ast.Rule] = []
    extra_facts: list[ast.FactDecl] = []
    add_to_rule: dict[int, list[ast.Conclusion]] = {}
    reads: list[Reads] = []
    n_out = len(ruleset.outputs)

    def new_output(kind: str, k: int) -> tuple[str, int]:
        name = _fresh(f"expect_{k}_{kind}", taken)
        extra_outputs.append(ast.OutputVar(name, ast.Range(0.0, 1.0), default=0.0,
                                           defuzzifier="weighted_sum", terms=one))
        return name, n_out + len(extra_outputs) - 1

    for k, e in enumerate(ruleset.expects):
        r = Reads()
        if e.premise is not None:
            name, r.premise = new_output("when", k)
            extra_rules.append(ast.Rule(e.premise, (ast.Conclusion(name, "one"),)))
        if e.kind in ("never", "after"):
            # A fact folds like the event (S_agg); READ reads it through one rule, since rules
            # sharing a Sugeno term add up (semantics.md §5.2).
            name, r.event = new_output("event", k)
            level = _fresh(f"expect_{k}_level", taken)
            extra_facts.append(ast.FactDecl(level))
            extra_rules.append(ast.Rule(ast.FactRef(level), (ast.Conclusion(name, "one"),)))
            for i, rule in enumerate(ruleset.rules):
                if any(c.target == e.target for c in rule.conclusions):
                    add_to_rule.setdefault(i, []).append(ast.Conclusion(level))
        if e.kind == "after":
            counter = next(c for c in ruleset.counters if c.name == e.counter)
            name, r.rule = new_output("rule", k)
            add_to_rule.setdefault(rule_index(ruleset, counter.rule), []).append(
                ast.Conclusion(name, "one"))
        reads.append(r)
    i = 0
    blocks = []
    for b in ruleset.blocks:
        rules = []
        for rule in b.rules:
            more = tuple(add_to_rule.get(i, ()))
            rules.append(dataclasses.replace(rule, conclusions=rule.conclusions + more)
                         if more else rule)
            i += 1
        blocks.append(dataclasses.replace(b, rules=tuple(rules)))
    if extra_rules:
        blocks.append(ast.Block(_fresh("expect_premises", {b.name for b in blocks}),
                                tuple(extra_rules)))
    augmented = dataclasses.replace(ruleset, outputs=ruleset.outputs + tuple(extra_outputs),
                                    facts=ruleset.facts + tuple(extra_facts),
                                    blocks=tuple(blocks), expects=())
    return ProbePlan(augmented, reads, n_out)


class Probe:
    """The augmented kernel and the evaluations the checks need, on (N, n_inputs) rows in
    universe units, with a state built from `counts` (N, n_counters) and `hold` (N, n_outputs
    of the user's) where given."""

    def __init__(self, ruleset: ast.RuleSet, dtype: str = "float32"):
        from ..compiler import compile_ruleset

        self.ruleset = ruleset
        self.plan = augment(ruleset)
        self.kernel = compile_ruleset(self.plan.ruleset, dtype=dtype)
        self.input_names = self.kernel.input_names
        self.output_names = self.kernel.output_names[: self.plan.n_outputs]
        self.counter_names = tuple(c.name for c in ruleset.counters)
        self._jvp = {}

    def state(self, n: int, counts=None, hold=None, prev=None, since=None):
        """A kernel State (numpy arrays) for n rows with the given parts set."""
        from ..compiler.kernel_core import SINCE_NONE

        state = State(*(np.array(v) for v in self.kernel.init_state(n)))  # writable copies
        if counts is not None and state.counts.shape[1]:
            state.counts[:] = counts
        if hold is not None and self.plan.n_outputs:
            state.hold[:, : self.plan.n_outputs] = hold
        if prev is not None:
            state.prev[:] = prev
        state.since[:] = SINCE_NONE if since is None else since
        return state

    def step(self, x, state):
        """(new state as numpy, outputs (N, n_all_outputs) as numpy float64). Batches are
        padded to a power of two (at least 8 rows) so that few batch shapes are compiled."""
        x = np.asarray(x)
        n = x.shape[0]
        size = _bucket(n)
        if size != n:
            x, state = _pad(x, state, size)
        new, y = self.kernel.step(state, x)
        new = type(new)(*(np.asarray(v)[:n] for v in new))
        return new, np.asarray(y, np.float64)[:n]

    def derivative(self, x, state, wrt: int, chunk: int = 16384):
        """d outputs / d x[:, wrt] per row (forward mode through the kernel's step), as
        (N, n_all_outputs) float64: one jitted call, lax.map over chunks of rows."""
        import jax
        import jax.numpy as jnp

        from ..compiler.kernel_core import make_step

        if wrt not in self._jvp:
            core = make_step(self.kernel.static)
            params = self.kernel.params

            def one(sx):
                st, xx = sx
                tangent = jnp.zeros_like(xx).at[:, wrt].set(1)
                return jax.jvp(lambda v: core(params, st, v)[1], (xx,), (tangent,))[1]

            def f(state, x, rows):
                split = lambda a: a.reshape((a.shape[0] // rows, rows) + a.shape[1:])  # noqa: E731
                dy = jax.lax.map(one, (jax.tree.map(split, state), split(x)))
                return dy.reshape((-1,) + dy.shape[2:])

            self._jvp[wrt] = jax.jit(f, static_argnums=2)
        x = np.asarray(x)
        n = x.shape[0]
        rows = min(chunk, _bucket(n))
        size = -(-n // rows) * rows
        size = _bucket(size) if size <= chunk else size
        x, state = _pad(x, state, size)
        dy = self._jvp[wrt](state, x.astype(np.dtype(self.kernel.dtype)), rows)
        return np.asarray(dy, np.float64)[:n]


def _bucket(n: int) -> int:
    return max(8, 1 << (max(n, 1) - 1).bit_length())


def _pad(x, state, size: int):
    """Rows repeated from the last one (or zeros for an empty batch) up to `size`."""
    n = x.shape[0]
    pad = size - n
    if pad <= 0:
        return x, state

    def grow(a):
        a = np.asarray(a)
        tail = np.repeat(a[-1:], pad, 0) if n else np.zeros((pad,) + a.shape[1:], a.dtype)
        return np.concatenate([a, tail])

    return grow(x), type(state)(*(grow(v) for v in state))


# --- what a property depends on ---------------------------------------------------------


def dependencies(ruleset: ast.RuleSet, e: ast.Expect) -> tuple[list[str], list[str]]:
    """(inputs, counters) that the property's premise, target (through the rules concluding
    it, their facts, recursively) and, for `after`, counted rule can depend on, in
    declaration order."""
    concluders: dict[str, list[ast.Rule]] = {}
    for rule in ruleset.rules:
        for c in rule.conclusions:
            concluders.setdefault(c.target, []).append(rule)
    inputs: set[str] = set()
    counters: set[str] = set()
    seen: set[str] = set()
    exprs: list = []

    def target(name: str) -> None:
        if name in seen:
            return
        seen.add(name)
        for rule in concluders.get(name, ()):
            exprs.append(rule.premise)
        out = next((o for o in ruleset.outputs if o.name == name), None)
        if out is not None and any(t.shape == "linear" for t in out.terms):
            inputs.update(v.name for v in ruleset.inputs)

    if e.premise is not None:
        exprs.append(e.premise)
    target(e.target)
    if e.kind == "after":
        counter = next(c for c in ruleset.counters if c.name == e.counter)
        exprs.append(ruleset.rules[rule_index(ruleset, counter.rule)].premise)
        if counter.reset is not None:
            exprs.append(counter.reset)
    while exprs:
        for node in ast.walk(exprs.pop()):
            if isinstance(node, ast.Is):
                inputs.add(node.var)
            elif isinstance(node, ast.CounterCmp):
                counters.add(node.counter)
            elif isinstance(node, ast.FactRef):
                target(node.name)
    if e.wrt is not None:
        inputs.add(e.wrt)
    return ([v.name for v in ruleset.inputs if v.name in inputs],
            [c.name for c in ruleset.counters if c.name in counters])


def counter_limits(ruleset: ast.RuleSet) -> dict[str, int]:
    """Per counter, one past the largest value any comparison of it names: counts 0..K
    decide every comparison (a count above K compares as K does)."""
    top = {c.name: 1 for c in ruleset.counters}
    exprs = [r.premise for r in ruleset.rules] + [c.reset for c in ruleset.counters if c.reset]
    exprs += [e.premise for e in ruleset.expects if e.premise is not None]
    for expr in exprs:
        for node in ast.walk(expr):
            if isinstance(node, ast.CounterCmp) and node.counter in top:
                top[node.counter] = max(top[node.counter], node.value + 1)
    for e in ruleset.expects:
        if e.kind == "after" and e.counter in top and e.count is not None:
            top[e.counter] = max(top[e.counter], e.count)
    return top
