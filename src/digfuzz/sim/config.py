"""Frozen machine parameters: the lab rig (default) and a CAT 320 class 20 t machine.

Every number cites its basis. "ref" = the project's excavator-physics reference note (its section
and table); "[assumption]" marks an engineering estimate, not a sourced fact. Pure data + numpy,
no pybullet, so the runtime may import it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

MPA = 1.0e6
G = 9.81


@dataclass(frozen=True)
class Cylinder:
    """A hydraulic cylinder between a pin on the parent link and one on the child link.

    Triangle law: the pins lie at distances `a` (parent) and `b` (child) from the joint axis; the
    angle between the pin rays is gamma(theta) = gamma_lo + ratio * (theta - theta_lo). `ratio` < 1
    is the effective linkage ratio of a four-bar (the bucket's H-link) folded into one triangle.
    """

    name: str
    bore: float  # m
    rod: float  # m
    count: int  # cylinders acting in parallel (the 20 t boom has two)
    a: float  # m
    b: float  # m
    gamma_lo: float  # rad, pin angle at the joint's lower limit
    ratio: float
    v_max: float  # m/s, flow limit: pump flow / head area

    @functools.cached_property  # read every control step by the pressure sensors
    def area_head(self) -> float:
        return self.count * math.pi * self.bore**2 / 4.0

    @functools.cached_property
    def area_rod(self) -> float:  # annulus
        return self.count * math.pi * (self.bore**2 - self.rod**2) / 4.0


@dataclass(frozen=True)
class Swing:
    torque_max: float  # N m
    speed_max: float  # rad/s
    gain: float  # N m per rad/s of the internal velocity loop


@dataclass(frozen=True)
class Bucket:
    width: float  # m, cutting edge width
    depth: float  # m, cavity depth normal to the pivot-tip line
    capacity: float  # m^3, heaped


@dataclass(frozen=True)
class Machine:
    name: str
    boom_pivot: tuple[float, float]  # (r0, z0) m from the swing axis at ground level
    lengths: tuple[float, float, float]  # boom, arm, bucket pivot-to-tip, m
    masses: tuple[float, float, float]  # boom, arm, bucket, kg
    upper_mass: float  # kg, swing-inertia owner
    upper_size: tuple[float, float, float]  # m, box of the upper structure
    base_height: float  # m, height of the swing bearing
    link_section: tuple[float, float, float]  # m, (boom, arm, bucket-side) square section
    joint_lower: tuple[float, float, float, float]  # rad, theta1..theta4
    joint_upper: tuple[float, float, float, float]
    cylinders: tuple[Cylinder, Cylinder, Cylinder]  # boom, arm, bucket
    relief: float  # Pa, implement relief
    p_back: float  # Pa, return-line back pressure on the passive side
    swing: Swing
    bucket: Bucket
    home: tuple[float, float, float, float]  # rad, reset pose
    sensor_sigma_p: float  # Pa, pressure sensor noise

    @property
    def plate_thickness(self) -> float:
        """m, the bucket's side plates and cutting edge: 3 % of the bucket link, at least 1 cm
        (the URDF's plates, the soil's bearing edge, the sonar mount and its lead)."""
        return max(0.01, 0.03 * self.lengths[2])


# --- lab rig: the paper's test bench, mini-excavator scale ------------------------------------
# Cylinder flow limit: pump 2 x 10 cc/rev at 2000 rpm [assumption; ref section 2 gives 2000 rpm]
# -> 3.3e-4 m^3/s per function, divided by the head area.
_LAB_Q = 2000.0 / 60.0 * 10e-6

LAB = Machine(
    name="lab",
    boom_pivot=(0.25, 0.65),  # ref 8.1: Hanafi offset (0.255, 0.247) on a 0.40 m undercarriage
    lengths=(1.5, 0.9, 0.45),  # ref 8.1 lab column (Hanafi URDF 1.47/0.88, tip 0.45)
    masses=(60.0, 30.0, 45.0),  # ref 8.1 [assumption], scaled from SY19E 74/34/57 kg
    upper_mass=650.0,  # ref 8.1: jommsy cabin 663 kg
    upper_size=(1.0, 0.9, 0.5),  # [assumption] mini-excavator house
    base_height=0.40,  # [assumption] undercarriage height
    link_section=(0.12, 0.09, 0.06),  # [assumption] box sections
    # ref 8.1 lab row: swing +-2.4; spans of SY19E (jommsy) boom/arm/bucket, zeros remapped to
    # docs/sim-api.md conventions (boom from horizontal, arm fold, bucket curl)
    joint_lower=(-2.4, -0.51, 0.30, -0.50),
    joint_upper=(2.4, 0.72, 2.85, 2.70),  # bucket span 3.2 rad, inside cencencendi 3.46, so it curls to carry [assumption]
    cylinders=(
        # ref section 2: SY19E bore/rod 63/30, 55/30, 55/30 mm; pins [assumption] chosen so the
        # strokes (0.50, 0.47, 0.34 m) are the SY19E strokes scaled to this rig's link lengths
        Cylinder("boom", 0.063, 0.030, 1, 0.75, 0.45, 0.75, 1.0, _LAB_Q / (math.pi * 0.063**2 / 4)),
        Cylinder("arm", 0.055, 0.030, 1, 0.90, 0.25, 0.35, 1.0, _LAB_Q / (math.pi * 0.055**2 / 4)),
        Cylinder("bucket", 0.055, 0.030, 1, 0.50, 0.20, 0.50, 0.75, _LAB_Q / (math.pi * 0.055**2 / 4)),
    ),
    relief=24.5 * MPA,  # ref section 2: SY19E pump relief
    p_back=0.3 * MPA,  # [assumption] return-line back pressure
    # ref section 2: SY19E swing relief 16 MPa, motor 23.6 cc/rev, reduction 134 ->
    # 16e6 * 23.6e-6 / 2pi * 134 = 8.05 kN m; speed 20 L/min / 23.6 cc / 134 = 0.66 rad/s
    swing=Swing(torque_max=8.05e3, speed_max=0.66, gain=2.0e4),
    bucket=Bucket(width=0.40, depth=0.30, capacity=0.04),  # ref 8.1: width 0.3-0.45 m [assumption]
    home=(0.0, 0.50, 1.40, 1.00),  # tip about (2.07, 0.22) m
    sensor_sigma_p=0.05 * MPA,  # ref 8.1: sigma 0.05-0.1 MPa [assumption]
)

# --- CAT 320 class ------------------------------------------------------------------------------
_CAT_Q = 214.5e-3 / 60.0  # ref section 2: 2 x 214.5 L/min, one pump per function

CAT320 = Machine(
    name="20t",
    boom_pivot=(0.15, 1.9),  # ref 8.1 [assumption]
    lengths=(5.7, 2.9, 1.47),  # ref 8.1 20 t column
    masses=(1900.0, 900.0, 850.0),  # ref 8.1 [assumption]
    upper_mass=14000.0,  # ref 8.1: cencencendi upper 14.4 t
    upper_size=(3.0, 2.8, 1.2),  # [assumption]
    base_height=1.0,  # [assumption]
    link_section=(0.55, 0.40, 0.25),  # [assumption]
    # ref 8.1: cencencendi spans, zeros remapped to our conventions
    joint_lower=(-math.pi, -0.95, 0.45, -0.50),
    joint_upper=(math.pi, 1.03, 2.08, 2.96),
    cylinders=(
        # ref section 2: boom 2 x 120 mm, stick 140, bucket 120; rods 0.65 D [assumption]
        Cylinder("boom", 0.120, 0.080, 2, 2.0, 1.0, 0.80, 1.0, 2 * _CAT_Q / (2 * math.pi * 0.12**2 / 4)),
        Cylinder("arm", 0.140, 0.095, 1, 2.6, 0.75, 0.50, 1.0, _CAT_Q / (math.pi * 0.14**2 / 4)),
        Cylinder("bucket", 0.120, 0.080, 1, 1.5, 0.55, 0.50, 0.70, _CAT_Q / (math.pi * 0.12**2 / 4)),
    ),
    relief=35.0 * MPA,  # ref section 2: CAT 320 normal implement pressure
    p_back=0.5 * MPA,  # [assumption]
    swing=Swing(torque_max=78.0e3, speed_max=1.18, gain=1.0e6),  # ref section 2: 74-82 kN m, 11.3 rpm
    bucket=Bucket(width=1.2, depth=1.0, capacity=1.0),  # ref 8.1: 1.0-1.2 m; ~1 m^3 [assumption]
    home=(0.0, 0.60, 1.40, 1.00),  # tip about (6.5, 1.6) m
    sensor_sigma_p=0.1 * MPA,  # ref 8.1 [assumption]
)

MACHINES: dict[str, Machine] = {"lab": LAB, "20t": CAT320}


# The machine the scenario files and the runtime's tuned defaults are written for.
REFERENCE = LAB

# quantity -> exponents of (length, pressure, swing torque, swing inertia, tip speed) in its
# scale factor. Time is not scaled, so angles, angular rates and durations keep their values. A
# tip speed the arm has to drive through the soil keeps its share of what the arm cylinder's
# flow allows ("tip speed", Scale.speed), not the reach: a speed scaled like a length ran the
# 20 t arm past its flow limit. The swing has two kinds of torque numbers: what a swing law demands
# (its limit and the free-space stiffness and damping, whose torque at the planned lead is a
# share of the motor's) keeps its share of the machine's swing torque; a gain that has to stop
# the swing (the virtual resistance region and surface, forces at the tip lever) keeps its
# value per unit of swing inertia, so it brakes as hard. The 20 t machine is torque-starved
# beside the rig (9.7 x the torque for 230 x the inertia): its braking gains saturate.
QUANTITIES: dict[str, tuple[int, int, int, int, int]] = {
    "angle": (0, 0, 0, 0, 0),  # rad, rad/s, s and plain numbers
    "length": (1, 0, 0, 0, 0),  # m, and a rate of a length that the geometry sets (m/s)
    "tip speed": (0, 0, 0, 0, 1),  # m/s of the teeth along the drag, which the arm drives
    "pressure": (0, 1, 0, 0, 0),  # Pa
    "force": (2, 1, 0, 0, 0),  # N at a cylinder or the tip: a pressure on an area
    "swing torque": (0, 0, 1, 0, 0),  # N m, N m/rad, N m s/rad
    "swing braking": (-2, 0, 0, 1, 0),  # N/m, N s/m: a force per m (or m/s) at the tip lever, so a torque per rad (or rad/s) x lever^2
    "apf gain": (2, 0, 1, 0, 0),  # N m^2: balances a swing torque at a distance squared
}

# (r, z, pitch) of the tip where the reference machine's drag starts (the shipped scenario
# files' [dig] start_r, -depth and pitch); another machine's dig pose is this point scaled by
# its reach, the pitch kept (dig_pose)
REFERENCE_DIG_POSE = (2.1, -0.10, -2.05)


def dig_pose(machine: Machine) -> tuple[float, float, float, float]:
    """(th1..th4) with the tip at REFERENCE_DIG_POSE scaled by the machine's reach against
    the reference (swing at 0): where the tip speeds of two machines are compared."""
    from .kinematics import ik  # kinematics imports this module

    r, z, pitch = REFERENCE_DIG_POSE
    k = sum(machine.lengths) / sum(REFERENCE.lengths)
    return (0.0, *ik(k * r, k * z, pitch, machine))


def arm_drag_speed(machine: Machine, theta=None) -> float:
    """m/s: the tip speed along the drag (horizontal, toward the machine, depth and bucket
    pitch held) at which the arm cylinder runs at its flow limit, at `theta` (default
    dig_pose). The arm joint's rate limit is the cylinder's rod speed over its moment arm,
    v_max / r3(th3) (hydraulics.moment_arm); the drag asks |dth3/dr| rad per m of tip travel
    (the inverse of kinematics.jacobian, the boom and bucket doing their share), so the tip
    can go v_max / (r3 |dth3/dr|). Lab rig 0.33 m/s, 20 t machine 0.51 m/s (arm at 0.57 and
    0.35 rad/s). The arm's rotation alone (rate limit x the arm-pivot-to-tip distance, 0.65 and
    1.20 m/s) overstates both: the tip does not move square to that radius, and the boom
    has to follow to hold the depth."""
    from .hydraulics import moment_arm
    from .kinematics import jacobian

    theta = dig_pose(machine) if theta is None else theta
    arm = machine.cylinders[1]
    rate = arm.v_max / moment_arm(arm, theta[2], machine.joint_lower[2])
    per_metre = np.linalg.solve(jacobian(theta, machine), [-1.0, 0.0, 0.0])[1]
    return float(rate / abs(per_metre))


def swing_inertia(machine: Machine, theta=None) -> float:
    """kg m^2 about the swing axis at `theta` (default the home pose), without a payload: the
    boxes urdf.py builds (upper structure centred 0.25 of its length behind the axis; boom and
    arm on their pivot lines; the bucket's envelope, centred depth/3 off its chord toward the
    mouth), each turned by its link angle about the horizontal axis of the dig plane."""
    from .kinematics import joint_points, link_angles  # kinematics imports this module

    theta = machine.home if theta is None else theta
    ux, uy, _ = machine.upper_size
    inertia = machine.upper_mass * ((ux * ux + uy * uy) / 12.0 + (0.25 * ux) ** 2)
    points, angles = joint_points(theta, machine), link_angles(theta)
    boxes = ((machine.link_section[0],) * 2, (machine.link_section[1],) * 2,
             (machine.bucket.width, machine.bucket.depth))
    offsets = (0.0, 0.0, -machine.bucket.depth / 3.0)  # COM off the link line, link-frame z
    for k, (mass, length) in enumerate(zip(machine.masses, machine.lengths)):
        a, (sy, sz) = angles[k], boxes[k]
        # link frame x along the link, z its normal in the dig plane: (-sin a, cos a) in (r, z)
        r = points[k][0] + 0.5 * length * math.cos(a) - offsets[k] * math.sin(a)
        i_xx, i_zz = mass * (sy * sy + sz * sz) / 12.0, mass * (length**2 + sy * sy) / 12.0
        inertia += mass * r * r + i_xx * math.sin(a) ** 2 + i_zz * math.cos(a) ** 2
    return inertia


@dataclass(frozen=True)
class Scale:
    """A machine measured against another one (by default the reference): the factors a
    number tuned on the reference is multiplied by to mean the same on this machine.

    One geometric factor for every length (the reach: sum of the link lengths), the relief
    pressure ratio for pressures, the swing torque ratio and the swing inertia ratio (home
    pose) for the swing's two kinds of torque numbers (QUANTITIES), and for the tip speeds
    along the drag the ratio of what the arm cylinders allow there:

        speed = arm_drag_speed(machine) / arm_drag_speed(reference)
        arm_drag_speed = v_max / (r3(th3) |dth3/dr|)  at dig_pose (the reference's drag
        start, scaled by reach): the arm cylinder's flow-limited rod speed over its moment
        arm, per radian of arm the drag asks per metre of tip travel

    (20 t against the lab rig: 1.57, where the reach is 3.53). Time is not scaled: the
    rulesets count in control ticks (a try at most every 150 ticks, a pressure change over 5),
    and a 20 t machine works in cycles of about the rig's seconds [assumption], so angles and
    angular rates are the same numbers; a rate of a length that the geometry sets (the tip's
    climb over a surface at a kept swing rate) grows like a length."""

    length: float
    pressure: float
    torque: float
    inertia: float
    speed: float = 1.0

    @classmethod
    def between(cls, machine: str | Machine, reference: str | Machine = REFERENCE) -> Scale:
        m, ref = get_machine(machine), get_machine(reference)
        if m is ref:
            return cls(1.0, 1.0, 1.0, 1.0, 1.0)
        return cls(length=sum(m.lengths) / sum(ref.lengths), pressure=m.relief / ref.relief,
                   torque=m.swing.torque_max / ref.swing.torque_max,
                   inertia=float(swing_inertia(m) / swing_inertia(ref)),
                   speed=arm_drag_speed(m) / arm_drag_speed(ref))

    @property
    def identity(self) -> bool:
        return self == Scale(1.0, 1.0, 1.0, 1.0, 1.0)

    def factor(self, quantity: str) -> float:
        """What a number of this kind of quantity is multiplied by (a key of QUANTITIES)."""
        try:
            a, b, c, d, e = QUANTITIES[quantity]
        except KeyError:
            raise ValueError(f"no scaling for {quantity!r}; known: {sorted(QUANTITIES)}") from None
        return self.length**a * self.pressure**b * self.torque**c * self.inertia**d * self.speed**e


def get_machine(name_or_machine: str | Machine) -> Machine:
    if isinstance(name_or_machine, Machine):
        return name_or_machine
    try:
        return MACHINES[name_or_machine]
    except KeyError:
        raise ValueError(f"unknown machine {name_or_machine!r}; known: {sorted(MACHINES)}") from None
