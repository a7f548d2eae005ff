"""Closed-loop speed: the controller tick, today's path against the fast one, beside the
simulator's step, and a closed-loop episode's real-time factor, old and new, in one run.

Run: .venv/bin/python benchmarks/bench_loop.py [--scenario S-a] [--seed 0] [--n64-ticks 300]
     [--episodes 2] [--one-core CPU] [--sync-dispatch] [--profile] [--quick]

"Controller tick" is what the loop runs between an observation and the simulator's command:
the work-cycle controller (sensor scaling -> kernel -> effects -> tip target -> IK) and the
safety layer (``runtime.loop.control_tick``). "Old" is the runtime as it was before the fast
path, frozen in tests/runtime/baseline (kernel.step_traced with a dict, per-tick numpy <-> jax
conversions); "new" is today's. Both replay the observations of one recorded closed-loop
episode in alternating blocks of 50 ticks (old, new, old, new...), so load on a shared machine
hits both alike; their commands are checked to be equal while they run. N = 64 tiles the
episode's rows. The simulator's ``ExcavatorEnv.step`` is timed replaying the episode's
commands. Episodes run old, new, old, new (``--episodes`` pairs); their trajectories are
checked to be identical. ``--one-core CPU`` pins the process to one CPU and
``--sync-dispatch`` runs jax CPU computations on the calling thread
(jax_cpu_enable_async_dispatch = False): both process-wide, set before jax starts.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import os
import pstats
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def percentiles(ts) -> tuple[float, float]:
    us = np.asarray(ts) * 1e6
    return float(np.percentile(us, 50)), float(np.percentile(us, 99))


def recorded_obs(episode, rows: int = 1):
    """The observations of a recorded episode, one Obs per tick, rows tiled to ``rows``."""
    from digfuzz.runtime.controller import Obs

    names = [f.name for f in dataclasses.fields(Obs)]
    out = []
    for tick in episode.ticks:
        cols = {}
        for name in names:
            value = np.asarray(tick[name] if name != "t" else tick["t"])
            cols[name] = np.repeat(value[:1], rows, axis=0)
        out.append(Obs(**cols))
    return out


def replay_pair(new_ctl, old_ctl, stream, loop_cfg, check: bool, block: int = 50):
    """Per-tick seconds of the new and the old control tick on the same observations, in
    alternating blocks of ``block`` ticks (each path warm within its block; load that comes
    and goes hits both)."""
    from digfuzz.runtime import loop
    from digfuzz.runtime import safety as sf
    from tests.runtime.baseline import convert
    from tests.runtime.baseline import safety as old_sf
    from tests.runtime.test_fast_tick import old_control_tick

    n = stream[0].batch
    scfg, old_scfg = loop_cfg.safety(), convert.loop_config(loop_cfg).safety()
    first, _ = loop._channels(loop.Commands.hold(n))
    state, old = new_ctl.init(stream[0]), old_ctl.init(stream[0])
    ss, old_ss = sf.init_safety(first), old_sf.init_safety(first)
    t_new, t_old, old_cmds = [], [], []
    clock = time.perf_counter
    for start in range(0, len(stream), block):
        part = stream[start:start + block]
        for obs in part:
            t0 = clock()
            old, old_ss, old_out, *_ = old_control_tick(old_ctl, old, old_ss, obs,
                                                        float(obs.t[0]), old_scfg)
            t_old.append(clock() - t0)
            old_cmds.append(old_out.joint_velocity)
        for obs in part:
            t0 = clock()
            state, ss, out, *_ = loop.control_tick(new_ctl, state, ss, obs, float(obs.t[0]), scfg)
            t_new.append(clock() - t0)
            if check:
                assert np.array_equal(out.joint_velocity, old_cmds.pop(0))
    return t_new, t_old


def time_layers(ctl, stream):
    """Per-tick seconds of the new path's layers, each replayed from the start: the kernel
    call alone, the kernel I/O (scaling, call, effects), the digging tick, the work-cycle
    tick."""
    from digfuzz.runtime import digging as dg
    from digfuzz.runtime.workcycle import cycle_step

    cfg = ctl.cfg.dig
    n = stream[0].batch
    clock = time.perf_counter
    out = {}
    tick = cfg.kernel.tick(n, cfg.trace_rules)
    ks = tick.init_state()
    x = [cfg.kio.inputs(o, np.zeros((n, 3))).astype(tick.dtype) for o in stream]
    ts = []
    for xi in x:
        t0 = clock()
        ks, _ = tick(ks, xi)
        ts.append(clock() - t0)
    out["kernel tick (Kernel.tick call + read-back)"] = ts
    ks, ts = cfg.kio.init_state(n), []
    dp = np.zeros((n, 3))
    for o in stream:
        t0 = clock()
        ks, *_ = cfg.kio.run(ks, o, dp)
        ts.append(clock() - t0)
    out["kernel I/O (scaling, call, effects, events)"] = ts
    state, ts = dg.init_dig(cfg, stream[0]), []
    for o in stream:
        t0 = clock()
        state, _, _ = dg.dig_step(cfg, state, o)
        ts.append(clock() - t0)
    out["dig_step (+ tip target, IK, tracking)"] = ts
    state, ts = ctl.init(stream[0]), []
    for o in stream:
        t0 = clock()
        state, _, _ = cycle_step(ctl.cfg, state, o)
        ts.append(clock() - t0)
    out["cycle_step (the work-cycle controller)"] = ts
    return out


def old_kernel_call(kernel, stream, cfg):
    """Today's kernel call as the old runtime made it: kernel.step_traced with a dict, the
    outputs by name, then every output and trace entry read back to numpy."""
    from tests.runtime.baseline.convert import dig_config
    from tests.runtime.baseline.kernel_io import kernel_inputs

    io = dig_config(cfg).io
    n = stream[0].batch
    ks, ts = kernel.init_state(n), []
    clock = time.perf_counter
    for o in stream:
        x = kernel_inputs(io, o, np.zeros((n, 3)))
        t0 = clock()
        ks, y, trace = kernel.step_traced(ks, x)
        [np.asarray(v, float) for v in kernel.named(y).values()]
        [np.asarray(getattr(trace, k)) for k in ("counters", "events", "rules", "facts")]
        ts.append(clock() - t0)
    return ts


def sim_steps(name: str, seed: int, episode):
    """Seconds per ExcavatorEnv.step, replaying the episode's commands."""
    from digfuzz.experiments.episode import prepare
    from digfuzz.sim.env import Command

    env, *_ = prepare(name, seed)
    ts = []
    try:
        env.reset(seed=seed)
        for tick in episode.ticks:
            kw = {"joint_velocity": tuple(float(v) for v in tick["cmd_joint_velocity"][0])}
            tau, vel = float(tick["cmd_swing_torque"][0]), float(tick["cmd_swing_velocity"][0])
            kw.update({"swing_torque": tau} if np.isfinite(tau) else {"swing_velocity": vel})
            cmd = Command(**kw)
            t0 = time.perf_counter()
            env.step(cmd)
            ts.append(time.perf_counter() - t0)
    finally:
        env.close()
    return ts


