"""Peers for the dig9 benchmark: a naive grid JAX kernel, pyfuzzylite, scikit-fuzzy.

pyfuzzylite is GPL-3.0: it is a benchmark-only peer (extra `bench-gpl`) and the package never
imports it. Each peer computes the same dig9 system with a 240-point output grid.
"""

from __future__ import annotations

import time

import numpy as np

from bench_kernel import LEVELS, PAIRS, SIGNS, table_term

GRID = 240


def _tri_params(n, lo, hi):
    step = (hi - lo) / (n - 1)
    peaks = [lo + k * step for k in range(n)]
    return [(peaks[max(k - 1, 0)], peaks[k], peaks[min(k + 1, n - 1)]) for k in range(n)]


def _rate(fn, n, min_time):
    fn()
    reps, t0 = 0, time.perf_counter()
    while True:
        fn()
        reps += 1
        elapsed = time.perf_counter() - t0
        if elapsed >= min_time:
            return n * reps / elapsed


def naive_jax(n, min_time):
    """Memberships on a 240-point output grid, max-min, centroid by sum (the usual way)."""
    import jax
    import jax.numpy as jnp

    tin = jnp.asarray(_tri_params(7, 0.0, 1.0), jnp.float32)
    tout = jnp.asarray(_tri_params(7, -1.0, 1.0), jnp.float32)
    y = jnp.linspace(-1, 1, GRID, dtype=jnp.float32)

    def tri(x, p):
        a, b, c = p[..., 0], p[..., 1], p[..., 2]
        rise = jnp.where(b > a, (x - a) / jnp.where(b > a, b - a, 1), 1)
        fall = jnp.where(c > b, (c - x) / jnp.where(c > b, c - b, 1), 1)
        return jnp.clip(jnp.minimum(rise, fall), 0, 1)

    mu_out = tri(y[None, :], tout[:, None, :])  # (7, G)
    concl = jnp.asarray([[table_term(i, j) for j in range(7)] for i in range(7)])

    @jax.jit
    def run(x):
        mu = tri(x[:, :, None], tin[None])  # (N, 9, 7)
        outs = []
        for a, b in PAIRS:
            w = jnp.minimum(mu[:, a, :, None], mu[:, b, None, :]).reshape(-1, 49)  # (N, 49)
            beta = jax.ops.segment_max(w.T, concl.reshape(-1), num_segments=7).T
            agg = jnp.max(jnp.minimum(beta[:, :, None], mu_out[None]), axis=1)  # (N, G)
            outs.append(jnp.sum(agg * y, axis=1) / jnp.maximum(jnp.sum(agg, axis=1), 1e-12))
        return jnp.stack(outs, axis=1)

    x = jax.device_put(np.random.default_rng(0).random((n, 9)).astype(np.float32))
    return _rate(lambda: jax.block_until_ready(run(x)), n, min_time), np.asarray(run(x))


def pyfuzzylite_engine():
    import fuzzylite as fl

    inputs = [fl.InputVariable(f"x{i}", minimum=0.0, maximum=1.0,
                               terms=[fl.Triangle(l, *p) for l, p in zip(LEVELS, _tri_params(7, 0, 1))])
              for i in range(9)]
    outputs = [fl.OutputVariable(f"y{k}", minimum=-1.0, maximum=1.0, default_value=0.0,
                                 aggregation=fl.Maximum(), defuzzifier=fl.Centroid(GRID),
                                 terms=[fl.Triangle(s, *p) for s, p in zip(SIGNS, _tri_params(7, -1, 1))])
               for k in range(4)]
    engine = fl.Engine("dig9", input_variables=inputs, output_variables=outputs)
    block = fl.RuleBlock("table", conjunction=fl.Minimum(), disjunction=fl.Maximum(),
                         implication=fl.Minimum(), activation=fl.General())
    for k, (a, b) in enumerate(PAIRS):
        for i, li in enumerate(LEVELS):
            for j, lj in enumerate(LEVELS):
                text = f"if x{a} is {li} and x{b} is {lj} then y{k} is {SIGNS[table_term(i, j)]}"
                block.rules.append(fl.Rule.create(text, engine))
    engine.rule_blocks.append(block)
    return engine


def pyfuzzylite_rate(n, min_time):
    engine = pyfuzzylite_engine()
    x = np.random.default_rng(0).random((n, 9))

    def run():
        for i, var in enumerate(engine.input_variables):
            var.value = x[:, i] if n > 1 else float(x[0, i])
        engine.process()
        return [np.atleast_1d(v.value) for v in engine.output_variables]

    return _rate(run, n, min_time), np.stack(run(), axis=1)


def skfuzzy_rate(evals):
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    ins = [ctrl.Antecedent(np.linspace(0, 1, 101), f"x{i}") for i in range(9)]
    outs = [ctrl.Consequent(np.linspace(-1, 1, GRID), f"y{k}") for k in range(4)]
    for var, (lo, hi) in [(v, (0, 1)) for v in ins] + [(v, (-1, 1)) for v in outs]:
        names = LEVELS if (lo, hi) == (0, 1) else SIGNS
        for name, p in zip(names, _tri_params(7, lo, hi)):
            var[name] = fuzz.trimf(var.universe, list(p))
    rules = [ctrl.Rule(ins[a][li] & ins[b][lj], outs[k][SIGNS[table_term(i, j)]])
             for k, (a, b) in enumerate(PAIRS)
             for i, li in enumerate(LEVELS) for j, lj in enumerate(LEVELS)]
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))
    x = np.random.default_rng(0).random((evals, 9))
    t0 = time.perf_counter()
    for row in x:
        for i in range(8):  # x8 is in no rule, so skfuzzy does not know it
            sim.input[f"x{i}"] = float(row[i])
        sim.compute()
    return evals / (time.perf_counter() - t0)


def run_peers(dig9_kernel, quick=False):
    """evals/s of each peer and its ratio to digfuzz at the same batch."""
    import jax

    n = 1000 if quick else 100_000
    min_time = 0.2 if quick else 1.0
    x = np.random.default_rng(0).random((n, 9)).astype(np.float32)
    step, params = dig9_kernel._step, dig9_kernel.params
    state = dig9_kernel.init_state(n)
    ours = _rate(lambda: jax.block_until_ready(step(params, state, x)), n, min_time)
    exact = np.asarray(step(params, state, x)[1])
    res = {"batch": n, "digfuzz_evals_per_s": round(ours)}
    rate, naive_out = naive_jax(n, min_time)
    res["naive_jax_grid240_evals_per_s"] = round(rate)
    res["naive_jax_max_abs_diff_vs_exact"] = float(np.max(np.abs(naive_out - exact)))
    try:
        for batch in (8, n):
            rate, _ = pyfuzzylite_rate(batch, min_time)
            res[f"pyfuzzylite_batch{batch}_evals_per_s"] = round(rate)
    except ImportError:
        res["pyfuzzylite"] = "not installed (pip install --no-deps pyfuzzylite)"
    try:
        res["skfuzzy_evals_per_s"] = round(skfuzzy_rate(2 if quick else 5), 2)
    except ImportError as err:
        res["skfuzzy"] = f"not installed ({err})"
    for key in [k for k in res if k.endswith("_evals_per_s") and not k.startswith("digfuzz")]:
        res["ratio_digfuzz_over_" + key[: -len("_evals_per_s")]] = round(ours / res[key], 1)
    return res
