"""The digging controller and its kernel I/O on a stand-in kernel and a perfectly tracking
arm: scaling, one kernel call per tick for the batch, rule effects, events, modes."""

from __future__ import annotations

from dataclasses import dataclass, field
from dataclasses import replace as dataclasses_replace

import numpy as np
import pytest

from digfuzz.contract import Port, RoleBinding, Signature, State, Trace, load_profile
from digfuzz.runtime import digging as dg
from digfuzz.runtime.controller import Obs
from digfuzz.runtime.kernel_io import ContractError, KernelIo, signal_column
from digfuzz.sim import kinematics as kin

LAB = load_profile("lab")
ROLES = (RoleBinding("give_up", "return_to_start", "event"), RoleBinding("tries", "tries", "counter"),
         RoleBinding("obstacle", "obstacle", "fact"))
INPUTS = (Port("p3", 0.0, 1.0, (0.0, 15.0), "MPa", "arm.p_head"),
          Port("θ3", 0.0, 1.0, (-0.79, 2.33), "rad", "arm.theta"),
          Port("Δp3", 0.0, 1.0, (-5.0, 5.0), "MPa", "arm.dp_head"))


def signature(outputs=(("Δz", "tip.dz"), ("Δvx", "tip.dvx")), inputs=INPUTS) -> Signature:
    """A stand-in kernel's signature, bound to the lab profile."""
    return Signature("stand-in", "lab", inputs, tuple(Port(n, -1.0, 1.0, binding=c) for n, c in outputs),
                     ("obstacle",), ("return_to_start",), ("tries",), ROLES)


SIG = signature()


def quiet_trace(n, n_outputs):
    """The trace of a tick in which nothing is seen, raised or counted."""
    return Trace(rules=np.zeros((n, 1)), facts=np.zeros((n, 1)), events=np.zeros((n, 1), bool),
                 counters=np.zeros((n, 1), int), status=np.zeros((n, n_outputs), np.int32))


def fake_state(ticks=None) -> State:
    """A stand-in kernel's State: no counters or held outputs of its own; a tick count in
    `counts` where the stand-in keeps one."""
    return State(counts=ticks, prev=None, since=None, hold=None)


class StandIn:
    """step and named from step_traced, as every kernel form has them (contract.KernelLike)."""

    def step(self, state, x):
        return self.step_traced(state, x)[:2]

    def named(self, y) -> dict:
        return {p.name: y[:, o] for o, p in enumerate(self.signature.outputs)}


PLAN = dg.DigPlan(start=(2.1, 0.25), depth=0.1, length=0.8, speed=0.12, pitch=-2.05)


@dataclass
class FakeKernel(StandIn):
    """Δz = dz_out while the scaled p3 exceeds 0.6; raises return_to_start when asked."""

    dz_out: float = 0.0
    give_up_at: int = -1
    calls: int = 0
    seen: list = field(default_factory=list)
    signature: Signature = SIG

    @property
    def event_names(self):  # what the frozen baseline runtime reads
        return self.signature.events

    @property
    def counter_names(self):
        return self.signature.counters

    def init_state(self, n):
        return fake_state(0)

    def step_traced(self, state, x):
        if isinstance(x, dict):  # the frozen baseline runtime calls it with a dict
            x = np.column_stack([x[p.name] for p in self.signature.inputs])
        self.calls += 1
        self.seen.append({p.name: np.array(x[:, j]) for j, p in enumerate(self.signature.inputs)})
        n = len(x)
        hot = x[:, 0] > 0.6
        y = np.column_stack([np.where(hot, self.dz_out, 0.0), np.zeros(n)])  # Δz, Δvx
        k = state.counts + 1
        ev = np.full((n, 1), k == self.give_up_at)
        trace = Trace(rules=np.zeros((n, 1)), facts=hot[:, None].astype(float), events=ev,
                      counters=np.full((n, 1), 3 if k >= self.give_up_at > 0 else 0),
                      status=np.zeros((n, 2), np.int32))
        return fake_state(k), y, trace


