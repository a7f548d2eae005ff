"""Ultrasonic range sensor: a cone of rays cast with one rayTestBatch per sonar cycle.

Per ray: a hit on something other than the machine, range within [min, max], and incidence angle
(between the ray and the hit normal) below the specular limit; the reading is the nearest valid
hit. One narrow transducer covers only a ~0.25 m spot at 1 m, less than the bucket's own swept
profile, so the default bucket mount is a small array of transducers spread along the scoop's
chord, all facing the swing, fired together and combined as the minimum valid echo (a narrow
obstacle anywhere in front of the bucket answers) [assumption: a common retrofit layout]. Each
transducer is aimed along the chord of its own swing circle (``SonarConfig.aim``), so its beam
covers the path the bucket sweeps. Then Gaussian noise sigma = 0.01 m + 0.5 % d, bias,
dropouts ("no echo": max range, invalid),
phantom echoes, and one sonar cycle of latency (ref section 4 of the physics note).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import Scale


@dataclass(frozen=True)
class SonarConfig:
    mount_link: str = "bucket"  # "arm" or "bucket"
    # m in the link frame; None = on the outer face of the bucket side plate (or the arm's side)
    # that faces the swing direction, so the machine itself never blocks the rays
    mount_offset: tuple[float, float, float] | None = None
    # explicit transducer offsets (link frame); None = the default array below, or mount_offset alone
    mount_offsets: tuple[tuple[float, float, float], ...] | None = None
    # default layout: this many transducers spread along the link between these fractions of its
    # length (1 = a single sensor at the default offset)
    n_transducers: int = 3
    array_span: tuple[float, float] = (0.15, 0.9)
    direction: str = "swing+"  # "swing+" / "swing-": the way the transducers face
    # "chord": each boresight points at where its transducer will be after swinging look_ahead m,
    # so the beam stays over the annulus the bucket sweeps (a tangent ray drifts outward and never
    # meets a part of an obstacle inside the transducer's own radius); "tangent": the plain tangent
    aim: str = "chord"
    # m of arc; None: LOOK_AHEAD m on the reference (lab) machine, scaled by the machine's reach
    # (at least the deepest resistance region a controller uses: 0.5-1 m on the rig)
    look_ahead: float | None = None
    half_angle: float = math.radians(7.5)  # ref 8.1: 7.5-15 deg
    n_rings: int = 2
    rays_per_ring: int = 8
    min_range: float = 0.02  # ref 8.1
    max_range: float = 4.0
    rate_hz: float = 20.0  # ref 8.1: 10-20 Hz
    # ref section 4 suggests half-angle + 5-10 deg for specular targets. A tangential sensor meets a
    # radial board at an incidence equal to their angular separation (26 deg at 1 m from a board
    # at r = 2 m), so a specular limit would blind it beyond ~0.6 m; boards and cartons are
    # treated as diffuse reflectors up to 40 deg [assumption]. Narrow it to test rejection.
    incidence_limit: float = math.radians(40.0)
    sigma0: float = 0.01  # m
    sigma_rel: float = 0.005
    bias: float = 0.0  # m, fault mode "+10 cm bias"
    dropout: float = 0.0  # probability of "no echo" per reading
    phantom: float = 0.0  # probability of a phantom echo per reading
    enabled: bool = True


LOOK_AHEAD = 1.0  # m of arc on the reference machine


def look_ahead(cfg: SonarConfig, machine) -> float:
    """The configured look-ahead, or LOOK_AHEAD scaled by the machine's reach."""
    if cfg.look_ahead is not None:
        return float(cfg.look_ahead)
    return LOOK_AHEAD * Scale.between(machine).length


def default_offset(cfg: SonarConfig, machine) -> tuple[float, float, float]:
    sign = 1.0 if cfg.direction == "swing+" else -1.0
    if cfg.mount_link == "bucket":
        lk, b = machine.lengths[2], machine.bucket
        return 0.45 * lk, sign * (b.width / 2 + machine.plate_thickness + 0.01), -0.4 * b.depth
    if cfg.mount_link == "arm":
        return 0.9 * machine.lengths[1], sign * (machine.link_section[1] / 2 + 0.01), 0.0
    raise ValueError(f"sonar mount_link must be 'arm' or 'bucket', not {cfg.mount_link!r}")


def transducer_offsets(cfg: SonarConfig, machine) -> tuple[tuple[float, float, float], ...]:
    """Every transducer's offset in the link frame; the first is the reference (default_offset)."""
    if cfg.mount_offsets:
        return tuple(tuple(float(v) for v in o) for o in cfg.mount_offsets)
    if cfg.mount_offset is not None:
        return (tuple(float(v) for v in cfg.mount_offset),)
    x0, y, z = default_offset(cfg, machine)
    if cfg.n_transducers <= 1:
        return ((x0, y, z),)
    lk = machine.lengths[2] if cfg.mount_link == "bucket" else machine.lengths[1]
    lo, hi = cfg.array_span
    xs = [x0] + [lk * (lo + (hi - lo) * k / (cfg.n_transducers - 1)) for k in range(cfg.n_transducers)]
    out = []
    for x in xs:  # the reference first, then the array, without duplicates
        if all(abs(x - o[0]) > 1e-6 for o in out):
            out.append((float(x), float(y), float(z)))
    return tuple(out)


