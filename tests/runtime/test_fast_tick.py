"""The fast controller tick against the runtime as it was before it (tests/runtime/baseline):
the same commands, traces, safety bits, fault records and states, bit for bit, tick after
tick - on synthetic sensor streams with faulted rows (digging, every mode) and in closed
loop with the simulator (the new path drives, the old one shadows it on the same
observations)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import digfuzz
from digfuzz import rulesets
from digfuzz.experiments.episode import prepare
from digfuzz.runtime import digging as dg
from digfuzz.runtime import loop
from digfuzz.runtime.controller import Obs, stack
from digfuzz.contract import load_profile
from digfuzz.sim import kinematics as kin
from digfuzz.sim.env import Command

from .baseline import convert
from .baseline import digging as old_dg
from .baseline import loop as old_loop
from .baseline import safety as old_sf
from .test_digging_unit import LAB, PLAN, FakeKernel


# trace entries the runtime added since the baseline (the digger's and the loop's names): the
# curl, which no kernel here drives (the lab rules have no curl), so it stays zero all along
ADDED = {"curl", "dig_curl"}


def assert_same(new, old, where="", kernel=None):
    """Equal values, dtypes, shapes, NaNs and signs of zero, through dicts, lists and
    dataclasses; a kernel state is compared unpacked (kernel: the fast path's Tick)."""
    if dataclasses.is_dataclass(new) and not isinstance(new, type):
        for f in dataclasses.fields(old):
            a, b = getattr(new, f.name), getattr(old, f.name)
            if f.name == "kernel" and kernel is not None:
                a = kernel.unpack_state(a)
            assert_same(a, b, f"{where}.{f.name}", kernel)
        return
    if isinstance(old, dict):
        added = {k: new[k] for k in set(new) - set(old) if k in ADDED}
        assert sorted(set(new) - set(added)) == sorted(old), (where, sorted(new), sorted(old))
        for key, value in added.items():  # what the old path had no channel for stays at rest
            assert np.count_nonzero(np.asarray(value)) == 0, f"{where}.{key}"
        for key in old:
            assert_same(new[key], old[key], f"{where}.{key}", kernel)
        return
    if isinstance(old, tuple):
        assert isinstance(new, tuple) and len(new) == len(old), where
        for k, (a, b) in enumerate(zip(new, old)):
            assert_same(a, b, f"{where}[{k}]", kernel)
        return
    if isinstance(old, list):
        assert new == old, where
        return
    if old is None or new is None:
        assert new is None and old is None, where
        return
    a, b = np.asarray(new), np.asarray(old)
    assert (a.dtype, a.shape) == (b.dtype, b.shape), (where, a.dtype, a.shape, b.dtype, b.shape)
    assert np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"), where
    if a.dtype.kind == "f":
        assert np.array_equal(np.signbit(a), np.signbit(b)), (where, "sign of zero")


@pytest.fixture(scope="module")
def arm_digging():
    kernel = digfuzz.compile(digfuzz.load(rulesets.path("arm_digging")))
    return kernel, load_profile("lab")


def _stream(rows: int, ticks: int, seed: int):
    """Per tick: tip offsets from the target, head pressures, fill; stones as pressure
    ramps (the obstacle fact, tries, give-up) in row 0, NaN and inf in rows 1 and 2."""
    rng = np.random.default_rng(seed)
    lag = rng.normal(0.0, 0.004, (ticks, rows, 2))
    lag[300:420, :, 0] += 0.05  # the tip held back: the plan waits
    p = np.full((ticks, rows, 3), 3e6) + rng.normal(0.0, 2e5, (ticks, rows, 3))
    k = np.arange(ticks)
    # sharp rises to ~19 MPa, a try each (the counter's gap is 150 ticks): four, then give up
    p[:, 0, 1] += np.where((k % 155) < 40, 4e5 * (k % 155), 0.0)
    fill = np.minimum(1.0, k / (ticks - 50.0))[:, None] * np.ones(rows)
    if rows > 2:
        p[500:503, 1, 0] = np.nan
        p[700, 2, 2] = np.inf
        lag[800:805, 2, 1] = np.nan
    return lag, p, fill


def _obs(target, lag, p, fill, t):
    rz = target + lag
    theta = np.array([[0.0, *(kin.ik_or_none(r, z, PLAN.pitch) or (np.nan,) * 3)]
                      for r, z in np.nan_to_num(rz, nan=2.0)])
    rz = np.where(np.isnan(lag), np.nan, rz)
    n = len(rz)
    return Obs(t=np.full(n, t), p_head=p, p_rod=np.zeros((n, 3)), theta=theta,
               theta_dot=np.zeros((n, 4)), tip_rz=rz, sonar_range=np.full(n, 4.0),
               sonar_valid=np.zeros(n, bool), fill=fill)


def _run_dig_pair(new_cfg, old_cfg, rows=3, ticks=1000, seed=0):
    lag, p, fill = _stream(rows, ticks, seed)
    start = np.tile(PLAN.waypoints()[0], (rows, 1))
    obs = _obs(start, lag[0] * 0, p[0], fill[0], 0.0)
    new, old = dg.init_dig(new_cfg, obs), old_dg.init_dig(old_cfg, obs)
    tick = new_cfg.kernel.tick(rows, new_cfg.trace_rules) if new_cfg.kio.fast else None
    modes = set()
    for k in range(ticks):
        obs = _obs(new.target, lag[k], p[k], fill[k], k * new_cfg.dt)
        new, cmds, trace = dg.dig_step(new_cfg, new, obs)
        old, old_cmds, old_trace = old_dg.dig_step(old_cfg, old, obs)
        assert_same(cmds, old_cmds, f"tick {k}: cmds")
        assert_same(trace, old_trace, f"tick {k}: trace")
        assert_same(new, old, f"tick {k}: state", tick)
        modes.update(new.mode.tolist())
    return modes


@pytest.mark.parametrize("fast", [True, False])
def test_dig_step_is_the_old_dig_step_bit_for_bit(arm_digging, fast):
    kernel, profile = arm_digging
    cfg = dg.DiggingConfig(kernel=kernel, profile=profile, plan=PLAN, fast_kernel=fast)
    assert cfg.kio.fast is fast
    modes = _run_dig_pair(cfg, convert.dig_config(cfg))
    assert modes == {dg.DIGGING, dg.RETURNING, dg.RETURNED, dg.FINISHED}  # every branch ran


def test_dig_step_without_the_rule_trace(arm_digging):
    kernel, profile = arm_digging
    cfg = dg.DiggingConfig(kernel=kernel, profile=profile, plan=PLAN, trace_rules=False)
    obs = _obs(np.tile(PLAN.waypoints()[0], (2, 1)), np.zeros((2, 2)), np.full((2, 3), 3e6),
               np.zeros(2), 0.0)
    full = dg.DiggingConfig(kernel=kernel, profile=profile, plan=PLAN)
    _, _, ta = dg.dig_step(cfg, dg.init_dig(cfg, obs), obs)
    _, _, tb = dg.dig_step(full, dg.init_dig(full, obs), obs)
    assert ta["rules"] is None and tb["rules"].shape == (2, kernel.ir.n_rules)
    assert_same({k: v for k, v in ta.items() if k != "rules"},
                {k: v for k, v in tb.items() if k != "rules"})


def test_a_stand_in_kernel_goes_the_old_way_with_the_same_results():
    """A kernel with only a signature, init_state, step and step_traced (the unit tests'
    fakes) goes through step_traced."""
    kernels = FakeKernel(dz_out=0.5, give_up_at=400), FakeKernel(dz_out=0.5, give_up_at=400)
    cfg = dg.DiggingConfig(kernel=kernels[0], profile=LAB, plan=PLAN)
    assert not cfg.kio.fast
    old_cfg = convert.dig_config(dataclasses.replace(cfg, kernel=kernels[1]))
    lag, p, fill = _stream(2, 900, 1)
    obs = _obs(np.tile(PLAN.waypoints()[0], (2, 1)), lag[0], p[0], fill[0], 0.0)
    new, old = dg.init_dig(cfg, obs), old_dg.init_dig(old_cfg, obs)
    for k in range(900):
        obs = _obs(new.target, lag[k], p[k], fill[k], k * cfg.dt)
        new, cmds, trace = dg.dig_step(cfg, new, obs)
        old, old_cmds, old_trace = old_dg.dig_step(old_cfg, old, obs)
        assert_same((cmds, trace, new), (old_cmds, old_trace, old), f"tick {k}")
    for seen_new, seen_old in zip(kernels[0].seen, kernels[1].seen):
        assert_same(seen_new, seen_old)


def _safety_pair(rows, ticks, seed):
    """safety_step, new and old, on random commands with non-finite channels, stale stamps
    and sonar faults during transport."""
    from digfuzz.runtime import safety as sf

    rng = np.random.default_rng(seed)
    cfg = loop.LoopConfig().safety()
    old_cfg = old_sf.SafetyConfig(**dataclasses.asdict(cfg))
    first = np.zeros((rows, loop.N_CHANNELS))
    new, old = sf.init_safety(first), old_sf.init_safety(first)
    for k in range(ticks):
        cmd = rng.normal(0.0, 0.5, (rows, loop.N_CHANNELS)) * [1, 1, 1, 1e4, 1]
        cmd[rng.random((rows, loop.N_CHANNELS)) < 0.02] = np.nan
        sensors = rng.normal(size=(rows, 17))
        sensors[rng.random((rows, 17)) < 0.005] = np.inf
        stamp = np.full(rows, k * 0.01) - (rng.random(rows) < 0.01) * 0.1
        sonar = np.where(rng.random(rows) < 0.05, np.nan, rng.uniform(0.0, 2.0, rows))
        transport = rng.random(rows) < 0.5
        kw = {"sensors": sensors, "stamp": stamp, "sonar": sonar, "in_transport": transport,
              "now": k * 0.01}
        new, safe, bits, faults = sf.safety_step(new, cmd, cfg=cfg, **kw)
        old, old_safe, old_bits, old_faults = old_sf.safety_step(old, cmd, cfg=old_cfg, **kw)
        assert_same((safe, bits, faults), (old_safe, old_bits, old_faults), f"tick {k}")
        assert_same(new, old, f"tick {k}: state")
    return new


def test_safety_step_is_the_old_one_bit_for_bit():
    state = _safety_pair(rows=4, ticks=400, seed=3)
    assert state.stopped.any()  # the latch ran too


def _shadow(name, seed, max_ticks):
    """Closed loop: the new control tick drives the simulator, the old controller and
    safety layer run beside it on the same observations; every tick must agree."""
    env, ctl, loop_cfg, _, _ = prepare(name, seed)
    old_ctl = convert.controller(ctl)
    old_cfg = convert.loop_config(loop_cfg)
    scfg, old_scfg = loop_cfg.safety(), old_cfg.safety()
    tick = None
    try:
        obs = stack([env.reset(seed=seed)])
        state, old = ctl.init(obs), old_ctl.init(obs)
        first, _ = loop._channels(loop.Commands.hold(1))
        sstate, old_sstate = loop.sf.init_safety(first), old_sf.init_safety(first)
        if ctl.cfg.dig is not None:
            tick = ctl.cfg.dig.kernel.tick(1, ctl.cfg.dig.trace_rules)
        phases = set()
        for k in range(max_ticks):
            now = float(obs.t[0])
            state, sstate, out, trace, bits, faults = loop.control_tick(
                ctl, state, sstate, obs, now, scfg)
            old, old_sstate, old_out, old_trace, old_bits, old_faults = old_control_tick(
                old_ctl, old, old_sstate, obs, now, old_scfg)
            assert_same((out, trace, bits, faults), (old_out, old_trace, old_bits, old_faults),
                        f"tick {k}")
            assert_same(state.dig, old.dig, f"tick {k}: dig state", tick)
            assert_same(dataclasses.replace(state, dig=None), dataclasses.replace(old, dig=None),
                        f"tick {k}: cycle state")
            assert_same(sstate, old_sstate, f"tick {k}: safety state")
            phases.update(trace["phase"].tolist())
            if np.all(np.isin(trace["phase"], (5, 6))):
                break
            obs = stack([env.step(Command(**out.row(0)))])
    finally:
        env.close()
    return phases


def old_control_tick(controller, state, sstate, obs, now, scfg):
    """The old loop's per-tick lines (baseline/loop.py run_episode), as one function."""
    state, cmds, trace = controller.step(state, obs)
    phase = trace.get("phase", np.zeros(obs.batch, int))
    ch, use_torque = old_loop._channels(cmds)
    sstate, safe, bits, faults = old_sf.safety_step(
        sstate, ch, sensors=old_loop._sensors(obs), stamp=obs.t,
        sonar=old_loop._sonar_reading(obs), in_transport=old_loop.cycle.in_transport(phase),
        now=now, cfg=scfg)
    held = sstate.stopped | ((bits & old_sf.HOLD_BITS) != 0)
    out = old_loop.Commands(safe[:, :3], np.where(use_torque & ~held, safe[:, 3], np.nan),
                            np.where(use_torque & ~held, np.nan, safe[:, 4]))
    return state, sstate, out, trace, bits, faults


@pytest.mark.parametrize("name,seed", [("S-d", 0), ("T-2", 0)])
def test_closed_loop_ticks_are_the_old_ticks(name, seed):
    phases = _shadow(name, seed, max_ticks=3000)
    assert 5 in phases  # the cycle ran to its end (done)