def obs_at(rz: np.ndarray, p3: np.ndarray, t: float) -> Obs:
    """A batch of machines whose tips sit exactly on ``rz`` (perfect tracking)."""
    n = len(rz)
    theta = np.array([[0.0, *kin.ik(r, z, PLAN.pitch)] for r, z in rz])
    p_head = np.column_stack([np.full(n, 1e6), p3, np.full(n, 1e6)])
    return Obs(t=np.full(n, t), p_head=p_head, p_rod=np.zeros((n, 3)), theta=theta,
               theta_dot=np.zeros((n, 4)), tip_rz=np.array(rz, float), sonar_range=np.full(n, 4.0),
               sonar_valid=np.zeros(n, bool), fill=np.zeros(n))


def run(kernel, n=2, ticks=1200, p3=2e6):
    cfg = dg.DiggingConfig(kernel=kernel, profile=LAB, plan=PLAN)
    start = np.tile(PLAN.waypoints()[0], (n, 1))
    obs = obs_at(start, np.full(n, p3), 0.0)
    state = dg.init_dig(cfg, obs)
    traces = []
    for k in range(ticks):
        state, cmds, trace = dg.dig_step(cfg, state, obs)
        traces.append(trace)
        obs = obs_at(state.target, np.full(n, p3), (k + 1) * cfg.dt)
    return state, traces


def test_inputs_are_scaled_with_the_declared_units():
    obs = obs_at(np.array([[2.0, -0.1]]), np.array([7.5e6]), 0.0)
    dp = np.array([[0.0, 2.5e6, 0.0]])
    x = KernelIo.build(FakeKernel(), LAB).inputs(obs, dp)[0]
    assert x[0] == pytest.approx(0.5)
    assert x[2] == pytest.approx(0.75)
    assert x[1] == pytest.approx((obs.theta[0, 2] + 0.79) / 3.12)


@pytest.mark.parametrize("signal,field,col", [("boom.p_head", "p_head", 0), ("bucket.dp_head", "dp", 2),
                                              ("arm.theta", "theta", 2), ("bucket.theta", "theta", 3),
                                              ("arm.dp_head", "dp", 1), ("bucket.p_rod", "p_rod", 2),
                                              ("bucket.fill", "fill", None)])
def test_each_profile_signal_reads_its_observation(signal, field, col):
    obs = obs_at(np.array([[2.0, -0.1]]), np.array([3e6]), 0.0)
    obs = Obs(**{**obs.__dict__, "p_rod": np.array([[4.0, 5.0, 6.0]]), "fill": np.array([0.25])})
    dp = np.array([[1.0, 2.0, 3.0]])
    kernel = FakeKernel(signature=signature(inputs=(Port("x", 0.0, 1.0, binding=signal),)))
    got = KernelIo.build(kernel, LAB).inputs(obs, dp)[0, 0]
    want = dp if field == "dp" else getattr(obs, field)
    assert got == (want[0] if col is None else want[0, col])


def test_an_unknown_signal_or_an_unbound_part_is_a_contract_error():
    for sig in (signature(inputs=(Port("p3", 0.0, 1.0, binding="arm.p_hed"),)),
                signature(inputs=(Port("p3", 0.0, 1.0),)),
                signature(outputs=(("speed", None),)),
                dataclasses_replace(SIG, roles=ROLES[1:]),
                dataclasses_replace(SIG, machine="20t")):
        with pytest.raises(ContractError):
            KernelIo.build(FakeKernel(signature=sig), LAB)
    assert signal_column(LAB, "arm.p_head") == 1


def test_no_rule_action_follows_the_plan_and_finishes():
    kernel = FakeKernel()
    state, traces = run(kernel, n=3)
    assert kernel.calls == len(traces)  # one kernel call per tick for the whole batch
    assert all(len(x["p3"]) == 3 for x in kernel.seen)
    assert np.all(state.mode == dg.FINISHED)
    dev = dg.distance_to_path(PLAN.waypoints(), np.concatenate([t["target"] for t in traces]))
    assert dev.max() < 1e-9


