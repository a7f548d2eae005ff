"""The scenarios on the 20 t machine ("S-a@20t"): every one loads, is the lab file with its
lengths scaled by the machine's reach and its dig speed by its tip-speed factor, keeps the lab's
relation of the bucket lip to the stone's top, lies inside the 20 t workspace (inverse kinematics
within the joint limits along the dig path, at the carry and dump poses, obstacles on the
swing arc), and runs in closed loop to its verdict."""

from __future__ import annotations

import math
import shutil
import tomllib

import numpy as np
import pytest

from digfuzz.sim import kinematics
from digfuzz.sim.config import CAT320, LAB, Scale
from digfuzz.sim.scenarios import (LENGTH_KEYS, SCENARIO_DIR, SCHEMA, SPEED_KEYS, ScenarioFileError,
                                   list_scenarios, load_scenario, on_machine, overlay_path,
                                   split_name)
from digfuzz.sim.urdf import lip_end

MACHINE = "20t"
NAMES = list_scenarios(MACHINE)
DIG = [n for n in NAMES if n.startswith("S-")]
TRANSPORT = [n for n in NAMES if n.startswith("T-")]
SCALE = Scale.between(CAT320, LAB).length
SPEED = Scale.between(CAT320, LAB).factor("tip speed")
JITTER_SEEDS = (None, 0, 1, 2, 3)
# m, the runtime keeps its joint targets this far inside the limits (runtime.arm.ArmConfig.margin)
ARM_MARGIN = 0.02


def within(theta, margin=0.0) -> bool:
    t = np.asarray(theta, float)[-3:]
    lo = np.asarray(CAT320.joint_lower[1:]) + margin
    hi = np.asarray(CAT320.joint_upper[1:]) - margin
    return bool(np.all((lo <= t) & (t <= hi)))


def test_every_lab_scenario_has_a_20t_name():
    assert NAMES == [f"{n}@{MACHINE}" for n in list_scenarios()]
    assert split_name("S-c@20t") == ("S-c", "20t") and split_name("S-c") == ("S-c", None)


@pytest.mark.parametrize("name", NAMES)
def test_loads_on_the_20t_machine(name):
    s = load_scenario(name, jitter_seed=3)
    assert s.name == name and s.env_config.machine == MACHINE
    assert s == load_scenario(split_name(name)[0], jitter_seed=3, machine=MACHINE)
    assert kinematics.within_limits(s.env_config.initial_theta, CAT320)


def test_the_machine_may_be_named_once_or_twice_but_not_two_ways():
    assert load_scenario("S-b@20t", machine="20t") == load_scenario("S-b@20t")
    with pytest.raises(ValueError, match="names machine"):
        load_scenario("S-b@20t", machine="lab")
    with pytest.raises(ValueError, match="unknown machine"):
        load_scenario("S-b@30t")
    with pytest.raises(ValueError, match="names machine"):
        on_machine("S-b@20t", "lab")
    assert load_scenario("S-b", machine="lab") == load_scenario("S-b")


def test_overlays_replace_only_what_their_file_has(tmp_path):
    """The shipped overlays load; one that adds a key, a table, a [scenario] or a rock, or
    names an unknown key, is an error naming it."""
    shutil.copytree(SCENARIO_DIR, tmp_path, dirs_exist_ok=True)
    target = overlay_path(tmp_path, MACHINE, "S-c")
    shipped = target.read_text(encoding="utf-8")
    assert load_scenario("S-c@20t", directory=tmp_path) == load_scenario("S-c@20t")
    for edit, words in [
        (shipped + "\n[dig]\n", ["20t/S-c.toml"]),  # a table twice: not TOML
        (shipped.replace("depth = 0.25", "depht = 0.25"), ["20t/S-c.toml", "depht"]),
        (shipped + "\n[[obstacles]]\nradius = 1.0\n", ["obstacles", "base file lacks"]),
        (shipped + "\n[scenario]\nsoil = \"loam\"\n", ["cannot set [scenario]"]),
        (shipped + "\n[[rocks]]\ntop_depth = 0.2\n", ["2 rocks table(s)", "base file 1"]),
        (shipped + "\n[jitter]\n\"dig.start_r\" = [-0.1, 0.1]\n", ["dig.start_r", "never adds"]),
    ]:
        target.write_text(edit, encoding="utf-8")
        with pytest.raises((ScenarioFileError, tomllib.TOMLDecodeError)) as info:
            load_scenario("S-c@20t", directory=tmp_path)
        if isinstance(info.value, ScenarioFileError):
            for word in words:
                assert word in str(info.value)


