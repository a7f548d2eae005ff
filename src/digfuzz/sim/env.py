"""`ExcavatorEnv`: reset/step over one pybullet client; controllers see only `Observation`.

One `step()` = one control period, then the sensors are sampled. `EnvConfig.physics` picks how:
"reference": physics_hz // control_hz physics steps, the cylinder servo, soil and rock forces in
Python on every one; "fast" (default): pybullet velocity motors set from the same servo law once
per period and fast_physics_hz // control_hz physics substeps run in C, with the reference servo
taking over near rocks and obstacles (docs/simulator.md, "Fast actuation").
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass, field, replace

import numpy as np
import pybullet
from pybullet_utils import bullet_client

from . import kinematics
from .config import Machine, get_machine
from .excavator import Excavator
from .sensors import NoiseConfig, read_sensors, sigma_vector
from .sonar import Sonar, SonarConfig, look_ahead, transducer_offsets


PHYSICS_MODES = ("fast", "reference")
CLEAR_TICKS = 20  # fast physics: control steps of the reference servo after a near contact


@dataclass(frozen=True)
class EnvConfig:
    machine: str = "lab"
    # "reference": the cylinder servo in Python on every physics step; "fast": pybullet velocity
    # motors set from the same servo law once per actuation step, physics substeps in C
    # (docs/simulator.md, "Fast actuation")
    physics: str = "fast"
    physics_hz: int = 1000  # physics steps/s of the reference servo (fast: near contacts)
    # fast: physics steps/s of pybullet's substeps under the velocity motors, away from contacts
    fast_physics_hz: int = 500
    # cylinder servo/soil/rock forces are recomputed at this rate and held over the physics
    # substeps in between (pybullet numSubSteps keeps applied forces across them);
    # None = physics_hz (reference) or control_hz (fast)
    actuation_hz: int | None = None
    # pybullet's constraint-solver iterations per physics step (contacts, anchors, fast-mode
    # motors); None = pybullet's default, 50
    solver_iterations: int | None = None
    control_hz: int = 100
    sonar: SonarConfig = field(default_factory=SonarConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    soil: str | None = "sandy_loam"
    soil_overrides: tuple[tuple[str, float], ...] = ()  # (field, value) on top of the preset
    dig_corridor: float = 1.0  # m, half-width around the theta1 = 0 plane where soil is modelled
    rocks: tuple = ()  # RockSpec
    obstacles: tuple = ()  # ObstacleSpec
    initial_theta: tuple[float, float, float, float] | None = None
    gui: bool = False


@dataclass(frozen=True)
class Command:
    """One control period's command. Either `cylinder_velocity` (m/s) or `joint_velocity` (rad/s),
    3 values each (boom, arm, bucket), or neither (hold); either `swing_torque` (N m) or
    `swing_velocity` (rad/s), or neither (swing velocity 0). Both of a pair, a triple of another
    length or a non-number raise at construction; the values are stored as floats (tuples for
    the triples). NaN/inf are accepted here and read as 0 by `step()`."""

    cylinder_velocity: tuple[float, float, float] | None = None
    joint_velocity: tuple[float, float, float] | None = None
    swing_torque: float | None = None
    swing_velocity: float | None = None

    def __post_init__(self):  # built every control step: the usual float forms pass untouched
        cyl, joint = self.cylinder_velocity, self.joint_velocity
        torque, speed = self.swing_torque, self.swing_velocity
        if cyl is not None:
            if joint is not None:
                raise ValueError("Command: give cylinder_velocity or joint_velocity, not both")
            if (checked := _triple("cylinder_velocity", cyl)) is not cyl:
                object.__setattr__(self, "cylinder_velocity", checked)
        elif joint is not None and (checked := _triple("joint_velocity", joint)) is not joint:
            object.__setattr__(self, "joint_velocity", checked)
        if torque is not None:
            if speed is not None:
                raise ValueError("Command: give swing_torque or swing_velocity, not both")
            if type(torque) is not float:
                object.__setattr__(self, "swing_torque", _number("swing_torque", torque))
        elif speed is not None and type(speed) is not float:
            object.__setattr__(self, "swing_velocity", _number("swing_velocity", speed))


@dataclass(frozen=True)
class Observation:
    t: float
    p_head: np.ndarray
    p_rod: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    tip: np.ndarray
    tip_rz: np.ndarray
    sonar_range: float
    sonar_valid: bool
    fill: float


def _number(name: str, value) -> float:
    if isinstance(value, (str, bytes)):
        raise TypeError(f"Command.{name} must be a number, got {value!r}")
    if not isinstance(value, (int, float)) and np.ndim(value) != 0:
        raise ValueError(f"Command.{name} must be one number, got shape {np.shape(value)}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise TypeError(f"Command.{name} must be a number, got {value!r}") from None


def _triple(name: str, value) -> tuple[float, float, float]:
    """`value` itself when it is already a tuple of 3 floats, else a new one (or an error)."""
    if (type(value) is tuple and len(value) == 3 and type(value[0]) is float and type(value[1]) is float
            and type(value[2]) is float):
        return value
    if isinstance(value, (tuple, list)):
        size = len(value)
    else:
        size = -1 if isinstance(value, str) or np.ndim(value) != 1 else len(value)
    if size != 3:
        got = f"{size} values" if size >= 0 else repr(value)
        raise ValueError(f"Command.{name} needs 3 values (boom, arm, bucket), got {got}")
    try:
        return tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise TypeError(f"Command.{name} needs 3 numbers (boom, arm, bucket), got {value!r}") from None


def _clean(values, n: int) -> list[float]:
    """NaN/inf entries become 0 (a dead input must not move the machine); finite ones are clipped later."""
    if values is None:
        return [0.0] * n
    if isinstance(values, (int, float)):
        values = [values]
    out = [float(v) for v in np.asarray(values, dtype=float).ravel()] if not isinstance(values, (list, tuple)) \
        else [float(v) for v in values]
    if len(out) != n:
        raise ValueError(f"expected {n} values, got {len(out)}")
    return [v if math.isfinite(v) else 0.0 for v in out]


def _clip(x: float, limit: float) -> float:
    return limit if x > limit else (-limit if x < -limit else x)


def cylinder_command(cmd: Command, arms, machine: Machine) -> list[float]:
    """Cylinder speeds (m/s) from either command form, clipped to the flow limit."""
    if cmd.cylinder_velocity is not None:
        v = list(_clean(cmd.cylinder_velocity, 3))
    else:
        v = [w * a for w, a in zip(_clean(cmd.joint_velocity, 3), arms)]
    return [_clip(float(x), c.v_max) for x, c in zip(v, machine.cylinders)]


def swing_command(cmd: Command, machine: Machine) -> tuple[str, float]:
    sw = machine.swing
    if cmd.swing_torque is not None:
        return "torque", _clip(float(_clean([cmd.swing_torque], 1)[0]), sw.torque_max)
    w = _clean([cmd.swing_velocity], 1)[0] if cmd.swing_velocity is not None else 0.0
    return "velocity", _clip(float(w), sw.speed_max)


def _connect(mode: int):
    """A BulletClient with pybullet's C-level "argv[0]=" banner kept off stdout."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):  # no real stdout (captured): nothing to hide
        return bullet_client.BulletClient(connection_mode=mode)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            return bullet_client.BulletClient(connection_mode=mode)
    finally:
        os.dup2(saved, 1)
        os.close(saved)