class Timed:
    """A controller whose steps are timed (in the closed loop, beside the simulator)."""

    def __init__(self, ctl):
        self.ctl, self.ts = ctl, []

    def init(self, obs):
        return self.ctl.init(obs)

    def step(self, state, obs):
        t0 = time.perf_counter()
        out = self.ctl.step(state, obs)
        self.ts.append(time.perf_counter() - t0)
        return out


class TimedAttr:
    """A function attribute (a module's safety_step, Tick.__call__), timed while installed
    (``with``)."""

    def __init__(self, owner, name: str):
        self.owner, self.name, self.ts = owner, name, []

    def __enter__(self):
        self.inner = inner = getattr(self.owner, self.name)

        def timed(*args, **kw):
            t0 = time.perf_counter()
            out = inner(*args, **kw)
            self.ts.append(time.perf_counter() - t0)
            return out

        setattr(self.owner, self.name, timed)
        return self

    def __exit__(self, *exc):
        setattr(self.owner, self.name, self.inner)


def episode(name: str, seed: int, old: bool):
    """(wall s, cpu s, simulated s, episode, per-tick seconds of the controller and the
    safety layer inside the loop, of the new path's kernel call there) of one closed-loop
    run, old or new path."""
    from digfuzz.experiments.episode import prepare
    from digfuzz.compiler.kernel import Tick
    from digfuzz.runtime import safety as sf
    from digfuzz.runtime.loop import run_episode
    from digfuzz.sim.env import Command
    from tests.runtime.baseline import convert
    from tests.runtime.baseline import safety as old_sf
    from tests.runtime.baseline.loop import run_episode as old_run_episode

    env, ctl, loop_cfg, _, _ = prepare(name, seed)
    try:
        if old:
            run, ctl, loop_cfg = old_run_episode, convert.controller(ctl), convert.loop_config(loop_cfg)
        else:
            run = run_episode
        timed = Timed(ctl)
        with TimedAttr(old_sf if old else sf, "safety_step") as safety, \
                TimedAttr(Tick, "__call__") as kernel:
            w0, c0 = time.perf_counter(), time.process_time()
            ep = run([env], timed, Command, cfg=loop_cfg, seeds=[seed])
            wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    finally:
        env.close()
    in_loop = np.asarray(timed.ts) + np.asarray(safety.ts)
    return wall, cpu, len(ep.ticks) * loop_cfg.dt, ep, in_loop, kernel.ts


