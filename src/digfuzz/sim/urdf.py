"""URDF text generated from a frozen `Machine`: boxes with inertias computed from their dimensions.

Frames (docs/sim-api.md): the swing joint turns about +z; boom, arm and bucket link frames have
their x axis along the pivot-to-pivot line, so at zero angle the boom is horizontal and the arm
and bucket continue straight. The bucket is an open scoop: a floor plate on the pivot-tip chord
(outer side +z), a back plate at the pivot end, two side plates and a low lip at the tip; the mouth faces -z.
"""

from __future__ import annotations

import math
import os
import tempfile

from .config import Machine


def box_inertia(mass: float, sx: float, sy: float, sz: float) -> tuple[float, float, float]:
    return (mass * (sy * sy + sz * sz) / 12.0, mass * (sx * sx + sz * sz) / 12.0,
            mass * (sx * sx + sy * sy) / 12.0)


def _inertial(mass: float, xyz, size) -> str:
    ixx, iyy, izz = box_inertia(mass, *size)
    return (f'<inertial><origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}"/><mass value="{mass:.6g}"/>'
            f'<inertia ixx="{ixx:.6g}" iyy="{iyy:.6g}" izz="{izz:.6g}" ixy="0" ixz="0" iyz="0"/></inertial>')


def _box(xyz, size, rgba: str, collide: bool = True) -> str:
    geo = (f'<origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}"/>'
           f'<geometry><box size="{size[0]:.6g} {size[1]:.6g} {size[2]:.6g}"/></geometry>')
    vis = f'<visual>{geo}<material name="m{rgba.replace(" ", "_")}"><color rgba="{rgba}"/></material></visual>'
    return vis + (f"<collision>{geo}</collision>" if collide else "")


def bucket_plates(machine: Machine) -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
    """(center, size) of the scoop's plates in the bucket link frame."""
    lk = machine.lengths[2]
    w, depth = machine.bucket.width, machine.bucket.depth
    t = machine.plate_thickness
    return [
        ((lk / 2, 0.0, t / 2), (lk, w, t)),  # floor on the chord, outer side
        ((t / 2, 0.0, -depth / 2), (t, w, depth)),  # back plate at the pivot end
        ((lk / 2, w / 2 + t / 2, -depth / 2), (lk, t, depth)),  # side plates
        ((lk / 2, -w / 2 - t / 2, -depth / 2), (lk, t, depth)),
        ((lk - t / 2, 0.0, -0.15 * depth), (t, w, 0.3 * depth)),  # lip behind the cutting edge
    ]


def lip_end(machine: Machine, pitch: float) -> tuple[float, float]:
    """(ahead, up) m of the lip's end from the teeth at bucket pitch `pitch`, in the dig plane:
    the lip plate's edge on the cutting-edge side (bucket_plates' last plate, its end away from
    the floor), ahead = toward the machine (-r, the drag direction), up = +z. At the drag pitch
    -2.05 rad: lab rig (0.080, 0.042) m, 20 t machine (0.266, 0.138) m."""
    (cx, _, cz), (sx, _, sz) = bucket_plates(machine)[-1]
    dx, dz = cx + sx / 2 - machine.lengths[2], cz - sz / 2  # from the tip (lk, 0, 0), link frame
    c, s = math.cos(pitch), math.sin(pitch)  # link x is (c, s) in (r, z), link z is (-s, c)
    return -(dx * c - dz * s), dx * s + dz * c


def _joint(name, parent, child, xyz, axis, lo, hi) -> str:
    return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}"/><axis xyz="{axis}"/>'
            f'<limit lower="{lo:.6g}" upper="{hi:.6g}" effort="1e9" velocity="100"/>'
            f'<dynamics damping="0" friction="0"/></joint>')


def urdf_text(machine: Machine) -> str:
    r0, z0 = machine.boom_pivot
    lb, la, lk = machine.lengths
    mb, ma, mk = machine.masses
    sb, sa, _ = machine.link_section
    ux, uy, uz = machine.upper_size
    h = machine.base_height
    lo, hi = machine.joint_lower, machine.joint_upper
    w, depth = machine.bucket.width, machine.bucket.depth
    base_size = (1.4 * ux, 1.2 * uy, h)
    upper_c = (-0.25 * ux, 0.0, uz / 2)
    parts = [f'<robot name="excavator_{machine.name}">',
             f'<link name="base">{_inertial(5 * machine.upper_mass, (0, 0, h / 2), base_size)}'
             f'{_box((0, 0, h / 2), base_size, "0.25 0.25 0.25 1")}</link>',
             _joint("swing", "base", "upper", (0, 0, h), "0 0 1", lo[0], hi[0]),
             f'<link name="upper">{_inertial(machine.upper_mass, upper_c, machine.upper_size)}'
             f'{_box(upper_c, machine.upper_size, "0.95 0.7 0.1 1")}</link>',
             _joint("boom", "upper", "boom", (r0, 0, z0 - h), "0 -1 0", lo[1], hi[1]),
             f'<link name="boom">{_inertial(mb, (lb / 2, 0, 0), (lb, sb, sb))}'
             f'{_box((lb / 2, 0, 0), (lb, sb, sb), "0.95 0.7 0.1 1")}</link>',
             _joint("arm", "boom", "arm", (lb, 0, 0), "0 1 0", lo[2], hi[2]),
             f'<link name="arm">{_inertial(ma, (la / 2, 0, 0), (la, sa, sa))}'
             f'{_box((la / 2, 0, 0), (la, sa, sa), "0.9 0.6 0.1 1")}</link>',
             _joint("bucket", "arm", "bucket", (la, 0, 0), "0 1 0", lo[3], hi[3])]
    plates = "".join(_box(c, s, "0.3 0.3 0.3 1") for c, s in bucket_plates(machine))
    # inertia of the scoop's envelope box, a fair estimate for a thin-walled bucket
    parts.append(f'<link name="bucket">{_inertial(mk, (lk / 2, 0, -depth / 3), (lk, w, depth))}{plates}</link>')
    parts.append("</robot>")
    return "\n".join(parts)


def write_urdf(machine: Machine) -> str:
    """Write the URDF to a fresh temp file (pybullet loads from paths) and return the path."""
    fd, path = tempfile.mkstemp(prefix=f"excavator_{machine.name}_", suffix=".urdf")
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(urdf_text(machine))
    return path