def test_length_keys_are_keys_of_the_schema():
    for table, keys in LENGTH_KEYS.items():
        assert keys <= SCHEMA[table], table
    for table, keys in SPEED_KEYS.items():
        assert keys <= SCHEMA[table] and not keys & LENGTH_KEYS.get(table, frozenset()), table


def overlay(name: str) -> dict:
    """The 20t overlay of a lab scenario ({} where the scaled file is used as it is)."""
    path = overlay_path(SCENARIO_DIR, MACHINE, name)
    return tomllib.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}


@pytest.mark.parametrize("name", list_scenarios())
def test_lengths_scale_by_the_reach_and_angles_do_not(name):
    lab, big = load_scenario(name, jitter_seed=1), load_scenario(f"{name}@{MACHINE}", jitter_seed=1)
    over = overlay(name)
    if lab.dig is not None:
        for key in ("start_r", "depth", "length", "speed"):
            factor = SPEED if key == "speed" else SCALE  # a tip speed: what the arm allows
            want = over.get("dig", {}).get(key, factor * getattr(lab.dig, key))
            assert getattr(big.dig, key) == pytest.approx(want), key
        assert big.dig.pitch == lab.dig.pitch
        for k, (a, b) in enumerate(zip(lab.env_config.rocks, big.env_config.rocks)):
            assert b.size == pytest.approx(tuple(SCALE * v for v in a.size))
            top = over["rocks"][k]["top_depth"] if "rocks" in over else -SCALE * (a.position[2] + a.half_height)
            assert b.position[2] + b.half_height == pytest.approx(-top)
            # the near face sits at the same fraction of the drag
            fraction = lambda s, r: (s.dig.start_r - r.position[0] - r.size[0] / 2) / s.dig.length  # noqa: E731
            assert fraction(big, b) == pytest.approx(fraction(lab, a))
            # breakout is a factor of each machine's own maximum tip force
            assert b.breakout / big.max_tip_force == pytest.approx(a.breakout / lab.max_tip_force) \
                or math.isinf(a.breakout)
    else:
        for key in ("radius", "carry_z", "dump_z"):
            assert getattr(big.transport, key) == pytest.approx(SCALE * getattr(lab.transport, key))
        for key in ("carry_pitch", "start_angle", "dump_angle", "swing_speed"):
            assert getattr(big.transport, key) == getattr(lab.transport, key)
        # the transducer's reading faults are its own, not the machine's (LENGTH_KEYS["sonar"])
        assert big.env_config.sonar.bias == lab.env_config.sonar.bias
    for a, b in zip(lab.env_config.obstacles, big.env_config.obstacles):
        assert (b.kind, b.angle) == (a.kind, a.angle)
        assert b.radius == pytest.approx(SCALE * a.radius)
        assert b.base_z == pytest.approx(SCALE * a.base_z)
        if a.kind != "target":  # the dump marker's size is the loader's default, not the file's
            assert b.size == pytest.approx(tuple(SCALE * v for v in a.size))


@pytest.mark.parametrize("name", ["S-b", "S-c", "S-d"])
def test_the_stones_top_is_level_with_the_lip_as_on_the_lab_rig(name):
    """The lab stone's top stands at the lip's end's height above the cut bottom (0.04 m over
    0.10 m): the teeth meet the face, the lip does not land on the top. The 20 t overlays keep
    that relation with the 20 t bucket's lip (0.138 m), to 5 mm."""
    for machine in ("lab", MACHINE):
        s = load_scenario(name, machine=machine)
        (rock,) = s.env_config.rocks
        top = rock.position[2] + rock.half_height
        rise = lip_end(CAT320 if machine == MACHINE else LAB, s.dig.pitch)[1]
        assert top - (-s.dig.depth) == pytest.approx(rise, abs=0.005), machine


