"""Build the work-cycle controller for a scenario (duck-typed: the simulator's Scenario
with its ``dig`` / ``transport`` plans and ``env_config``; nothing of sim.env is imported).

The kernel is passed in (anything KernelLike: a compiled Kernel, a standalone module, a
loaded export): loading and compiling a ruleset is the caller's business (the CLI), so the
runtime stays free of the language front end. The machine's profile comes from the
scenario's machine; the kernel's signature must be bound to it (kernel_io.check_fits).
"""

from __future__ import annotations

from dataclasses import replace

from . import scaling
from . import transport as tr
from . import watchdogs as wd
from .arm import ArmConfig
from .digging import DigPlan, DiggingConfig
from .loop import LoopConfig
from .workcycle import CycleConfig, LiftConfig, SonarMount, TransportPlan, WorkCycleController
from ..contract import load_profile
from ..sim.config import Scale, get_machine

APPROACH_Z = 0.25  # m on the reference machine, the dig starts with the tip this high above the start point


LEAD_MARGIN = 0.04  # m, extra lead for the oblique face; calibrated on T-2/T-5 with the transducer array (docs/runtime.md)


def sonar_lead(machine, mount: SonarMount) -> float:
    """How far the bucket's leading side plate is ahead of the sonar along the swing: half
    the bucket width plus the plate, less the sonar's sideways offset."""
    return machine.bucket.width / 2 + machine.plate_thickness - abs(mount.offset[1]) + LEAD_MARGIN


def outlier_gate(sonar, swing: tr.TransportConfig, omega: float, radius: float) -> float:
    """m: how much farther than predicted a real echo can be. The sonar's noise at the
    resistance region's depth d0 (sigma0 + sigma_rel * d0, gate_sigmas of it) plus the swing's
    motion between two samples (omega * radius / rate), which bounds the dead reckoning's
    error: a reading beyond it is doubted until the next one agrees (docs/runtime.md)."""
    noise = sonar.sigma0 + sonar.sigma_rel * swing.d0
    return swing.gate_sigmas * noise + omega * radius / sonar.rate_hz


def build(scenario, kernel=None, *, sonar_offset, law: str = "impedance",
          swing: tr.TransportConfig | None = None, dig_overrides: dict | None = None):
    """(controller, loop config) for one scenario. ``sonar_offset``: the sensor's offset in
    its link frame (the simulator resolves a default one; the caller passes it in).
    ``swing`` and ``dig_overrides`` are in the reference machine's units, like every default:
    they are scaled to the scenario's machine (runtime.scaling); ``dig_overrides`` win over
    the machine's own retuned bounds (scaling.DIG_RETUNE)."""
    env_cfg = scenario.env_config
    machine = get_machine(env_cfg.machine)
    scale = Scale.between(machine)
    arm = ArmConfig(machine=machine)
    dt = 1.0 / env_cfg.control_hz
    offsets = tuple(tuple(float(v) for v in o) for o in (getattr(env_cfg.sonar, "mount_offsets", None) or ()))
    mount = SonarMount(link=env_cfg.sonar.mount_link, offset=tuple(float(v) for v in sonar_offset),
                       offsets=offsets)
    dig = transport = None
    if scenario.dig is not None:
        if kernel is None:
            raise ValueError(f"scenario {scenario.name} digs: it needs a compiled ruleset")
        d = scenario.dig
        plan = DigPlan(start=(d.start_r, APPROACH_Z * scale.length), depth=d.depth, length=d.length,
                       speed=d.speed, pitch=d.pitch, entry=0.0)
        dig = scaling.scaled(DiggingConfig(kernel=kernel, profile=load_profile(machine.name),
                                           plan=plan, arm=arm, dt=dt,
                                           **{**scaling.dig_retune(machine.name), **(dig_overrides or {})}),
                             scale)
    if scenario.transport is not None:
        t = scenario.transport
        transport = TransportPlan(theta_goal=t.dump_angle, z_goal=t.dump_z, r=t.radius,
                                  theta_home=t.start_angle, pitch=t.carry_pitch)
        base = scaling.scaled(swing or tr.TransportConfig(), scale)
        # never planned faster than the machine stops from within dd at full swing torque
        omega = min(t.swing_speed, scaling.stoppable_swing_speed(machine, t.radius, base.dd))
        swing = replace(base, law=law, omega_plan=omega,
                        sonar_lead=base.sonar_lead or sonar_lead(machine, mount),
                        sonar_max=env_cfg.sonar.max_range,
                        latency=base.latency or 1.0 / env_cfg.sonar.rate_hz,
                        outlier_gate=base.outlier_gate or outlier_gate(env_cfg.sonar, base, omega, t.radius))
    cfg = CycleConfig(arm=arm, dig=dig, lift=scaling.scaled(LiftConfig(), scale), transport=transport,
                      swing=swing or scaling.scaled(tr.TransportConfig(), scale), sonar=mount, dt=dt)
    lead = cfg.swing.sonar_lead
    # a dig cycle takes 10-15 s and a transport cycle about 12 s here; a stuck run ends there
    max_time = 30.0 if transport is None else 40.0
    loop = scaling.scaled(LoopConfig(dt=dt, max_time=max_time, swing_torque=machine.swing.torque_max,
                                     swing_speed=machine.swing.speed_max,
                                     sonar_min=lead + 0.4 * cfg.swing.dd,
                                     watchdog=wd.WatchdogConfig.for_machine(machine)), scale)
    return WorkCycleController(cfg), loop


def build_rows(scenarios, kernel=None, *, sonar_offsets, law: str = "impedance",
               swing: tr.TransportConfig | None = None, dig_overrides: dict | None = None):
    """(controller, loop config, each row's own controller) that steps one row per scenario
    in one batch: the jittered copies of one scenario (``load_scenario(name,
    jitter_seed=seed)`` per row). Each row's controller is ``build``'s for its scenario (what
    a verdict reads the row's plan from); the rows may differ only in what the jitter moves
    on the controller's side (the dig start, the dump angle), else ValueError names the
    field. ``sonar_offsets``: one per row, as ``build``'s ``sonar_offset``."""
    built = [build(s, kernel, sonar_offset=o, law=law, swing=swing, dig_overrides=dig_overrides)
             for s, o in zip(scenarios, sonar_offsets, strict=True)]
    cfgs = [ctl.cfg for ctl, _ in built]
    if any(loop != built[0][1] for _, loop in built):
        raise ValueError("the rows' loop configurations differ: one batch needs one")
    first = cfgs[0]
    planless = [replace(c, dig=c.dig and replace(c.dig, plan=first.dig.plan),
                        transport=c.transport and first.transport) for c in cfgs]
    if any(c != planless[0] for c in planless):
        raise ValueError("the rows' controllers differ beyond their plans: one batch needs one")
    cfg = replace(first,
                  dig=first.dig and replace(first.dig, plan=DigPlan.of_rows(c.dig.plan for c in cfgs)),
                  transport=first.transport and TransportPlan.of_rows(c.transport for c in cfgs))
    return WorkCycleController(cfg), built[0][1], tuple(ctl for ctl, _ in built)