def same_trajectory(a, b) -> bool:
    a, b = a.arrays(), b.arrays()
    keys = set(a) & set(b)
    return set(a) == set(b) and all(np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f")
                                    for k in keys)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="S-a")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n64-ticks", type=int, default=300, help="ticks replayed at N = 64")
    parser.add_argument("--episodes", type=int, default=2, help="old/new episode pairs")
    parser.add_argument("--sync-dispatch", action="store_true",
                        help="jax_cpu_enable_async_dispatch = False for this process")
    parser.add_argument("--one-core", type=int, metavar="CPU", default=None,
                        help="run on this CPU only (sched_setaffinity before jax starts)")
    parser.add_argument("--profile", action="store_true", help="cProfile the new tick at N = 1")
    parser.add_argument("--quick", action="store_true", help="short smoke run")
    args = parser.parse_args()
    if args.quick:
        args.n64_ticks, args.episodes = 30, 1
    sys.path.insert(0, str(ROOT))  # tests.runtime.baseline: the old path
    if args.one_core is not None:  # before jax sizes its thread pools
        os.sched_setaffinity(0, {args.one_core})
    import jax

    if args.sync_dispatch:
        jax.config.update("jax_cpu_enable_async_dispatch", False)
    from digfuzz.experiments.episode import prepare
    from digfuzz.sim.__main__ import import_pybullet_quietly
    from tests.runtime.baseline import convert

    import_pybullet_quietly()
    load0 = os.getloadavg()
    cores = len(os.sched_getaffinity(0))
    print(f"load average {load0[0]:.1f} / {load0[1]:.1f} / {load0[2]:.1f} (1/5/15 min) on "
          f"{os.cpu_count()} cores; this process on {cores} of them; jax {jax.__version__}, "
          f"{'sync' if args.sync_dispatch else 'async'} CPU dispatch")

    # one episode (new path) to record what the controller sees; it also compiles the kernel
    _, _, _, rec, _, _ = episode(args.scenario, args.seed, old=False)
    stream = recorded_obs(rec)
    if args.quick:
        stream = stream[:100]
    _, ctl, loop_cfg, _, _ = prepare(args.scenario, args.seed)
    old_ctl = convert.controller(ctl)
    rows = []
    t_new, t_old = replay_pair(ctl, old_ctl, stream, loop_cfg, check=True)
    rows.append(("controller tick, N = 1", t_old, t_new))
    k_old = old_kernel_call(ctl.cfg.dig.kernel, stream, ctl.cfg.dig)
    layers = time_layers(ctl, stream)
    k_new = layers["kernel tick (Kernel.tick call + read-back)"]
    rows.append(("kernel call + read-back, N = 1", k_old, k_new))
    big = recorded_obs(rec, 64)[: args.n64_ticks]
    t_new64, t_old64 = replay_pair(ctl, old_ctl, big, loop_cfg, check=True)
    rows.append(("controller tick, N = 64", t_old64, t_new64))
    sim = sim_steps(args.scenario, args.seed, rec)

    print(f"\n{args.scenario} seed {args.seed}: {len(stream)} ticks replayed at N = 1, "
          f"{len(big)} at N = 64 (old and new in alternating blocks of 50 ticks)\n")
    print("| per tick | old p50 / p99 (µs) | new p50 / p99 (µs) | old / new (p50) |")
    print("|---|---|---|---|")
    for label, old, new in rows:
        (o50, o99), (n50, n99) = percentiles(old), percentiles(new)
        print(f"| {label} | {o50:.0f} / {o99:.0f} | {n50:.0f} / {n99:.0f} | {o50 / n50:.1f}x |")
    s50, s99 = percentiles(sim)
    print(f"| ExcavatorEnv.step (one control tick of physics) | {s50:.0f} / {s99:.0f} | "
          f"(same) | |")
    print("\nnew path, layer by layer (each includes the ones above it), N = 1:\n")
    print("| layer | p50 (µs) | p99 (µs) |\n|---|---|---|")
    for label, ts in layers.items():
        p50, p99 = percentiles(ts)
        print(f"| {label} | {p50:.0f} | {p99:.0f} |")

    print(f"\nclosed-loop {args.scenario} seed {args.seed} episodes (run_episode, truth recorded; "
          f"the controller tick timed inside the loop, beside the simulator):\n")
    print("| path | wall s | cpu s | simulated s | RTF wall | RTF cpu | controller tick in the loop "
          "p50 / p99 (µs) | of which Kernel.tick p50 (µs) |\n|---|---|---|---|---|---|---|---|")
    eps = {True: [], False: []}
    for _ in range(args.episodes):
        for old in (True, False):
            wall, cpu, simulated, ep, in_loop, kernel = episode(args.scenario, args.seed, old)
            eps[old].append((wall, cpu, simulated, ep))
            p50, p99 = percentiles(in_loop)
            k50 = f"{percentiles(kernel)[0]:.0f}" if kernel else "-"
            print(f"| {'old' if old else 'new'} | {wall:.2f} | {cpu:.2f} | {simulated:.2f} | "
                  f"{simulated / wall:.1f}x | {simulated / cpu:.1f}x | {p50:.0f} / {p99:.0f} | "
                  f"{k50} |")
    walls = {old: np.median([e[0] for e in v]) for old, v in eps.items()}
    same = all(same_trajectory(e[3], eps[True][0][3]) for v in eps.values() for e in v)
    print(f"\nepisode wall time old / new (medians): {walls[True] / walls[False]:.2f}x; "
          f"trajectories identical: {same}")
    load1 = os.getloadavg()
    print(f"load average at the end {load1[0]:.1f} / {load1[1]:.1f} / {load1[2]:.1f}")

    if args.profile:
        from digfuzz.runtime import loop
        from digfuzz.runtime import safety as sf

        first, _ = loop._channels(loop.Commands.hold(1))
        state, ss = ctl.init(stream[0]), sf.init_safety(first)
        scfg = loop_cfg.safety()
        prof = cProfile.Profile()
        prof.enable()
        for obs in stream:
            state, ss, *_ = loop.control_tick(ctl, state, ss, obs, float(obs.t[0]), scfg)
        prof.disable()
        print(f"\nprofile of the new control tick, {len(stream)} ticks at N = 1 (tottime):")
        pstats.Stats(prof).sort_stats("tottime").print_stats(18)


if __name__ == "__main__":
    main()