@pytest.mark.parametrize("machine", [LAB, CAT320])
def test_swing_inertia_is_the_simulated_one(machine):
    """A constant swing torque from rest, exact sensors: I = torque / angular acceleration."""
    from digfuzz.sim.config import swing_inertia
    from digfuzz.sim.env import Command, EnvConfig, ExcavatorEnv
    from digfuzz.sim.sensors import NoiseConfig

    torque, steps = 0.5 * machine.swing.torque_max, 20
    with ExcavatorEnv(EnvConfig(machine=machine.name, soil=None, noise=NoiseConfig.off())) as env:
        start = env.reset(seed=0).theta_dot[0]
        for _ in range(steps):
            end = env.step(Command(swing_torque=torque)).theta_dot[0]
        measured = torque * steps / env.config.control_hz / (end - start)
    assert swing_inertia(machine) == pytest.approx(measured, rel=0.01)


def dig_path(s, dz_low: float, samples: int = 25) -> list[tuple[float, float]]:
    """(r, z) along the planned drag and down to the lowest the rules may take the bucket."""
    rs = np.linspace(s.dig.start_r, s.dig.start_r - s.dig.length, samples)
    return [(r, z) for r in rs for z in (-s.dig.depth, -s.dig.depth + dz_low)]


@pytest.mark.parametrize("seed", JITTER_SEEDS)
@pytest.mark.parametrize("name", DIG)
def test_dig_pose_and_path_are_inside_the_20t_workspace(name, seed):
    s = load_scenario(name, jitter_seed=seed)
    # the deepest correction the runtime allows: 20 cm on the lab rig, scaled (runtime.scaling)
    dz_low = -0.20 * SCALE
    for r, z in [(s.dig.start_r, 0.0)] + dig_path(s, dz_low):
        theta = kinematics.ik(r, z, s.dig.pitch, CAT320)
        assert within(theta, ARM_MARGIN), (r, z, theta)
    for rock in s.env_config.rocks:
        near_face = rock.position[0] + rock.size[0] / 2
        assert s.dig.start_r - s.dig.length < near_face < s.dig.start_r


@pytest.mark.parametrize("seed", JITTER_SEEDS)
@pytest.mark.parametrize("name", TRANSPORT)
def test_carry_dump_and_obstacles_are_inside_the_20t_workspace(name, seed):
    s = load_scenario(name, jitter_seed=seed)
    t = s.transport
    for z in (t.carry_z, t.dump_z):
        assert within(kinematics.ik(t.radius, z, t.carry_pitch, CAT320), ARM_MARGIN), z
    assert CAT320.joint_lower[0] <= t.start_angle < t.dump_angle <= CAT320.joint_upper[0]
    for o in s.env_config.obstacles:
        if o.kind == "target":
            assert o.angle == pytest.approx(t.dump_angle) and o.radius == pytest.approx(t.radius)
            continue
        # on the swing arc, between the start and the dump, and spanning the carry radius
        assert t.start_angle < o.angle < t.dump_angle
        assert o.radius - o.size[0] / 2 < t.radius < o.radius + o.size[0] / 2


# Closed loop at one seed. Strict: a fix shows as XPASS and its mark must go.
KNOWN_FAILURES: dict[str, str] = {}
SEED = 0
QUICK = ("S-b@20t", "T-2@20t")  # one of each kind in the default run; the rest under -m slow


def closed_loop_params():
    out = []
    for name in NAMES:
        marks = [] if name in QUICK else [pytest.mark.slow]
        if name in KNOWN_FAILURES:
            marks.append(pytest.mark.xfail(reason=KNOWN_FAILURES[name], strict=True))
        out.append(pytest.param(name, marks=marks))
    return out


@pytest.mark.parametrize("name", closed_loop_params())
def test_closed_loop_verdict_on_the_20t_machine(name):
    from digfuzz.experiments.episode import run_one

    run = run_one(name, SEED)
    a = run.episode.arrays()
    assert np.all(np.isfinite(a["cmd_joint_velocity"]))
    assert run.verdict.ok, run.verdict.line()


def _dig_config(name: str, **overrides):
    from digfuzz.runtime import setup

    # the dig's bounds only: the kernel is not called, so any object stands in for it
    ctl, _ = setup.build(load_scenario(name, jitter_seed=SEED), object(),
                         sonar_offset=(0.0, 0.0, 0.0), dig_overrides=overrides or None)
    return ctl.cfg.dig