def cone_directions(cfg: SonarConfig) -> np.ndarray:
    """(n, 3) unit rays around +x of a local frame: the axis plus rings out to the half-angle."""
    dirs = [np.array([1.0, 0.0, 0.0])]
    for ring in range(1, cfg.n_rings + 1):
        a = cfg.half_angle * ring / cfg.n_rings
        for k in range(cfg.rays_per_ring):
            phi = 2.0 * math.pi * k / cfg.rays_per_ring
            dirs.append(np.array([math.cos(a), math.sin(a) * math.cos(phi), math.sin(a) * math.sin(phi)]))
    return np.stack(dirs)


def sensor_frame(origin: np.ndarray, swing_angle: float, cfg: SonarConfig) -> np.ndarray:
    """3x3 rotation whose first column is the boresight: tangential to the swing circle."""
    return _frame(_tangent(swing_angle, cfg))


def sensor_frames(origins: np.ndarray, swing_angle: float, cfg: SonarConfig) -> np.ndarray:
    """(k, 3, 3) frames, one per transducer at ``origins`` (k, 3); see ``SonarConfig.aim``."""
    origins = np.atleast_2d(np.asarray(origins, dtype=float))
    if cfg.aim == "tangent":
        return np.repeat(sensor_frame(origins[0], swing_angle, cfg)[None], len(origins), axis=0)
    if cfg.aim != "chord":
        raise ValueError(f"sonar aim must be 'chord' or 'tangent', not {cfg.aim!r}")
    return np.stack([_frame(_chord(o, cfg)) for o in origins])


def boresights(origins, swing_angle: float, cfg: SonarConfig) -> list[tuple[float, float]]:
    """Each transducer's boresight (x, y) (the first column of its ``sensor_frames`` frame), for
    ``origins`` a list of (x, y, z)."""
    if cfg.aim == "tangent":
        return [_tangent(swing_angle, cfg)] * len(origins)
    if cfg.aim != "chord":
        raise ValueError(f"sonar aim must be 'chord' or 'tangent', not {cfg.aim!r}")
    return [_chord(o, cfg) for o in origins]


def _tangent(swing_angle: float, cfg: SonarConfig) -> tuple[float, float]:
    sign = 1.0 if cfg.direction == "swing+" else -1.0
    return -sign * math.sin(swing_angle), sign * math.cos(swing_angle)


def _chord(origin: np.ndarray, cfg: SonarConfig) -> tuple[float, float]:
    """Unit horizontal direction from the transducer to its own position look_ahead m of arc on."""
    sign = 1.0 if cfg.direction == "swing+" else -1.0
    x, y = float(origin[0]), float(origin[1])
    radius = math.hypot(x, y)
    if cfg.look_ahead is None:
        raise ValueError("a chord-aimed sonar needs look_ahead resolved for its machine (sonar.look_ahead)")
    turn = sign * cfg.look_ahead / max(radius, 1e-9)
    c, s = math.cos(turn), math.sin(turn)
    dx, dy = c * x - s * y - x, s * x + c * y - y
    n = math.hypot(dx, dy)
    return dx / n, dy / n


def _frame(boresight: tuple[float, float]) -> np.ndarray:
    fx, fy = boresight
    # columns: boresight, side = up x boresight, up
    return np.array([[fx, -fy, 0.0], [fy, fx, 0.0], [0.0, 0.0, 1.0]])


def true_range(client, origin: np.ndarray, rot: np.ndarray, dirs: np.ndarray, cfg: SonarConfig,
               ignore_body: int) -> float | None:
    """Nearest valid echo (m) over all transducers (``origin`` (3,) or (k, 3)), or None when no
    ray returns one. ``rot``: one frame (3, 3) shared by every transducer, or one each (k, 3, 3)."""
    origin = np.atleast_2d(origin)
    rot = np.broadcast_to(rot, (len(origin), 3, 3))
    world = np.einsum("nj,kij->kni", dirs, rot).reshape(-1, 3)
    base = np.repeat(origin, len(dirs), axis=0)
    starts = base + world * cfg.min_range
    ends = base + world * cfg.max_range
    hits = client.rayTestBatch(starts.tolist(), ends.tolist())
    return _nearest_echo(hits, world, cfg, ignore_body)


