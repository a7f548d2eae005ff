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
is built (``setup.build``).
"""

from __future__ import annotations

import math
from dataclasses import replace

from ..sim.config import Scale, swing_inertia

# field -> quantity (config.QUANTITIES), per configuration class name (the classes live in
# their own modules); the comment gives each one's unit
QUANTITY: dict[str, dict[str, str]] = {
    "DiggingConfig": {
        "dz_range": "length", "dx_range": "length", "lead_max": "length",  # m
        "run_ahead_max": "length", "return_tol": "length", "return_lead": "length",  # m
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


def _times(value, factor: float):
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