def test_the_20t_dig_bounds_are_its_own_and_the_lab_keeps_the_defaults():
    """On the 20 t machine the back-off is no longer than the plan's run-ahead, so the target
    still leads a tip the plan waits for by lead_max, and a diving tip is led by less than the
    plan may run ahead of it; an explicit override wins over the machine's bounds; the lab rig
    builds DiggingConfig's own defaults (no retune, no dive cap)."""
    from digfuzz.runtime.digging import DiggingConfig

    big = _dig_config("S-c@20t")
    assert -big.dx_range[0] <= big.run_ahead_max + 1e-12
    assert big.return_lead > big.lead_max + big.run_ahead_max
    assert 0.0 < big.dive_lead < big.lead_max + big.run_ahead_max
    assert (big.dive_gate, big.dive_lead) == pytest.approx((0.03 * SCALE, 0.025 * SCALE))
    assert _dig_config("S-c@20t", dx_range=(-0.10, 0.05)).dx_range == pytest.approx(
        (-0.10 * SCALE, 0.05 * SCALE))
    lab = _dig_config("S-c")
    defaults = DiggingConfig.__dataclass_fields__
    for name in ("dx_range", "dz_range", "return_lead", "lead_max", "run_ahead_max", "dive_gate",
                 "dive_lead"):
        assert getattr(lab, name) == defaults[name].default, name


# seeds whose stone was not dug out (S-c) or whose way back stalled (S-d) before the 20 t
# machine had its own back-off, depth and return bounds (runtime.scaling.DIG_RETUNE)
FIXED = [("S-c@20t", 3), ("S-c@20t", 9)]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "seed"), FIXED)
def test_20t_runs_that_failed_before_the_retune(name, seed):
    from digfuzz.experiments.episode import run_one

    run = run_one(name, seed)
    assert run.verdict.ok, run.verdict.line()


def _dug_out(seed: int):
    """The S-c@20t run at ``seed``, which must have dug its stone out."""
    from digfuzz.experiments.episode import run_one

    run = run_one("S-c@20t", seed)
    assert run.verdict.ok and run.verdict.metrics["rock_freed"], run.verdict.line()
    return run


# S-c@20t seeds whose bucket rested on the stone's top corner until the 20 t ruleset read the
# boom's rod side (its rule 24, "pinned"; docs/runtime.md, "Dig out on hard stones")
PINNED = [0, 1]


@pytest.mark.slow
@pytest.mark.parametrize("seed", PINNED)
def test_a_20t_bucket_pinned_on_the_stones_top_backs_off_and_digs_it_out(seed):
    import digfuzz
    from digfuzz import rulesets

    run = _dug_out(seed)
    ruleset = digfuzz.load(rulesets.path("arm_digging_20t"))
    pinned = [r.name for b in ruleset.blocks for r in b.rules].index("pinned")
    assert run.episode.arrays()["dig_rules"][:, 0, pinned].max() > 0.5


# S-c@20t seeds whose bucket dove pressed against the stone's face and stopped above its bottom
# edge until the 20 t target led a diving tip by at most dive_lead (runtime.scaling.DIG_RETUNE)
DIVED = [2, 12]


@pytest.mark.slow
@pytest.mark.parametrize("seed", DIVED)
def test_a_diving_20t_bucket_led_by_at_most_dive_lead_gets_under_the_stone(seed):
    run = _dug_out(seed)
    cfg = _dig_config("S-c@20t")
    a = run.episode.arrays()
    tip, target = a["tip_rz"][:, 0], a["dig_target"][:, 0]
    digging = a["dig_mode"][:, 0] == 0
    diving = digging & (tip[:, 1] - target[:, 1] > cfg.dive_gate)
    lead = (target - tip) @ cfg.path.last_tangent
    assert np.count_nonzero(diving) > 50  # the cap acted for half a second and more
    # the target is set from the tick's tip, so it leads that tip by at most dive_lead (to a
    # few roundings of metre-sized numbers)
    assert lead[diving].max() <= cfg.dive_lead + 1e-12


# S-c@20t seeds whose stone broke out on the lip and rolled off as the bucket rose, then sank
# into the trench under the dragging bucket, until the 20 t ruleset closed the bucket on a
# loaded lip (its rules 25 and 26, "close" and "reopen"; docs/runtime.md, "The 20 t machine's curl")
ROLLED_OFF = [3009, 7010]


@pytest.mark.slow
@pytest.mark.parametrize("seed", ROLLED_OFF)
def test_a_20t_bucket_closes_on_a_stone_that_broke_out_on_its_lip_and_takes_it_out(seed):
    run = _dug_out(seed)
    a = run.episode.arrays()
    digging = a["dig_mode"][:, 0] == 0
    curl = a["dig_curl"][:, 0][digging]
    assert curl.max() > 0.3  # closed 0.3 rad and more while the stone rode on the lip