def test_dz_output_lifts_the_target_and_relaxes_back():
    kernel = FakeKernel(dz_out=0.5)
    state, traces = run(kernel, n=1, ticks=50, p3=12e6)  # p3 = 0.8 of the universe
    dz = np.array([t["dz"][0] for t in traces])
    assert np.all(np.diff(dz) >= 0) and dz[1] > dz[0] > 0
    assert dz.max() == pytest.approx(dg.DiggingConfig(kernel, LAB, PLAN).dz_range[1])  # bounded
    kernel2 = FakeKernel(dz_out=0.0)
    cfg = dg.DiggingConfig(kernel=kernel2, profile=LAB, plan=PLAN)
    relaxed = dg.init_dig(cfg, obs_at(state.target, np.array([2e6]), 0.0))
    relaxed = dg.DigState(**{**relaxed.__dict__, "dz": np.array([0.1])})
    obs = obs_at(relaxed.target, np.array([2e6]), 0.0)
    for _ in range(int(cfg.relax_tau / cfg.dt)):
        relaxed, _, _ = dg.dig_step(cfg, relaxed, obs)
        obs = obs_at(relaxed.target, np.array([2e6]), 0.0)
    assert relaxed.dz[0] == pytest.approx(0.1 * np.exp(-1), rel=0.05)


def test_return_event_sends_the_bucket_back_to_the_start():
    kernel = FakeKernel(give_up_at=300)
    state, traces = run(kernel, n=1, ticks=1500)
    modes = np.array([t["mode"][0] for t in traces])
    assert modes[298] == dg.DIGGING and modes[299] == dg.RETURNING
    assert state.mode[0] == dg.RETURNED
    assert np.linalg.norm(state.target[0] - PLAN.waypoints()[0]) <= dg.DiggingConfig(kernel, LAB, PLAN).return_tol
    assert state.return_tries[0] == 0  # the counter as the rule read it: the tick before


def test_return_backs_out_along_the_drag_before_rising():
    kernel = FakeKernel(give_up_at=500)
    _, traces = run(kernel, n=1, ticks=1500)
    ret = [t["target"][0] for t in traces if t["mode"][0] == dg.RETURNING]
    z0 = ret[0][1]
    r_start = PLAN.waypoints()[0][0]
    backing = [p for p in ret if p[0] < r_start - 1e-3]
    assert backing and all(abs(p[1] - z0) < 1e-9 for p in backing)  # level while backing out
    assert ret[-1][1] > z0 + 0.2  # then up to the start height


def test_trajectory_files_and_plots(tmp_path):
    from digfuzz.experiments import log, plots
    from digfuzz.runtime.loop import Episode
    from digfuzz.experiments.verdicts import Context

    kernel = FakeKernel()
    _, traces = run(kernel, n=1, ticks=200)
    ep = Episode()
    for k, tr in enumerate(traces):
        ep.ticks.append({"t": np.array([k * 0.01]), "phase": np.array([0]), "tip_rz": tr["target"],
                         "dig_mode": tr["mode"], "dig_rules": np.zeros((1, 2)), "swing_d": np.array([np.inf]),
                         "theta": np.zeros((1, 4)), "theta_dot": np.zeros((1, 4))})
        ep.truth.append([{"clearance": 1.0}])
    ep.faults.append({"row": 0, "t": 0.5, "kind": "sensor_stale"})
    paths = log.write_episode(ep, tmp_path, "x", names={"dig_rules": ["1", "2 over"]}, meta={"ok": True})
    back = log.read_episode(paths["npz"])
    assert back["tip_rz"].shape == (200, 1, 2)
    header = paths["csv"].read_text().splitlines()[0].split(",")
    assert "dig_rules[2 over]" in header and "tip_rz[1]" in header
    assert '"sensor_stale"' in paths["json"].read_text()
    ctx = Context(name="S-a", label="follow", planned=PLAN.waypoints(), dd=0.15)
    for fn in (plots.plot_dig, plots.plot_transport):
        png = fn(ep, ctx, tmp_path / f"{fn.__name__}.png")
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@dataclass
class BackOffKernel(StandIn):
    """Δx = -0.5 every tick: the rules keep backing the tooth off (a stone that never gives)."""

    signature: Signature = signature(outputs=(("Δx", "tip.dx"),))

    def init_state(self, n):
        return fake_state()

    def step_traced(self, state, x):
        n = len(x)
        return state, np.full((n, 1), -0.5), quiet_trace(n, 1)


