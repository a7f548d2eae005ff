"""Kernel benchmark: evals/s, latency, compile time and memory for "dig9" and the paper's ruleset.

    python benchmarks/bench_kernel.py            # full table (N up to 10^6) plus peers
    python benchmarks/bench_kernel.py --quick    # a fast smoke run
    python benchmarks/bench_kernel.py --device   # one JSON line (for a run on an accelerator)
    python benchmarks/bench_kernel.py --sparse --no-peers  # the sparse path against step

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


def time_compile(ruleset, dtype="float32", use_sparse=True):
    """(kernel, seconds to lower + trace + XLA-compile one batch shape of `step`)."""
    from digfuzz.compiler import compile_ruleset

    t0 = time.perf_counter()
    kernel = compile_ruleset(ruleset, dtype=dtype, use_sparse=use_sparse)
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


def rates(call, n, min_time):
    """(evals/s wall, evals per CPU second of this process) of call() at batch n: the CPU
    rate is the one a loaded shared machine distorts least."""
    import jax

    jax.block_until_ready(call())
    reps, t0, c0 = 0, time.perf_counter(), time.process_time()
    while True:
        jax.block_until_ready(call())
        reps += 1
        elapsed = time.perf_counter() - t0
        if elapsed >= min_time and reps >= 3:
            return n * reps / elapsed, n * reps / (time.process_time() - c0)


def call_latency(call, calls):
    """p50 and p99 of one call, in microseconds."""
    import jax

    jax.block_until_ready(call())
    times = []
    for _ in range(calls):
        t0 = time.perf_counter()
        jax.block_until_ready(call())
        times.append(time.perf_counter() - t0)
    return float(np.percentile(times, 50) * 1e6), float(np.percentile(times, 99) * 1e6)


def bytes_per_row(jitted, args, n):
    """XLA's buffers for one call at batch n (arguments, outputs, temporaries) per row."""
    stats = jitted.lower(*args).compile().memory_analysis()
    total = stats.argument_size_in_bytes + stats.output_size_in_bytes + stats.temp_size_in_bytes
    return round(total / n, 1)


def sparse_rows(name, ruleset, sizes, min_time, calls, dtype="float32"):
    """The sparse path and the dense step side by side, same inputs, same run: one
    row each (or the reason the ruleset stays dense)."""
    import jax

    from digfuzz.compiler import lower, sparse

    t0 = time.perf_counter()
    plan = sparse.plan(lower(ruleset))
    if isinstance(plan, sparse.NotSparse):
        return [{"system": name, "path": "sparse", "not_sparse": plan.reason}]
    fn = jax.jit(sparse.make_fn(plan))
    params = jax.device_put(plan.arrays(dtype))
    one = np.zeros((1, len(ruleset.inputs)), dtype)
    fn.lower(params, one).compile()
    compile_s = time.perf_counter() - t0
    from digfuzz.compiler import compile_ruleset

    kernel, dense_compile_s = time_compile(ruleset, dtype, use_sparse=False)
    fast = compile_ruleset(ruleset, dtype=dtype)  # step on the sparse path
    sparse_row = {"system": name, "path": "sparse fn", "compile_s": round(compile_s, 3)}
    pieces_row = {"system": name, "path": "step (sparse, 2^18-row calls)"}
    dense_row = {"system": name, "path": "dense step", "compile_s": round(dense_compile_s, 3)}
    rng = np.random.default_rng(0)
    for n in sizes:
        x = jax.device_put(rng.random((n, len(ruleset.inputs))).astype(dtype))
        state = kernel.init_state(n)
        for row, call in ((sparse_row, lambda x=x: fn(params, x)),
                          (pieces_row, lambda x=x, state=state: fast.step(state, x)),
                          (dense_row, lambda x=x, state=state: kernel.step(state, x))):
            wall, cpu = rates(call, n, min_time)
            row[f"evals_per_s@{n}"], row[f"evals_per_cpu_s@{n}"] = round(wall), round(cpu)
    big = max(sizes)
    xb = np.zeros((big, len(ruleset.inputs)), dtype)
    sparse_row["bytes_per_row"] = bytes_per_row(fn, (params, xb), big)
    dense_row["bytes_per_row"] = bytes_per_row(kernel._fast, (kernel.params, kernel.init_state(big), xb), big)
    x1 = jax.device_put(one + 0.5)
    s1 = kernel.init_state(1)
    sparse_row["p50_us"], sparse_row["p99_us"] = (round(v, 1) for v in call_latency(
        lambda: fn(params, x1), calls))
    pieces_row["p50_us"], pieces_row["p99_us"] = (round(v, 1) for v in call_latency(
        lambda: fast.step(s1, x1), calls))
    dense_row["p50_us"], dense_row["p99_us"] = (round(v, 1) for v in call_latency(
        lambda: kernel.step(s1, x1), calls))
    return [sparse_row, pieces_row, dense_row]


