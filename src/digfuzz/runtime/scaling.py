"""The runtime's tuned numbers on another machine than the one they were tuned on.

Every default of the digging, lift, transport and loop configurations that has a physical
unit was tuned on the reference machine (``sim.config.REFERENCE``, the lab rig). On another
machine each is multiplied by ``config.Scale.factor(quantity)``: lengths by the geometric
scale (the reach ratio), the tip speeds of the dig by the ratio of what the arm cylinders allow
along the drag (``config.arm_drag_speed``), pressures by the relief ratio, what a swing law
demands by the swing-torque ratio and what has to stop the swing by the swing-inertia ratio
(time is not scaled, so angles, angular rates and durations keep their values; docs/sim-api.md,
"Machines"). QUANTITY names each scaled field with its quantity; a field it does not name is
dimensionless, an angle or a time, or is set from the machine itself where the configuration
is built (``setup.build``). A machine whose slow servos or long bucket need other bounds than
the lab's has them in DIG_RETUNE, in the reference machine's units and scaled like the defaults.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from ..sim.config import Scale, swing_inertia

# field -> quantity (config.QUANTITIES), per configuration class name (the classes live in
# their own modules); the comment gives each one's unit
QUANTITY: dict[str, dict[str, str]] = {
    "DiggingConfig": {
        "dz_range": "length", "dx_range": "length", "lead_max": "length",  # m
        "run_ahead_max": "length", "return_tol": "length", "return_lead": "length",  # m
        "dive_gate": "length", "dive_lead": "length",  # m
        # m/s: the teeth's speed along the drag and on the way back out, both driven by the
        # arm through the soil: they keep their share of what its cylinder's flow allows there
        # (the lab's top 0.25 m/s is 76 % of its 0.33 m/s); reach-scaled, the 20 t top was
        # 0.88 m/s, past its arm's 0.51, and the tip lagged the plan by lead_max all along
        "speed_range": "tip speed", "return_speed": "tip speed",
    },
    # LiftConfig.rate is a tip speed and a pitch rate at once: kept as the pitch rate
    "LiftConfig": {"height": "length"},
    "TransportConfig": {
        "kp": "swing torque", "cv": "swing torque", "tau_max": "swing torque",  # N m/rad, N m s/rad, N m
        "gamma": "swing braking", "wall_k": "swing braking", "wall_c": "swing braking",  # N s/m, N/m, N s/m
        "apf_eta": "apf gain",  # N m^2
        "d0": "length", "dd": "length", "dh": "length", "clear_margin": "length",  # m
        "outlier_gate": "length", "apf_rho0": "length",  # m
        # m/s, the tip's climb over the virtual surface while swinging: a rate the geometry
        # sets (the surface's height over an arc of the reach-scaled radius, passed at the kept
        # swing rate), so a length; the boom drives it and allows far more (vertical tip speed
        # at the carry pose: lab 0.43 m/s, 20 t 2.5 m/s; the scaled 0.53 m/s is 21 % of it,
        # the lab's 0.15 is 35 %), so the arm's flow ratio ("tip speed") is not the limit here
        "climb_speed": "length",
    },
    "LoopConfig": {"torque_step": "swing torque"},  # N m per tick
}


@dataclass(frozen=True)
class DigRetune:
    """DiggingConfig bounds, in the reference machine's units like every default, that a
    machine needs otherwise than the lab rig (its slow boom servo and long bucket); scaled
    like the defaults (QUANTITY). A field left None keeps the default."""

    dx_range: tuple[float, float] | None = None
    dz_range: tuple[float, float] | None = None
    return_lead: float | None = None
    dive_gate: float | None = None
    dive_lead: float | None = None

    def overrides(self) -> dict:
        """The set fields by name, as ``setup.build``'s ``dig_overrides``."""
        return {f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) is not None}


# machine name -> its retuned digging bounds (measured on the S-c/S-d@20t tuning seeds 0-19 and
# 3000-3019; docs/runtime.md, "Dig out on hard stones"); the lab rig has none
DIG_RETUNE: dict[str, DigRetune] = {
    "20t": DigRetune(
        # back-off no longer than run_ahead_max (0.05, 0.18 m at 20 t): the plan waits for a tip
        # that lags it by lead_max + run_ahead_max, so the target still leads that tip by
        # lead_max; at -0.10 (0.35 m) the obstacle fact's flicker held the back-off at its bound,
        # the target sat behind the waiting tip and the teeth never went on under the stone
        dx_range=(-0.05, 0.05),
        # m, 0.64 m below the plan at 20 t (the teeth 0.89 m deep, under the S-c stones'
        # bottoms at 0.53-0.64 m): deeper, the cut's own arm pressure counted as a try that did
        # not push on the stone
        dz_range=(-0.18, 0.45),
        # the way back backs out at the give-up's depth through soil the dig did not cut (the
        # bucket came down at the stone's face): waiting at 0.05 (0.18 m) for a tip held there
        # left it until the no-progress watchdog stopped it
        return_lead=0.10,
        # while the bucket dives (the tip 0.11 m above its target), the target leads it by at
        # most 0.09 m, not the 0.25 m the plan may run ahead: pulled forward at relief, the lip's
        # end (0.27 m ahead of the teeth) dragged on the stone's face and stopped above its
        # bottom edge
        dive_gate=0.03,
        dive_lead=0.025,
    ),
}


def dig_retune(machine_name: str) -> dict:
    """The machine's retuned DiggingConfig fields (reference units), empty for the lab rig."""
    retune = DIG_RETUNE.get(machine_name)
    return retune.overrides() if retune else {}


def _times(value, factor: float):
    if value is None:  # an unset bound (e.g. no dive cap) stays unset
        return None
    if isinstance(value, dict):
        return {k: v * factor for k, v in value.items()}
    if isinstance(value, tuple):
        return tuple(v * factor for v in value)
    return value * factor


def scaled(config, scale: Scale):
    """``config`` with every field its class has in QUANTITY multiplied by ``scale``'s
    factor for that quantity; the config itself on the reference machine."""
    if scale.identity:
        return config
    fields = QUANTITY.get(type(config).__name__, {})
    return replace(config, **{name: _times(getattr(config, name), scale.factor(kind))
                              for name, kind in fields.items()})


def stoppable_swing_speed(machine, radius: float, distance: float) -> float:
    """rad/s from which the swing stops within ``distance`` m of arc at ``radius`` at full
    swing torque: sqrt(2 alpha distance / radius), alpha = torque limit / swing inertia (its
    own, home pose). 1.6 rad/s for the lab rig at Δd, far above its planned 0.4; 0.34 rad/s
    for the 20 t machine, which a 0.4 rad/s plan carried into the board."""
    alpha = machine.swing.torque_max / swing_inertia(machine)
    return math.sqrt(2.0 * alpha * distance / radius)