def test_the_plan_does_not_run_ahead_of_a_stalled_backed_off_tip():
    """Backing off moves the target behind the plan; the plan must not make up for it by
    running on along the path (it used to, and 'finished' the dig with the bucket stuck)."""
    cfg = dg.DiggingConfig(kernel=BackOffKernel(), profile=LAB, plan=PLAN)
    stuck = np.array([[PLAN.start[0] - 0.1, -PLAN.depth]])  # the tip held 10 cm into the drag
    state = dg.init_dig(cfg, obs_at(np.array([PLAN.waypoints()[0]]), np.array([2e6]), 0.0))
    state = dg.DigState(**{**state.__dict__, "s": np.array([0.35 + 0.08])})
    obs = obs_at(stuck, np.array([2e6]), 0.0)
    for _ in range(2000):  # 20 s, long enough to run the whole plan at the slowest speed
        state, _, _ = dg.dig_step(cfg, state, obs)
    base, tangent = dg.path_point(PLAN.waypoints(), state.s)
    ahead = float(np.sum((base - stuck) * tangent))
    assert state.mode[0] == dg.DIGGING
    assert ahead <= cfg.lead_max + cfg.run_ahead_max + cfg.speed_range[1] * cfg.dt
    assert state.dx[0] >= cfg.dx_range[0] - 1e-12  # the back-off is bounded too


@dataclass
class RecordingKernel(StandIn):
    """No rule action; keeps the Δp3 it was given, scaled back to MPa."""

    seen: list = field(default_factory=list)
    signature: Signature = SIG

    def init_state(self, n):
        return fake_state()

    def step_traced(self, state, x):
        self.seen.append(float(x[0, 2]) * 10.0 - 5.0)
        n = len(x)
        return state, np.zeros((n, 2)), quiet_trace(n, 2)


def _dp3_seen(p3_series, **cfg_kw):
    kernel = RecordingKernel()
    cfg = dg.DiggingConfig(kernel=kernel, profile=LAB, plan=PLAN, **cfg_kw)
    rz = np.array([PLAN.waypoints()[0]])
    state = dg.init_dig(cfg, obs_at(rz, np.array([p3_series[0]]), 0.0))
    for k, p3 in enumerate(p3_series):
        state, _, _ = dg.dig_step(cfg, state, obs_at(rz, np.array([p3]), k * cfg.dt))
    return np.array(kernel.seen)


def test_dp_between_window_means_ignores_a_one_sample_rattle_but_keeps_a_rise():
    rattle = np.full(40, 7e6)
    rattle[20] = 9.5e6  # one 10 ms spike of 2.5 MPa: a contact rattle
    literal = _dp3_seen(rattle, dp_mean=False)
    mean = _dp3_seen(rattle)
    assert literal.max() == pytest.approx(2.5)  # reads as a sharp rise ("Δp3 is L" from 1.7)
    assert mean.max() == pytest.approx(2.5 / 5)
    step = np.concatenate([np.full(20, 7e6), np.full(20, 10e6)])  # a stone: +3 MPa and it stays
    assert _dp3_seen(step).max() == pytest.approx(3.0)
    assert _dp3_seen(step, dp_mean=False).max() == pytest.approx(3.0)