def sparse_profile(ruleset, n, reps=10, dtype="float32"):
    """CPU ms per call of the sparse path's stages at batch n, each stage timed with the
    ones before it (inputs already in columns), plus the two layout copies."""
    import jax
    import jax.numpy as jnp

    from digfuzz.compiler import lower, sparse
    from digfuzz.compiler.sparse import evaluate as ev

    plan = sparse.plan(lower(ruleset))
    params = jax.device_put(plan.arrays(dtype))
    x = jax.device_put(np.random.default_rng(0).random((n, len(ruleset.inputs))).astype(dtype))
    cols = jax.device_put(np.asarray(x).T.copy())
    slot = {p.var: k for k, p in enumerate(plan.partitions)}

    def upto(stage):
        def f(pr, xt):
            act = [ev.ruspini_terms(xt[p.var], pr[f"c{k}"], pr[f"q{k}"]) if p.peaks is not None
                   else ev.active_terms(xt[p.var], pr[f"p{k}"], pr[f"c{k}"])
                   for k, p in enumerate(plan.partitions)]
            total = sum(a[1] + a[2] for a in act)
            if stage == "fuzzify":
                return total
            for out in plan.outputs:
                ks = [slot[v] for v in out.table.inputs]
                index = 0
                for k in ks:
                    index = index * plan.partitions[k].n_pairs + act[k][0]
                words = jnp.take(pr[f"t{out.index}"].T, index, axis=1)
                if stage == "table":
                    total = total + words[0].astype(total.dtype)
                    continue
                beta = ev.term_strengths(out.table, words, [act[k][1:] for k in ks],
                                         out.n_terms, plan.conjunction)
                if stage == "strengths":
                    total = total + sum(beta)
                    continue
                o = out.index
                area, moment = ev.cell_sums(out.overlaps, (pr[f"a{o}"], pr[f"m{o}"], pr[f"h{o}"]),
                                            beta)
                total = total + moment / area
            return total
        return jax.jit(f)

    def cpu_ms(f, *args):
        jax.block_until_ready(f(*args))
        c0 = time.process_time()
        for _ in range(reps):
            jax.block_until_ready(f(*args))
        return round((time.process_time() - c0) / reps * 1e3, 2)

    four = jax.device_put(np.zeros((len(plan.outputs), n), dtype))
    return {"n": n, "columns (N, n_in) -> (n_in, N)": cpu_ms(jax.jit(ev.columns), x),
            **{f"rows up to {s}": cpu_ms(upto(s), params, cols)
               for s in ("fuzzify", "table", "strengths", "cells")},
            "stack (n_out, N) -> (N, n_out)": cpu_ms(jax.jit(lambda o: jnp.stack(list(o), axis=1)), four),
            "whole fn": cpu_ms(jax.jit(sparse.make_fn(plan)), params, x)}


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
    parser.add_argument("--sparse", action="store_true",
                        help="only the sparse path against step (N = 1, 10^4..10^6) "
                             "and its stage profile")
    args = parser.parse_args(argv)
    import jax

    if args.sparse:
        sizes = (1, 10_000) if args.quick else (1, 10_000, 100_000, 1_000_000)
        min_time, calls = (0.2, 200) if args.quick else (1.0, 2000)
        out = {"jax": jax.__version__, "backend": jax.default_backend(),
               "load": os.getloadavg(), "systems": []}
        for name, rs in (("dig9", dig9_ruleset()), ("arm_digging", paper_ruleset())):
            out["systems"].extend(sparse_rows(name, rs, sizes, min_time, calls))
        out["profile_dig9"] = sparse_profile(dig9_ruleset(), max(sizes))
        out["load_after"] = os.getloadavg()
        print(json.dumps(out, indent=1))
        return 0

    sizes = (1, 1000) if args.quick else (1, 1000, 100_000, 1_000_000)
    min_time, calls = (0.2, 200) if args.quick else (1.0, 2000)
    results = {"jax": jax.__version__, "backend": jax.default_backend(),
               "device": str(jax.devices()[0]), "cpus": os.cpu_count(), "systems": []}
    dig9_kernel, row = measure("dig9", dig9_ruleset(), sizes, min_time, calls)
    results["systems"].append(row)
    _, row = measure("arm_digging", paper_ruleset(), sizes, min_time, calls)
    results["systems"].append(row)
    for name, rs in (("dig9", dig9_ruleset()), ("arm_digging", paper_ruleset())):
        results["systems"].extend(sparse_rows(name, rs, sizes, min_time, calls))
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
