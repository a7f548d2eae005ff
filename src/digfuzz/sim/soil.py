"""Soil: the Fundamental Earthmoving Equation (Reece) with McKyes factors, on a dug height profile.

The ground has no collision geometry. Each physics step the tool force at the bucket tip is
    P = w (gamma d^2 N_g + c d N_c + q d N_q + c_a d N_a) * tanh(|v| / v_t),
beta chosen to minimise N_g, acting at delta to the blade normal (McKyes form, ref section 3.1),
plus a bearing-capacity term resisting downward penetration of the edge [assumption]. The
surcharge q is the weight of the soil already in the bucket per area of the blade [assumption,
ref 3.3: a fill-dependent term]. The ground is a 1-D height profile along world x (the dig plane
at theta1 = 0); outside the dig corridor it is flat and uncut.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True)
class SoilParams:
    name: str
    gamma: float  # N/m^3 unit weight
    cohesion: float  # Pa
    phi: float  # rad, internal friction
    delta: float  # rad, soil-tool friction
    adhesion: float = 0.0  # Pa, soil-tool adhesion c_a
    v_t: float = 0.02  # m/s, tanh smoothing speed [assumption]


def _deg(x: float) -> float:
    return math.radians(x)


# ref 3.2 defaults (gamma kN/m^3 / c kPa / phi / delta) and the 3.1 table
PRESETS: dict[str, SoilParams] = {
    "sandy_loam": SoilParams("sandy_loam", 15e3, 10e3, _deg(35), _deg(22)),
    "loam": SoilParams("loam", 15e3, 20e3, _deg(20), _deg(10)),
    "clay_loam": SoilParams("clay_loam", 14e3, 30e3, _deg(10), _deg(6)),
    "dry_sand": SoilParams("dry_sand", 15.5e3, 0.0, _deg(33), _deg(20)),
}


def get_soil(name: str, overrides=()) -> SoilParams:
    try:
        base = PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown soil {name!r}; known: {sorted(PRESETS)}") from None
    return replace(base, **dict(overrides)) if overrides else base


# McKyes tables span 20-90 deg: flatter, the soil rides inside the bucket rather than being cut;
# steeper, the heel leads. Outside, the nearest bound is used.
ALPHA_MIN, ALPHA_MAX = math.radians(20.0), math.radians(90.0)


@functools.lru_cache(maxsize=16)
def _plane_tables(phi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The candidate failure-plane angles beta, cot(beta) and cot(beta + phi): the same for every rake."""
    beta = np.linspace(math.radians(1.0), math.pi / 2 - 1e-3, 4000)
    return beta, 1.0 / np.tan(beta), 1.0 / np.tan(np.minimum(beta + phi, math.pi - 1e-6))


@functools.lru_cache(maxsize=4096)
def _n_factors_cached(alpha_mrad: int, phi: float, delta: float) -> tuple[float, float, float, float, float]:
    alpha = alpha_mrad * 1e-3
    beta, cot_b, cot_bp = _plane_tables(phi)
    cot_a = 1.0 / math.tan(alpha)
    d = math.cos(alpha + delta) + math.sin(alpha + delta) * cot_bp
    admissible = d > 1e-9
    ng = np.where(admissible, (cot_a + cot_b) / (2.0 * np.where(admissible, d, 1.0)), np.inf)
    k = int(np.argmin(ng))
    if not math.isfinite(ng[k]):
        raise ValueError("no admissible failure plane (rake + soil-tool friction too steep)")
    dk, cbk, cbpk = d[k], cot_b[k], cot_bp[k]
    nc = (1.0 + cbk * cbpk) / dk
    na = (1.0 - cot_a * cbpk) / dk
    return float(ng[k]), float(nc), float(2.0 * ng[k]), float(na), float(beta[k])


def n_factors(alpha: float, phi: float, delta: float) -> tuple[float, float, float, float, float]:
    """(N_gamma, N_c, N_q, N_a, beta*) for rake alpha; alpha is quantised to 1 mrad for caching."""
    a = min(max(alpha, ALPHA_MIN), ALPHA_MAX)
    return _n_factors_cached(int(round(a * 1000.0)), float(phi), float(delta))


