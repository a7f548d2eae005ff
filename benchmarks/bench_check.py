"""How long `check` and `compile`'s lowering take on large generated rulesets.

    .venv/bin/python benchmarks/bench_check.py              # every case, best of 3
    .venv/bin/python benchmarks/bench_check.py --cases labels table --repeat 1

Cases (each a generated .fz file, parsed once; then timed):
  labels   20 000 labels in one uniform term set on one input; 10 000 rules, each OR-ing 2
  outputs  the same, and the output uses the set too: each rule concludes 2 of its 20 000 labels
  table    10 000 rules over 10 inputs x 7 uniform labels, `a is A and b is B then y is C`,
           4 outputs (a dig9 rule table scaled up)
  chain    a chain of 1500 facts (f1 from f0, f2 from f1, ...)
  wide_or  one rule OR-ing 36 000 labels (also its tracemalloc peak)
  unused   2000 unused labels (the bytes `digfuzz check` prints)

Timed: `check` is `digfuzz.dsl.check` (the checker pass, parsing excluded); `lower` is
`digfuzz.compiler.lower` (what `digfuzz compile --format module` does besides parsing and
writing the file); `explain ir` is `digfuzz.compiler.inspect.ir_text`. Parsing is shown
apart. CPU seconds of this process (time.process_time), the best of --repeat runs: on
the shared 2-core machine they vary less than wall time. Budgets (docs/language.md §6):
check <= 1 s and lower <= 2 s per 10^4 rules.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

from digfuzz.compiler import lower
from digfuzz.compiler.inspect import ir_text
from digfuzz.dsl import check
from digfuzz.dsl.loader import load_unchecked


def labels_file(n_labels=20_000, per_rule=2, outputs=False) -> str:
    labels = " ".join(f"t{i}" for i in range(n_labels))
    out = "uses big" if outputs else "{ M = triangle(0, 0.5, 1) }"
    lines = ["ruleset labels", f"terms big = uniform {labels}", "input x in [0, 1] uses big",
             f"output y in [0, 1] default 0 {out}", "block b {"]
    for r in range(0, n_labels, per_rule):
        ids = range(r, min(n_labels, r + per_rule))
        then = " and ".join(f"y is t{i}" for i in ids) if outputs else "y is M"
        lines.append("  rule: if " + " or ".join(f"x is t{i}" for i in ids) + f" then {then}")
    return "\n".join(lines + ["}"]) + "\n"


def table_file(n_rules=10_000, n_inputs=10, n_outputs=4) -> str:
    labels = ("NL", "NM", "NS", "ZE", "PS", "PM", "PL")
    lines = ["ruleset table", "terms s7 = uniform " + " ".join(labels)]
    lines += [f"input x{i} in [0, 1] uses s7" for i in range(n_inputs)]
    lines += [f"output y{o} in [-1, 1] default 0 uses s7" for o in range(n_outputs)]
    lines.append("block b {")
    for r in range(n_rules):
        i, j = r % n_inputs, (r // n_inputs + 1 + r) % n_inputs
        j = j if j != i else (i + 1) % n_inputs
        a, b, c = labels[r % 7], labels[(r // 7) % 7], labels[(r // 49) % 7]
        lines.append(f"  rule: if x{i} is {a} and x{j} is {b} then y{r % n_outputs} is {c}")
    return "\n".join(lines + ["}"]) + "\n"


def chain_file(n=1500) -> str:
    lines = ["ruleset chain", "input x in [0, 1] { L = triangle(0, 1, 1) }",
             "output y in [0, 1] default 0 { M = triangle(0, 0.5, 1) }"]
    lines += [f"fact f{i}" for i in range(n)]
    lines += ["block b {", f"  rule: if f{n - 1} then y is M"]  # the last first: deepest walk
    lines += [f"  rule: if f{i - 1} then f{i}" for i in range(n - 1, 0, -1)]
    lines += ["  rule: if x is L then f0", "}"]
    return "\n".join(lines) + "\n"


def wide_or_file(n=36_000) -> str:
    labels = " ".join(f"t{i}" for i in range(n))
    premise = " or ".join(f"x is t{i}" for i in range(n))
    return "\n".join(["ruleset wide", f"terms big = uniform {labels}", "input x in [0, 1] uses big",
                      "output y in [0, 1] default 0 { M = triangle(0, 0.5, 1) }",
                      "block b {", f"  rule: if {premise} then y is M", "}"]) + "\n"


def unused_file(n=2000) -> str:
    labels = " ".join(f"t{i}" for i in range(n))
    return "\n".join(["ruleset unused", f"terms big = uniform {labels}",
                      "input x in [0, 1] uses big",
                      "output y in [0, 1] default 0 { M = triangle(0, 0.5, 1) }",
                      "block b {", "  rule: if x is t0 then y is M", "}"]) + "\n"


CASES = {
    "labels": lambda: labels_file(),
    "outputs": lambda: labels_file(outputs=True),
    "table": lambda: table_file(),
    "chain": lambda: chain_file(),
    "wide_or": lambda: wide_or_file(),
    "unused": lambda: unused_file(),
}


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.process_time()
        fn()
        times.append(time.process_time() - t)
    return min(times)


def printed_bytes(path: Path) -> int:
    from digfuzz.cli import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        main(["check", str(path)])
    return len(err.getvalue().encode("utf-8"))


def run_case(name: str, repeat: int, folder: Path) -> dict:
    path = folder / f"{name}.fz"
    path.write_text(CASES[name](), encoding="utf-8")
    t = time.process_time()
    ruleset, _ = load_unchecked(path)
    row = {"case": name, "rules": len(ruleset.rules), "parse": time.process_time() - t}
    diagnostics = check(ruleset)
    row["check"] = best(lambda: check(ruleset), repeat)
    if not any(d.severity == "error" for d in diagnostics):
        row["lower"] = best(lambda: lower(ruleset), repeat)
        if name == "chain":
            row["explain ir"] = best(lambda: ir_text(ruleset), repeat)
    if name == "wide_or":
        tracemalloc.start()
        check(ruleset)
        row["check peak MiB"] = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
    if name == "unused":
        row["check prints bytes"] = printed_bytes(path)
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", choices=sorted(CASES), default=list(CASES))
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.cases:
            row = run_case(name, args.repeat, Path(tmp))
            cells = [f"{k} {v:.2f}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()]
            print(" | ".join(cells), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