class ExcavatorEnv:
    def __init__(self, config: EnvConfig | None = None):
        self.config = config or EnvConfig()
        self.machine = get_machine(self.config.machine)
        cfg = self.config
        if cfg.physics not in PHYSICS_MODES:
            raise ValueError(f"physics must be one of {PHYSICS_MODES}, not {cfg.physics!r}")
        fast = cfg.physics == "fast"
        act = cfg.actuation_hz or (cfg.control_hz if fast else cfg.physics_hz)
        hz = cfg.fast_physics_hz if fast else cfg.physics_hz
        if hz % act or act % cfg.control_hz or cfg.physics_hz % cfg.control_hz:
            raise ValueError("need physics_hz (fast: fast_physics_hz) = k * actuation_hz, actuation_hz = "
                             "m * control_hz and physics_hz = n * control_hz")
        self.inner = hz // act  # physics steps per actuation step
        self.substeps = act // cfg.control_hz  # actuation steps per control step
        self.dt = 1.0 / act
        # fast physics: (dt, inner, substeps) of its own steps and of the reference servo's,
        # which takes over near contacts
        self._stepping = {False: (self.dt, self.inner, self.substeps),
                          True: (1.0 / cfg.physics_hz, 1, cfg.physics_hz // cfg.control_hz)}
        self._in_reference = False
        self._clear_ticks = 0
        mode = pybullet.GUI if self.config.gui else pybullet.DIRECT
        self.client = _connect(mode)
        self.robot: Excavator | None = None
        self.sonar = Sonar(replace(self.config.sonar, look_ahead=look_ahead(self.config.sonar, self.machine)))
        self._sigma = sigma_vector(self.machine, self.config.noise).tolist()
        self._sonar_offsets = transducer_offsets(self.config.sonar, self.machine)
        self.world = None
        self.rng = np.random.default_rng(0)
        self._obs: Observation | None = None

    # --- episode -----------------------------------------------------------------------------
    def reset(self, seed: int = 0) -> Observation:
        c = self.client
        c.resetSimulation()
        self.dt, self.inner, self.substeps = self._stepping[False]
        self._in_reference, self._clear_ticks = False, 0
        c.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSubSteps=self.inner if self.inner > 1 else 0,
                                    deterministicOverlappingPairs=1)
        if self.config.solver_iterations is not None:
            c.setPhysicsEngineParameter(numSolverIterations=int(self.config.solver_iterations))
        c.setGravity(0.0, 0.0, -9.81)
        self.rng = np.random.default_rng(seed)
        self.robot = Excavator(c, self.machine, self.config.physics)
        theta = self.config.initial_theta or self.machine.home
        self.robot.reset(theta, self.dt, self.inner)
        from .world import World  # soil, rocks and obstacles around the robot

        self.world = World(c, self.robot, self.config, self.rng)
        self.world._held = self.inner > 1  # forces held over substeps: rocks use the exact drag
        self.sonar.reset()
        self.t = 0.0
        self._q, self._qd = self.robot.joint_state()
        self._q, self._qd = self._q.tolist(), self._qd.tolist()  # plain floats between ticks
        self.arms = self.robot.moment_arm_list(self._q)
        self._obs = self._observe()
        return self._obs

    def step(self, command: Command) -> Observation:
        if self.robot is None:
            raise RuntimeError("call reset() before step()")
        v_cmd = cylinder_command(command, self.arms, self.machine)
        swing = swing_command(command, self.machine)
        if self.config.physics == "fast":
            self._choose_stepping()
        self.robot.begin_control_period(v_cmd, swing, self.arms, self._q)
        self.robot.physics_steps(self.substeps, self.dt, self.world.before_physics_step)
        self.robot.end_control_period()
        self.t += self.substeps * self.dt
        self._q, self._qd = self.robot.period_lists()
        self.arms = self.robot.moment_arm_list(self._q)
        self.world.after_control_step(self.t, self._q)
        self._obs = self._observe(period_mean=True)
        return self._obs

    def _choose_stepping(self) -> None:
        """Fast physics: the reference servo (Python, every physics step) while the bucket is
        near a rock or the machine near an obstacle, and for CLEAR_TICKS after; the velocity
        motors everywhere else. The switch keeps the cylinder forces."""
        if self.world.near_contact:
            self._clear_ticks = CLEAR_TICKS
        elif self._clear_ticks:
            self._clear_ticks -= 1
        want = self._clear_ticks > 0
        if want == self._in_reference:
            return
        self._in_reference = want
        self.dt, self.inner, self.substeps = self._stepping[want]
        self.client.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSubSteps=self.inner if self.inner > 1 else 0)
        self.world._held = self.inner > 1
        if want:
            self.robot.to_reference()
        else:
            self.robot.to_fast(self.inner, self.world.last_soil_torque)

    def _observe(self, period_mean: bool = False) -> Observation:
        q, qd = self._q, self._qd
        servo = self.robot.servo
        force = servo.force_mean if period_mean else servo.force  # read_sensors only reads it
        p_head, p_rod, th, thd = read_sensors(force, q, qd, self.machine, self.config.noise, self._sigma, self.rng)
        r, z, _ = kinematics.fk(q, self.machine)
        q0 = q[0]
        tip = np.array([r * math.cos(q0), r * math.sin(q0), z])
        rng_, valid = self.sonar.update(self.t, self.client, self.sonar_origins, q0, self.robot.body, self.rng)
        return Observation(t=self.t, p_head=p_head, p_rod=p_rod, theta=th, theta_dot=thd, tip=tip,
                           tip_rz=np.array([r, z]), sonar_range=float(rng_), sonar_valid=bool(valid),
                           fill=float(self.world.fill))

    def sonar_origin(self) -> np.ndarray:
        """World position of the reference transducer (the first)."""
        return self.sonar_origins()[0]

    def sonar_origins(self) -> np.ndarray:
        """(k, 3) world positions of every transducer (kinematics.link_point on plain floats:
        the mount link's frame once, then each offset)."""
        q, m = self._q, self.machine
        (r0, z0), (lb, la, _) = m.boom_pivot, m.lengths
        pb = float(q[1])
        pa = pb - float(q[2])
        pr, pz, a = r0 + lb * math.cos(pb), z0 + lb * math.sin(pb), pb
        if self.config.sonar.mount_link == "bucket":
            pr, pz, a = pr + la * math.cos(pa), pz + la * math.sin(pa), pa - float(q[3])
        elif self.config.sonar.mount_link != "arm":
            raise ValueError(f"sonar mount_link must be 'arm' or 'bucket', not {self.config.sonar.mount_link!r}")
        else:
            a = pa
        ca, sa, c1, s1 = math.cos(a), math.sin(a), math.cos(q[0]), math.sin(q[0])
        out = []
        for ox, oy, oz in self._sonar_offsets:
            r = pr + ox * ca - oz * sa
            z = pz + ox * sa + oz * ca
            out.append((r * c1 - oy * s1, r * s1 + oy * c1, z))
        return np.array(out)

    def info(self) -> dict:
        q = self._q  # the joint state at the end of the last step (nothing moved the bodies since)
        r, z, _ = kinematics.fk(q, self.machine)
        q0 = q[0]
        truth = {
            "t": self.t, "theta": np.array(q), "tip": np.array([r * math.cos(q0), r * math.sin(q0), z]),
            "tip_rz": np.array([r, z]),
            "cyl_force": self.robot.servo.force.copy(), "stalled": self.robot.servo.stalled.copy(),
            "sonar_true_range": self.sonar.truth,
        }
        truth.update(self.world.info())
        return truth

    @property
    def observation(self) -> Observation | None:
        return self._obs

    def render_png(self, path: str, width: int = 640, height: int = 480) -> None:
        from .render import camera_png

        camera_png(self, path, width, height)

    def close(self) -> None:
        try:
            self.client.disconnect()
        except pybullet.error:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
