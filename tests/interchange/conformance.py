"""fuzzylite's example engines and their recorded outputs (the .fld files installed with
pyfuzzylite, read where pip put them, never copied here) against digfuzz's import of the
same engine. `python -m tests.interchange.conformance` prints the table of
docs/interchange.md."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from digfuzz.compiler.status import NO_RULE_FIRED

# |digfuzz - fuzzylite| allowed on one output value, as a fraction of the output's range:
# fuzzylite integrates on 1000 midpoints, digfuzz in closed form (piecewise-linear sets);
# the midpoint rule errs only in the cells holding a kink of the set, by at most
# h^2 |slope jump| / 8 each (h = range / 1000), which moves a centroid far less than 1e-4 of
# the range; the maxima defuzzifiers may be half a cell (5e-4 of the range) apart; the
# recorded values have 9 decimals. Sugeno outputs are closed form on both sides.
MAMDANI_BOUND = 5e-4
SUGENO_BOUND = 1e-8  # of max(1, |value|): the 9 printed decimals and float rounding


@dataclass(frozen=True)
class Outcome:
    example: str  # path under fuzzylite/examples, without .fll
    rows: int
    max_diff: float | None  # over every compared value (None: not imported)
    verdict: str  # "match", "unsupported: ...", "mismatch: ..."


# What a refusal of the checker means in the table (the importer's own name the construct).
CHECKER_REFUSALS = {
    "output-in-premise": "an output read by a rule (a chained engine)",
    "term-outside-universe": "a term wholly outside its variable's range",
    "empty-universe": "an empty range",
}


def construct(d) -> str:
    if d.hint and d.hint.startswith("unsupported: "):
        what = d.hint[len("unsupported: "):]
    else:
        what = CHECKER_REFUSALS.get(d.code, d.message)
    return f"{what} (line {d.span.line})"


def examples_dir() -> Path | None:
    try:
        import fuzzylite
    except ImportError:
        return None
    return Path(fuzzylite.__file__).parent / "examples"


def read_fld(path: Path) -> tuple[list[str], np.ndarray]:
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    names = lines[0].split()
    rows = np.array([[float(v) for v in ln.split()] for ln in lines[1:]], dtype=np.float64)
    return names, rows.reshape(-1, len(names))


def evaluate(example: Path):
    """(imported ruleset, fld names, rows, digfuzz outputs (N, n_out), status (N, n_out))."""
    from digfuzz.compiler import compile_ruleset
    from digfuzz.interchange import import_file

    imported = import_file(example)
    rs = imported.ruleset
    names, rows = read_fld(example.with_suffix(".fld"))
    n_in = len(rs.inputs)
    kernel = compile_ruleset(rs, dtype="float64")
    x = np.ascontiguousarray(rows[:, :n_in])
    if held(rs):
        out, status = replay(kernel, rs, x)
        return rs, names, rows, out, status
    _, y, trace = kernel.step_traced(kernel.init_state(len(x)), x)
    y = kernel.named(y)
    out = np.stack([np.asarray(y[v.name]) for v in rs.outputs], axis=1)
    return rs, names, rows, out, np.asarray(trace.status)


def held(rs) -> bool:
    from digfuzz.dsl import ast

    return any(v.default == ast.HOLD for v in rs.outputs)


def replay(kernel, rs, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rows one tick each, state carried, as fuzzylite evaluated its file: a held output
    (lock-previous) keeps the previous row's value where no rule fires. The held values start
    at NaN, fuzzylite's value before its first row (digfuzz's hold starts at the midpoint)."""
    state = kernel.init_state(1)
    state = state._replace(hold=np.full(np.shape(state.hold), np.nan))
    out, status = [], []
    for row in x:
        state, y, trace = kernel.step_traced(state, row[None, :])
        y = kernel.named(y)
        out.append([float(np.asarray(y[v.name])[0]) for v in rs.outputs])
        status.append(np.asarray(trace.status)[0])
    return np.asarray(out, np.float64), np.asarray(status)


def compare(example: Path, root: Path) -> Outcome:
    from digfuzz.errors import DslError
    from digfuzz.interchange.build import is_sugeno

    label = str(example.relative_to(root).with_suffix(""))
    try:
        rs, _, rows, out, status = evaluate(example)
    except DslError as err:
        return Outcome(label, 0, None, "unsupported: " + construct(err.first))
    n_in = len(rs.inputs)
    worst, why = 0.0, []
    for k, var in enumerate(rs.outputs):
        want = rows[:, n_in + k]
        nan = np.isnan(want)
        # no value: no rule fired (a held output carries a value on) or a NaN formula value
        none = np.isnan(out[:, k]) if var.default == "hold" else \
            ((status[:, k] & NO_RULE_FIRED) != 0) | np.isnan(out[:, k])
        if np.any(nan != none):
            why.append(f"{var.name}: fuzzylite's nan and digfuzz's no value disagree on "
                       f"{int(np.sum(nan != none))} rows")
        if var.default == "nan" and np.any(nan != np.isnan(out[:, k])):
            why.append(f"{var.name}: fuzzylite's nan and digfuzz's nan disagree on "
                       f"{int(np.sum(nan != np.isnan(out[:, k])))} rows")
        both = ~nan & ~none
        if not np.any(both):
            continue
        got, ref = out[both, k], want[both]
        # fuzzylite writes inf where a Tsukamoto inverse is unbounded: equal infinities agree,
        # any other non-finite difference counts as infinitely far
        diff = np.where(np.isinf(ref) & (got == ref), 0.0, np.abs(got - ref))
        diff = np.where(np.isnan(diff), np.inf, diff)
        if is_sugeno(var.terms):
            allowed = SUGENO_BOUND * np.maximum(1.0, np.abs(want[both]))
        else:
            allowed = MAMDANI_BOUND * (var.universe.hi - var.universe.lo)
        worst = max(worst, float(np.max(diff)))
        if np.any(diff > allowed):
            why.append(f"{var.name}: {int(np.sum(diff > allowed))} rows past the bound")
    return Outcome(label, len(rows), worst, "match" if not why else "mismatch: " + "; ".join(why))


def outcomes() -> list[Outcome]:
    root = examples_dir()
    assert root is not None, "pyfuzzylite is not installed"
    return [compare(p, root) for p in sorted(root.rglob("*.fll"))]


def markdown(results: list[Outcome]) -> str:
    lines = ["| example | rows | max difference | verdict |", "|---|---|---|---|"]
    for o in results:
        diff = "—" if o.max_diff is None else f"{o.max_diff:.2e}"
        rows = "—" if o.max_diff is None else str(o.rows)
        lines.append(f"| {o.example} | {rows} | {diff} | {o.verdict} |")
    return "\n".join(lines)


if __name__ == "__main__":
    import jax

    jax.config.update("jax_enable_x64", True)
    print(markdown(outcomes()))