def test_the_way_back_waits_for_a_tip_that_does_not_follow():
    """A jammed bucket (the tip does not move) must not see its return target run off up to
    the start: that lifted a lip still under the stone and wedged it."""
    kernel = FakeKernel(give_up_at=1)
    cfg = dg.DiggingConfig(kernel=kernel, profile=LAB, plan=PLAN)
    stuck = np.array([[PLAN.start[0] - 0.1, -PLAN.depth]])
    state = dg.init_dig(cfg, obs_at(stuck, np.array([2e6]), 0.0))
    entry = PLAN.start[1] + PLAN.depth
    state = dg.DigState(**{**state.__dict__, "target": stuck.copy(), "s": np.array([entry + 0.1])})
    obs = obs_at(stuck, np.array([2e6]), 0.0)
    for _ in range(300):
        state, _, _ = dg.dig_step(cfg, state, obs)
    assert state.mode[0] == dg.RETURNING
    assert np.linalg.norm(state.target[0] - stuck[0]) <= cfg.return_lead + cfg.return_speed * cfg.dt


def test_the_way_back_starts_from_the_tip_not_from_an_unreached_dig_target():
    """The rules had lifted the dig target 6 cm above a jammed tip when rule 5 gave up: the
    way back, waiting for the tip to come within return_lead of its target, never started."""
    kernel = FakeKernel(give_up_at=3)
    cfg = dg.DiggingConfig(kernel=kernel, profile=LAB, plan=PLAN)
    stuck = np.array([[PLAN.start[0] - 0.1, -PLAN.depth]])
    entry = PLAN.start[1] + PLAN.depth
    state = dg.init_dig(cfg, obs_at(stuck, np.array([2e6]), 0.0))
    state = dg.DigState(**{**state.__dict__, "s": np.array([entry + 0.1]), "dz": np.array([0.06])})
    obs = obs_at(stuck, np.array([2e6]), 0.0)
    targets = []
    for _ in range(3):
        state, _, trace = dg.dig_step(cfg, state, obs)
        targets.append(trace["target"][0].copy())
    assert state.mode[0] == dg.RETURNING
    assert np.linalg.norm(targets[-1] - stuck[0]) <= cfg.return_speed * cfg.dt + 1e-12
    tip = stuck.copy()
    for _ in range(40):  # the tip follows: the way back goes on, level at the tip's depth
        state, _, _ = dg.dig_step(cfg, state, obs_at(tip, np.array([2e6]), 0.0))
        tip = state.target.copy()
    assert tip[0, 0] > stuck[0, 0] + 0.05 and abs(tip[0, 1] - stuck[0, 1]) < 1e-9


def test_a_back_off_on_the_entry_moves_the_target_back_along_the_drag_not_up():
    """Δx is the tooth's increment in the dig direction (the drag's): on the vertical entry
    a back-off puts the target behind the plan point in r, at the plan point's height."""
    cfg = dg.DiggingConfig(kernel=BackOffKernel(), profile=LAB, plan=PLAN)
    on_entry = 0.2  # m along the plan: 20 cm down the 0.35 m entry
    state = dg.init_dig(cfg, obs_at(np.array([PLAN.waypoints()[0]]), np.array([2e6]), 0.0))
    state = dg.DigState(**{**state.__dict__, "s": np.array([on_entry])})
    state, _, _ = dg.dig_step(cfg, state, obs_at(np.array(state.target), np.array([2e6]), 0.0))
    base, tangent = dg.path_point(PLAN.waypoints(), state.s)
    assert tangent[0] == pytest.approx([0.0, -1.0])  # still on the entry
    assert state.dx[0] < 0.0
    drag = cfg.path.tangent[-1]
    assert state.target[0, 0] - base[0, 0] == pytest.approx(state.dx[0] * drag[0])
    assert state.target[0, 0] > base[0, 0]  # away from the machine
    assert state.target[0, 1] == pytest.approx(base[0, 1] + state.dz[0])