# S-d@20t seeds where the bucket, taken under the stone to the depth bound, stalled in the cut
# (the arm at 23-24 MPa, LT on p3's scale) and the counter counted that as a try, until the 20 t
# counter counted rule 27 ("try"; docs/runtime.md, "The 20 t machine's counted try")
CUT_COUNTED = [7032, 7140]


@pytest.mark.slow
@pytest.mark.parametrize("seed", CUT_COUNTED)
def test_a_20t_cut_stalled_under_the_stone_is_no_try_and_every_count_pushes_on_it(seed):
    from digfuzz.experiments.episode import run_one

    run = run_one("S-d@20t", seed)
    assert run.verdict.ok, run.verdict.line()
    assert run.verdict.metrics["tries_on_stone"] == run.verdict.metrics["counted_tries"] == 4


# S-d@20t seeds of the two-machine campaign where rule 27 missed or added a try
# (docs/runtime.md, "The 20 t machine's counted try"): a bucket held at relief with the arm
# short of it, its push uncounted until a watchdog stopped it (11304, 11371); a dip of the
# arm's pressure to the foot of p3's LT that counted a try between two pushes (11307)
HELD_OR_FLICKERED = [11304, 11307, 11371]


@pytest.mark.slow
@pytest.mark.parametrize("seed", HELD_OR_FLICKERED)
def test_a_20t_bucket_held_at_relief_counts_its_pushes_and_a_dip_counts_none(seed):
    from digfuzz.experiments.episode import run_one

    run = run_one("S-d@20t", seed)
    assert run.verdict.ok, run.verdict.line()
    assert run.verdict.metrics["watchdog"] == "none", run.verdict.line()
    assert run.verdict.metrics["tries_on_stone"] == run.verdict.metrics["counted_tries"] == 4


def _fired(run, name: str) -> float:
    """The most a 20 t rule (by its name) fired while digging in ``run``, as a fraction of its
    weight (the trace holds the weighted strength)."""
    import digfuzz
    from digfuzz import rulesets

    ruleset = digfuzz.load(rulesets.path("arm_digging_20t"))
    rules = [r for b in ruleset.blocks for r in b.rules]
    column = [r.name for r in rules].index(name)
    weight = rules[column].weight or 1.0
    a = run.episode.arrays()
    digging = a["dig_mode"][:, 0] == 0
    return float(a["dig_rules"][:, 0, column][digging].max()) / weight


# S-c@20t seeds fixed by the 20 t ruleset's pry and slow scoop (docs/runtime.md, "The 20 t
# machine's pry and slow scoop"), with the rule that did it: a bucket pinned at relief against
# the stone's face, pushed down by rule 4 until rule 28 pried it up; a stone that broke out as
# rule 22 lifted and fell off the lip as the lift outran it, until rule 22 had weight 0.15
PRIED_OR_SCOOPED = [(7070, "pry"), (7109, "pry"), (7068, "scoop"), (7182, "scoop")]


@pytest.mark.slow
@pytest.mark.parametrize(("seed", "rule"), PRIED_OR_SCOOPED)
def test_a_20t_stone_pried_or_scooped_slowly_is_dug_out(seed, rule):
    run = _dug_out(seed)
    assert _fired(run, rule) > 0.5


def test_a_campaign_plan_carries_the_machine_in_the_name():
    from digfuzz.experiments import Plan, run_campaign

    done = run_campaign(Plan(("T-1@20t",), (SEED,), workers=1))
    (result,) = done.episodes
    assert result.scenario == "T-1@20t" and result.ok, result.line()


@pytest.mark.slow
def test_a_20t_way_back_crawling_through_uncut_soil_is_stopped_before_the_time_limit():
    """S-b@20t with the sensor noise doubled, seed 10480 (docs/results.md): the bucket dives
    instead of lifting over, gives up 0.8 m deep, and backs out through soil it did not cut at
    about 2 cm/s; it ran out the 30 s without a fault until the way back's pace was judged."""
    from digfuzz.experiments.robustness import varied_episode

    decision = varied_episode("noise-x2", "S-b@20t", 10480)
    assert decision.taken is None  # a wrong decision, and a logged stop, not a time limit
    assert any(f.startswith("watchdog too_slow at") for f in decision.faults), decision.faults
    assert not any("time limit" in f for f in decision.faults), decision.faults