def fee_magnitude(depth: float, alpha: float, width: float, soil: SoilParams, surcharge: float = 0.0) -> float:
    """FEE resultant P (N) for a blade of width `width` cutting `depth` m at rake alpha."""
    if depth <= 0.0:
        return 0.0
    ng, nc, nq, na, _ = n_factors(alpha, soil.phi, soil.delta)
    per_width = (soil.gamma * depth * depth * ng + soil.cohesion * depth * nc
                 + surcharge * depth * nq + soil.adhesion * depth * na)
    return width * max(per_width, 0.0)


@functools.lru_cache(maxsize=64)
def _bearing_factors(phi: float) -> tuple[float, float]:
    tp = math.tan(phi)
    n_q = math.exp(math.pi * tp) * math.tan(math.pi / 4 + phi / 2) ** 2
    n_c = (n_q - 1.0) / tp if tp > 1e-6 else 2.0 + math.pi
    return n_c, n_q


def bearing_pressure(depth: float, soil: SoilParams) -> float:
    """Prandtl/Reissner strip bearing capacity (Pa) resisting the edge pushed down [assumption]."""
    n_c, n_q = _bearing_factors(soil.phi)
    return soil.cohesion * n_c + soil.gamma * max(depth, 0.0) * n_q


def rake_angle(blade_r: float, blade_z: float, travel_sign: float) -> float:
    """Angle between the blade (tip -> pivot, in the r-z plane) and the horizontal behind the travel."""
    return math.atan2(blade_z, -travel_sign * blade_r)


def tool_force(depth: float, v_r: float, v_z: float, blade_r: float, blade_z: float, width: float,
               edge: float, soil: SoilParams, surcharge: float) -> tuple[float, float, float]:
    """(F_r, F_z, alpha) on the tool in the dig plane: FEE cutting plus edge penetration."""
    if depth <= 0.0:
        return 0.0, 0.0, 0.0
    sign = 1.0 if v_r >= 0.0 else -1.0
    alpha = rake_angle(blade_r, blade_z, sign)
    a = min(max(alpha, ALPHA_MIN), ALPHA_MAX)
    ng, nc, nq, na, _ = _n_factors_cached(int(round(a * 1000.0)), soil.phi, soil.delta)
    per_width = (soil.gamma * depth * depth * ng + soil.cohesion * depth * nc
                 + surcharge * depth * nq + soil.adhesion * depth * na)
    p = width * max(per_width, 0.0) * math.tanh(abs(v_r) / soil.v_t)
    f_r = -sign * p * math.sin(a + soil.delta)
    f_z = -p * math.cos(a + soil.delta)
    if v_z < 0.0:  # pushing the edge down into the ground
        f_z += width * edge * bearing_pressure(depth, soil) * math.tanh(-v_z / soil.v_t)
    return f_r, f_z, alpha


class Ground:
    """1-D height profile h(x) (m) along world x; the initial surface is z = 0."""

    def __init__(self, x_max: float, cell: float, corridor: float):
        self.cell = cell
        self.corridor = corridor
        self.x0 = -x_max
        self.h = np.zeros(int(round(2 * x_max / cell)) + 1)

    def index(self, x: float) -> int:
        return int(round(float(x - self.x0) / self.cell))  # Python's round: numpy scalars' is slow

    def height(self, x: float, y: float = 0.0) -> float:
        if abs(y) > self.corridor:
            return 0.0
        i = self.index(x)
        return float(self.h[i]) if 0 <= i < self.h.size else 0.0

    def cut(self, x_from: float, x_to: float, z: float, y: float, width: float) -> float:
        """Lower the cells swept from x_from to x_to to height z; return the removed volume (m^3)."""
        if abs(y) > self.corridor:
            return 0.0
        i0, i1 = sorted((self.index(x_from), self.index(x_to)))
        i0, i1 = max(i0, 0), min(i1, self.h.size - 1)
        if i1 < i0:
            return 0.0
        if i1 - i0 < 2:  # one or two cells (a control step's sweep): floats, the same roundings
            h = self.h
            removed = 0.0
            for i in range(i0, i1 + 1):
                r = h[i] - z
                r = r if r > 0.0 or r != r else 0.0  # np.clip(r, 0, None): -0.0 -> 0.0, NaN stays
                h[i] = h[i] - r
                removed = r if i == i0 else removed + r
            return float(removed * self.cell * width)
        seg = self.h[i0:i1 + 1]
        removed = np.clip(seg - z, 0.0, None)
        self.h[i0:i1 + 1] = seg - removed
        return float(removed.sum() * self.cell * width)