def cast(client, origins, aims, dirs, cfg: SonarConfig, ignore_body: int) -> float | None:
    """`true_range` for transducers at ``origins`` (a list of (x, y, z)) framed by ``_frame`` of
    their ``aims`` (``boresights``), ``dirs`` a list of (x, y, z) rays: the ray arithmetic on
    plain floats, term for term as the frame product (its zero terms included), once a sonar
    cycle."""
    lo, hi = cfg.min_range, cfg.max_range
    world, starts, ends = [], [], []
    for (ox, oy, oz), (fx, fy) in zip(origins, aims):
        for d0, d1, d2 in dirs:
            wx = d0 * fx + d1 * -fy + d2 * 0.0
            wy = d0 * fy + d1 * fx + d2 * 0.0
            wz = d0 * 0.0 + d1 * 0.0 + d2 * 1.0
            world.append((wx, wy, wz))
            starts.append((ox + wx * lo, oy + wy * lo, oz + wz * lo))
            ends.append((ox + wx * hi, oy + wy * hi, oz + wz * hi))
    hits = client.rayTestBatch(starts, ends)
    for h in hits:
        if h[0] >= 0 and h[0] != ignore_body:
            return _nearest_echo(hits, np.array(world), cfg, ignore_body)
    return None


def _nearest_echo(hits, world: np.ndarray, cfg: SonarConfig, ignore_body: int) -> float | None:
    """The nearest valid echo of a rayTestBatch answer for the rays ``world`` (n, 3), or None."""
    body = np.array([h[0] for h in hits])
    ok = (body >= 0) & (body != ignore_body)
    if not ok.any():
        return None
    frac = np.array([h[2] for h in hits])
    normal = np.array([h[4] for h in hits])
    # specular rejection: the echo misses the receiver beyond the incidence limit
    ok &= -np.einsum("ij,ij->i", world, normal) >= math.cos(cfg.incidence_limit)
    if not ok.any():
        return None
    return float(cfg.min_range + frac[ok].min() * (cfg.max_range - cfg.min_range))


def corrupt(distance: float | None, cfg: SonarConfig, rng: np.random.Generator) -> tuple[float, bool]:
    """Noise, bias and fault modes. Always draws the same number of randoms (determinism)."""
    u_drop, u_phantom, u_where, z = rng.random(), rng.random(), rng.random(), rng.normal()
    if u_phantom < cfg.phantom:
        return cfg.min_range + u_where * (cfg.max_range - cfg.min_range), True
    if distance is None or u_drop < cfg.dropout:
        return cfg.max_range, False
    reading = distance + cfg.bias + (cfg.sigma0 + cfg.sigma_rel * distance) * z
    return float(min(max(reading, cfg.min_range), cfg.max_range)), True


class Sonar:
    """Holds the latency buffer; `update` is called every control step and fires at rate_hz."""

    def __init__(self, cfg: SonarConfig):
        self.cfg = cfg
        self.dirs = cone_directions(cfg)
        self._dirs = [tuple(d) for d in self.dirs.tolist()]
        self.reset()

    def reset(self) -> None:
        self._scene = None  # (client, ignore_body, number of bodies, whether any can echo)
        self.next_t = 0.0
        self.pending = (self.cfg.max_range, False)  # measured last cycle, reported now
        self.output = (self.cfg.max_range, False)
        self.truth: float | None = None

    def update(self, t: float, client, origin_fn, swing_angle: float, ignore_body: int,
               rng: np.random.Generator) -> tuple[float, bool]:
        """`origin_fn()` gives the transducer positions ((3,) or (k, 3)); it is only asked when
        the sonar fires."""
        if not self.cfg.enabled:
            return self.cfg.max_range, False
        if t + 1e-9 >= self.next_t:
            self.next_t += 1.0 / self.cfg.rate_hz
            if self._can_echo(client, ignore_body):
                origins = np.asarray(origin_fn(), dtype=float)
                origins = (origins[None] if origins.ndim == 1 else origins).tolist()
                self.truth = cast(client, origins, boresights(origins, swing_angle, self.cfg), self._dirs, self.cfg,
                                  ignore_body)
            else:  # every ray would miss or meet the machine itself: the cast's answer, None
                self.truth = None
            self.output = self.pending  # one-cycle latency
            self.pending = corrupt(self.truth, self.cfg, rng)
        return self.output

    def _can_echo(self, client, ignore_body: int) -> bool:
        """Whether any body but ``ignore_body`` has a collision shape, checked again whenever
        the number of bodies changes."""
        n = client.getNumBodies()
        scene = self._scene
        if scene is None or scene[0] is not client or scene[1] != ignore_body or scene[2] != n:
            self._scene = scene = (client, ignore_body, n, echo_bodies(client, ignore_body))
        return scene[3]


def echo_bodies(client, ignore_body: int) -> bool:
    """Whether a ray can return anything but ``ignore_body``: some other body with a collision
    shape on its base or a link (visual-only bodies, the ground slab and targets, have none)."""
    for i in range(client.getNumBodies()):
        uid = client.getBodyUniqueId(i)
        if uid != ignore_body and any(client.getCollisionShapeData(uid, link)
                                      for link in range(-1, client.getNumJoints(uid))):
            return True
    return False