def _lead_while_pushed_down(tip_above: float, **cfg_kw):
    """(the target's lead over a held tip along the drag, its height below the tip) after 1 s
    of FakeKernel's Δz = -1, the tip held on the drag ``tip_above`` m above the plan."""
    cfg = dg.DiggingConfig(kernel=FakeKernel(dz_out=-1.0), profile=LAB, plan=PLAN, **cfg_kw)
    held = np.array([[PLAN.start[0] - 0.3, -PLAN.depth + tip_above]])
    obs = obs_at(held, np.array([12e6]), 0.0)  # p3 above FakeKernel's 0.6: it pushes down
    state = dg.init_dig(cfg, obs)
    state = dg.DigState(**{**state.__dict__, "s": np.array([0.35 + 0.3])})  # on the drag, at the tip
    for _ in range(100):
        state, _, _ = dg.dig_step(cfg, state, obs)
    drag = cfg.path.last_tangent
    return float((state.target[0] - held[0]) @ drag), float(held[0, 1] - state.target[0, 1])


def test_a_dive_cap_keeps_the_target_from_leading_a_diving_tip_by_more_than_dive_lead():
    """With dive_lead set, a target more than dive_gate below the tip leads it along the drag
    by at most dive_lead; its height is the rules' as without the cap (DigRetune of the 20 t
    machine sets it; the lab rig has none)."""
    free_lead, free_below = _lead_while_pushed_down(0.0)
    assert dg.DiggingConfig.dive_lead is None  # the lab default: no cap
    assert free_below > 0.1  # the rules took the target 10 cm and more under the tip
    assert free_lead > 0.015  # and the plan leads the held tip by about lead_max
    lead, below = _lead_while_pushed_down(0.0, dive_gate=0.02, dive_lead=0.005)
    assert lead == pytest.approx(0.005, abs=1e-12)
    assert below == pytest.approx(free_below, abs=1e-12)


def test_the_dive_cap_leaves_a_target_within_dive_gate_of_the_tip():
    """Not diving (the target within dive_gate below the tip), the target leads as without
    the cap."""
    free = _lead_while_pushed_down(0.0, dz_range=(-0.01, 0.45))
    capped = _lead_while_pushed_down(0.0, dz_range=(-0.01, 0.45), dive_gate=0.02, dive_lead=0.005)
    assert capped == pytest.approx(free, abs=1e-12)
    assert free[0] > 0.005


LAB_MACHINE = dg.arm.ArmConfig().machine


@dataclass
class CurlKernel(FakeKernel):
    """FakeKernel with a third output, Δc on bucket.dcurl: curl_out while p3 is hot."""

    curl_out: float = 0.0
    signature: Signature = signature((("Δz", "tip.dz"), ("Δvx", "tip.dvx"), ("Δc", "bucket.dcurl")))

    def step_traced(self, state, x):
        state, y, trace = super().step_traced(state, x)
        trace = trace._replace(status=np.zeros((len(x), 3), np.int32))
        return state, np.column_stack([y, np.where(x[:, 0] > 0.6, self.curl_out, 0.0)]), trace


def _curl_run(curl_out: float, ticks: int, p3=12e6):
    kernel = CurlKernel(curl_out=curl_out)
    return run(kernel, n=1, ticks=ticks, p3=p3)


def test_a_curl_output_closes_the_bucket_about_its_pivot_at_its_channels_gain_and_bound():
    """Δc on bucket.dcurl moves the curl offset by the channel's gain a tick (0.01 rad at 1),
    bounded by curl_range; the joint targets turn the bucket about the pivot the uncurled
    pose puts, to the plan's pitch less the curl."""
    gain = LAB.channel("bucket.dcurl").gain
    cfg = dg.DiggingConfig(kernel=None, profile=LAB, plan=PLAN)
    state, traces = _curl_run(1.0, 20)
    curl = np.array([t["curl"][0] for t in traces])
    relax = 1 - cfg.dt / cfg.relax_tau
    assert curl[0] == pytest.approx(gain * relax)
    assert np.all(np.diff(curl) > 0)
    r, z, pitch = kin.fk([0.0, *state.joints[0]], LAB_MACHINE)
    lk = LAB_MACHINE.lengths[2]
    assert pitch == pytest.approx(PLAN.pitch - state.curl[0], abs=1e-9)
    pivot = np.array([r, z]) - lk * np.array([np.cos(pitch), np.sin(pitch)])
    uncurled = state.target[0] - lk * np.array([np.cos(PLAN.pitch), np.sin(PLAN.pitch)])
    assert pivot == pytest.approx(uncurled, abs=1e-9)
    state, _ = _curl_run(1.0, 300)
    assert state.curl[0] == pytest.approx(cfg.curl_range[1])  # bounded: 0.8 rad closed at most


