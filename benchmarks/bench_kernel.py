"""Kernel benchmark: evals/s, latency, compile time and memory for "dig9" and the paper's ruleset.

    python benchmarks/bench_kernel.py            # full table (N up to 10^6) plus peers
    python benchmarks/bench_kernel.py --quick    # a fast smoke run
    python benchmarks/bench_kernel.py --device   # one JSON line (for a run on an accelerator)

dig9: the paper's 9 inputs with 7 uniform triangles each on [0, 1]; 4 outputs with 7 uniform
triangles each on [-1, 1]; every output has a complete 7x7 rule table over two inputs (196
rules); min and, min implication, max aggregation, centroid (closed form in digfuzz).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time

import numpy as np

LEVELS = ("ST", "SR", "S", "M", "L", "LR", "LT")
SIGNS = ("NL", "NM", "NS", "ZE", "PS", "PM", "PL")
PAIRS = ((0, 1), (2, 3), (4, 5), (6, 7))  # output k reads inputs 2k and 2k+1; input 8 is unused


def table_term(i: int, j: int) -> int:
    """The conclusion of cell (i, j) of a rule table: a diagonal ramp over the 7 signs."""
    return min(6, max(0, i + j - 3))


def dig9_ruleset():
    from digfuzz.dsl import ast as A

    inputs = tuple(A.InputVar(f"x{i}", A.Range(0, 1), uses=("levels",)) for i in range(9))
    outputs = tuple(A.OutputVar(f"y{k}", A.Range(-1, 1), default=0.0, uses=("signs",))
                    for k in range(4))
    rules = []
    for k, (a, b) in enumerate(PAIRS):
        for i, li in enumerate(LEVELS):
            for j, lj in enumerate(LEVELS):
                premise = A.And((A.Is(f"x{a}", li), A.Is(f"x{b}", lj)))
                rules.append(A.Rule(premise, (A.Conclusion(f"y{k}", SIGNS[table_term(i, j)]),),
                                    number=len(rules) + 1))
    return A.RuleSet(
        name="dig9",
        termsets=(A.TermSet("levels", A.UniformPartition(LEVELS), ()),
                  A.TermSet("signs", A.UniformPartition(SIGNS), ())),
        inputs=inputs, outputs=outputs, blocks=(A.Block("table", tuple(rules)),))


def paper_ruleset():
    import digfuzz
    from digfuzz.rulesets import path

    return digfuzz.load(path("arm_digging"))


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def time_compile(ruleset, dtype="float32"):
    """(kernel, seconds to lower + trace + XLA-compile one batch shape)."""
    from digfuzz.compiler import compile_ruleset

    t0 = time.perf_counter()
    kernel = compile_ruleset(ruleset, dtype=dtype)
    x = np.zeros((1, len(kernel.input_names)), dtype=dtype)
    kernel._step.lower(kernel.params, kernel.init_state(1), x).compile()
    return kernel, time.perf_counter() - t0


def throughput(kernel, n, min_time=1.0, dtype="float32"):
    """evals/s of the jitted step at batch n (inputs already on the device)."""
    import jax

    x = jax.device_put(np.random.default_rng(0).random((n, len(kernel.input_names))).astype(dtype))
    state = kernel.init_state(n)
    step = kernel._step
    jax.block_until_ready(step(kernel.params, state, x))  # compile this shape
    reps, t0 = 0, time.perf_counter()
    while True:
        jax.block_until_ready(step(kernel.params, state, x))
        reps += 1
        elapsed = time.perf_counter() - t0
        if elapsed >= min_time and reps >= 3:
            return n * reps / elapsed


def latency(kernel, calls=2000, dtype="float32"):
    """p50 and p99 of one call at N = 1, in microseconds."""
    import jax

    x = jax.device_put(np.random.default_rng(0).random((1, len(kernel.input_names))).astype(dtype))
    state = kernel.init_state(1)
    step = kernel._step
    jax.block_until_ready(step(kernel.params, state, x))
    times = []
    for _ in range(calls):
        t0 = time.perf_counter()
        jax.block_until_ready(step(kernel.params, state, x))
        times.append(time.perf_counter() - t0)
    return float(np.percentile(times, 50) * 1e6), float(np.percentile(times, 99) * 1e6)


def measure(name, ruleset, sizes, min_time, calls):
    kernel, compile_s = time_compile(ruleset)
    row = {"system": name, "rules": kernel.ir.n_rules, "compile_s": round(compile_s, 3)}
    for n in sizes:
        row[f"evals_per_s@{n}"] = round(throughput(kernel, n, min_time))
    row["p50_us"], row["p99_us"] = (round(v, 1) for v in latency(kernel, calls))
    row["peak_rss_mib"] = round(peak_rss_mib(), 1)
    return kernel, row


def big_ruleset(n_rules=1000):
    """A 1000-rule ruleset for the compile-time target: 10 outputs x 100 two-input rules."""
    from digfuzz.dsl import ast as A

    rng = np.random.default_rng(0)
    inputs = tuple(A.InputVar(f"x{i}", A.Range(0, 1), uses=("levels",)) for i in range(20))
    n_out = n_rules // 100
    outputs = tuple(A.OutputVar(f"y{k}", A.Range(-1, 1), default=0.0, uses=("signs",))
                    for k in range(n_out))
    rules = []
    for r in range(n_rules):
        a, b = rng.choice(20, 2, replace=False)
        premise = A.And((A.Is(f"x{a}", LEVELS[rng.integers(7)]), A.Is(f"x{b}", LEVELS[rng.integers(7)])))
        rules.append(A.Rule(premise, (A.Conclusion(f"y{r % n_out}", SIGNS[rng.integers(7)]),),
                            number=r + 1))
    return A.RuleSet(
        name="big", termsets=(A.TermSet("levels", A.UniformPartition(LEVELS), ()),
                              A.TermSet("signs", A.UniformPartition(SIGNS), ())),
        inputs=inputs, outputs=outputs, blocks=(A.Block("rules", tuple(rules)),))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes, short timings")
    parser.add_argument("--device", action="store_true", help="print one JSON line only")
    parser.add_argument("--no-peers", action="store_true", help="skip pyfuzzylite/skfuzzy/naive")
    args = parser.parse_args(argv)
    import jax

    sizes = (1, 1000) if args.quick else (1, 1000, 100_000, 1_000_000)
    min_time, calls = (0.2, 200) if args.quick else (1.0, 2000)
    results = {"jax": jax.__version__, "backend": jax.default_backend(),
               "device": str(jax.devices()[0]), "cpus": os.cpu_count(), "systems": []}
    dig9_kernel, row = measure("dig9", dig9_ruleset(), sizes, min_time, calls)
    results["systems"].append(row)
    _, row = measure("arm_digging", paper_ruleset(), sizes, min_time, calls)
    results["systems"].append(row)
    if not args.quick:
        _, big_s = time_compile(big_ruleset())
        results["compile_1000_rules_s"] = round(big_s, 3)
    if not args.no_peers and not args.device:
        from peers import run_peers  # benchmarks/peers.py, run from this folder

        results["peers"] = run_peers(dig9_kernel, quick=args.quick)
    if args.device:
        print(json.dumps(results))
        return 0
    print(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    sys.exit(main())