def test_a_negative_curl_never_opens_the_bucket_past_the_plans_pitch():
    state, traces = _curl_run(-1.0, 50)
    assert max(abs(t["curl"][0]) for t in traces) == 0.0
    r, z, pitch = kin.fk([0.0, *state.joints[0]], LAB_MACHINE)
    assert pitch == pytest.approx(PLAN.pitch, abs=1e-9)


def test_without_a_curl_channel_the_curl_stays_zero_and_the_commands_are_the_uncurled_ones():
    """A ruleset that drives no bucket.dcurl (the lab one) digs at the plan's pitch, with the
    same joint targets as before the channel existed."""
    state, traces = run(FakeKernel(dz_out=0.5), n=2, ticks=100, p3=12e6)
    assert all(np.count_nonzero(t["curl"]) == 0 for t in traces)
    cfg = dg.DiggingConfig(kernel=FakeKernel(), profile=LAB, plan=PLAN)
    rzp = np.column_stack([state.target, np.full(2, PLAN.pitch)])
    joints, _ = dg.arm.joint_targets(rzp, state.joints, cfg.arm)
    assert np.array_equal(joints, state.joints)


def test_the_way_back_opens_a_closed_bucket_and_keeps_up_with_its_tip():
    """A bucket closed by the rules, then given up on: the way back opens it at return_open
    and compares the tip with its target at the plan's pitch (``uncurled_tip``), so it backs
    out and arrives at the start. The tips here sit where the arm is sent (``commanded_tip``),
    closed by the curl."""
    kernel = CurlKernel(curl_out=1.0, give_up_at=400)  # on the drag: a way back of seconds
    cfg = dg.DiggingConfig(kernel=kernel, profile=LAB, plan=PLAN)

    def obs_at_pose(rz, curl, t):
        theta = np.array([[0.0, *kin.ik(r, z, PLAN.pitch - c)] for (r, z), c in zip(rz, curl)])
        return dataclasses_replace(obs_at(rz, np.array([12e6]), t), theta=theta)

    state = dg.init_dig(cfg, obs_at(np.array([PLAN.waypoints()[0]]), np.array([12e6]), 0.0))
    obs = obs_at_pose(dg.commanded_tip(cfg, state), state.curl, 0.0)
    curls, modes = [], []
    for k in range(1500):
        state, _, trace = dg.dig_step(cfg, state, obs)
        curls.append(state.curl[0])
        modes.append(state.mode[0])
        obs = obs_at_pose(dg.commanded_tip(cfg, state), state.curl, (k + 1) * cfg.dt)
    curls, modes = np.array(curls), np.array(modes)
    back = int(np.argmax(modes == dg.RETURNING))
    assert curls[back - 1] == pytest.approx(cfg.curl_range[1])  # closed while digging
    opening = curls[back:back + 100]
    assert np.all(np.diff(opening[opening > 0]) <= -cfg.return_open * cfg.dt + 1e-12)
    assert np.all(modes[back:back + 100] == dg.RETURNING)
    assert curls[back + 100] == 0.0  # open within a second
    assert modes[-1] == dg.RETURNED  # and back at the start
    uncurled = dg.uncurled_tip(cfg, obs, state.curl)
    assert uncurled == pytest.approx(state.target, abs=1e-12)
