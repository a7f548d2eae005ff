"""`ExcavatorGymEnv`: gymnasium's conventions over `ExcavatorEnv` (a thin wrapper; the closed loop
in `digfuzz.runtime` keeps using `ExcavatorEnv` and `Command` directly).

Importing this module registers ``digfuzz/Excavator-v0``; without importing it first,
``gymnasium.make("digfuzz.sim.gym_env:digfuzz/Excavator-v0")`` imports it for you.
Spaces, seeding, reset options, reward and episode ends: see `ExcavatorGymEnv`'s docstring and
docs/sim-api.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, ClassVar

import gymnasium
import numpy as np
import pybullet
from gymnasium import spaces

from . import ENV_ID, hydraulics
from .config import Machine, get_machine
from .env import Command, EnvConfig, ExcavatorEnv, Observation
from .scenarios import Scenario, load_scenario
from .sensors import NoiseConfig
from .sonar import SonarConfig

# rad added to each side of the joint limits in the `theta` bounds: pybullet holds a limit with a
# stiff constraint, not exactly, and the encoders add noise (plus 8 sigma of it when noise is on)
JOINT_SLACK = 0.05
ARM_GRID = 2001  # poses per joint range scanned for the shortest moment arm
OPTION_KEYS = frozenset({"scenario", "jitter_seed", "max_episode_time"})

RewardFn = Callable[[dict, np.ndarray, dict], float]


def joint_speed_limits(machine: Machine | str) -> np.ndarray:
    """(4,) rad/s: the swing's speed limit and, per boom/arm/bucket, the cylinder flow limit over the
    shortest moment arm in the joint's range (the fastest the joint can go at any pose)."""
    m = get_machine(machine)
    out = [m.swing.speed_max]
    for j, cyl in enumerate(m.cylinders, start=1):
        lo, hi = m.joint_lower[j], m.joint_upper[j]
        arms = [hydraulics.moment_arm(cyl, th, lo) for th in np.linspace(lo, hi, ARM_GRID)]
        out.append(cyl.v_max / min(arms))
    return np.array(out)


def action_space_for(machine: Machine | str) -> spaces.Box:
    """Joint velocity commands (swing, boom, arm, bucket) in rad/s, ± `joint_speed_limits`."""
    high = joint_speed_limits(machine)
    return spaces.Box(-high, high, dtype=np.float64)


def observation_space_for(machine: Machine | str, sonar: SonarConfig | None = None,
                          noise: NoiseConfig | None = None) -> spaces.Dict:
    """A Dict of Boxes keyed like `Observation`'s fields, with the machine's physical bounds."""
    m = get_machine(machine)
    sonar = sonar or SonarConfig()
    noise = noise or NoiseConfig()
    slack = JOINT_SLACK + (8.0 * noise.angle_sigma if noise.enabled else 0.0)
    reach = sum(m.lengths)
    r0, z0 = m.boom_pivot
    xy = abs(r0) + reach

    def box(low, high, shape):
        return spaces.Box(np.broadcast_to(np.asarray(low, float), shape).copy(),
                          np.broadcast_to(np.asarray(high, float), shape).copy(), dtype=np.float64)

    return spaces.Dict({
        "t": box(0.0, math.inf, (1,)),
        "p_head": box(0.0, m.relief, (3,)),
        "p_rod": box(0.0, m.relief, (3,)),
        "theta": box(np.array(m.joint_lower) - slack, np.array(m.joint_upper) + slack, (4,)),
        "theta_dot": box(-math.inf, math.inf, (4,)),
        "tip": box((-xy, -xy, z0 - reach), (xy, xy, z0 + reach), (3,)),
        "tip_rz": box((r0 - reach, z0 - reach), (r0 + reach, z0 + reach), (2,)),
        "sonar_range": box(sonar.min_range, sonar.max_range, (1,)),
        "sonar_valid": spaces.Discrete(2),
        "fill": box(0.0, 1.0, (1,)),
    })


def observation_dict(obs: Observation) -> dict[str, Any]:
    """An `Observation` as the Dict space's value (fresh float64 arrays; `sonar_valid` 0 or 1)."""
    return {
        "t": np.array([obs.t]), "p_head": np.array(obs.p_head, dtype=np.float64),
        "p_rod": np.array(obs.p_rod, dtype=np.float64), "theta": np.array(obs.theta, dtype=np.float64),
        "theta_dot": np.array(obs.theta_dot, dtype=np.float64), "tip": np.array(obs.tip, dtype=np.float64),
        "tip_rz": np.array(obs.tip_rz, dtype=np.float64), "sonar_range": np.array([obs.sonar_range]),
        "sonar_valid": int(bool(obs.sonar_valid)), "fill": np.array([obs.fill]),
    }


def _finite(obs: Observation) -> bool:
    return all(np.all(np.isfinite(v)) for v in (obs.t, obs.p_head, obs.p_rod, obs.theta, obs.theta_dot,
                                                obs.tip, obs.sonar_range, obs.fill))


class ExcavatorGymEnv(gymnasium.Env):
    """The simulated hydraulic excavator as a `gymnasium.Env` (id ``digfuzz/Excavator-v0``).

    A test bed for controllers rather than an RL task: the default reward is 0.0. One `step` is
    one control period of the wrapped `ExcavatorEnv` (``1 / control_hz`` s, 10 ms by default).

    ## Action Space

    ``Box(-high, high, (4,), float64)``: joint velocity commands in rad/s, in `theta`'s order,
    sent as ``Command(swing_velocity=a[0], joint_velocity=a[1:])``. Actions outside the box are
    clipped to it; NaN entries are read as 0. ``high`` is the swing's speed limit and, per
    hydraulic joint, the flow limit over the shortest moment arm in its range, v_max / min r(θ)
    (`joint_speed_limits`): at poses with a longer arm the cylinder's flow limit clips lower.

    | Num | Action                         | Unit  | Min   | Max (lab) | Max (20t) |
    |-----|--------------------------------|-------|-------|-----------|-----------|
    | 0   | swing velocity θ̇1 (speed loop) | rad/s | -Max  | 0.66      | 1.18      |
    | 1   | boom joint velocity θ̇2         | rad/s | -Max  | 0.351     | 1.32      |
    | 2   | arm joint velocity θ̇3          | rad/s | -Max  | 2.98      | 0.491     |
    | 3   | bucket joint velocity θ̇4       | rad/s | -Max  | 5.44      | 5.13      |

    ## Observation Space

    ``Dict`` keyed like `Observation`'s fields, every Box float64 (`observation_space_for`).
    Pressures, angles and rates carry the configured sensor noise, the sonar its own noise and
    faults; the tip and fill are computed from the true state. Bounds for the lab machine (L = sum of the link
    lengths 2.85 m, boom pivot (r0, z0) = (0.25, 0.65) m; the 20t machine: relief 35 MPa, L =
    10.07 m, (0.15, 1.9) m, its own joint limits):

    | Key           | Shape | Unit  | Min                   | Max                   |
    |---------------|-------|-------|-----------------------|-----------------------|
    | `t`           | (1,)  | s     | 0                     | inf                   |
    | `p_head`      | (3,)  | Pa    | 0                     | relief (24.5e6)       |
    | `p_rod`       | (3,)  | Pa    | 0                     | relief (24.5e6)       |
    | `theta`       | (4,)  | rad   | joint_lower - slack   | joint_upper + slack   |
    | `theta_dot`   | (4,)  | rad/s | -inf                  | inf                   |
    | `tip`         | (3,)  | m     | (-3.1, -3.1, -2.2)    | (3.1, 3.1, 3.5)       |
    | `tip_rz`      | (2,)  | m     | (r0 - L, z0 - L)      | (r0 + L, z0 + L)      |
    | `sonar_range` | (1,)  | m     | sonar min_range 0.02  | sonar max_range 4.0   |
    | `sonar_valid` | Discrete(2) | | 0: no echo            | 1: echo               |
    | `fill`        | (1,)  | 1     | 0                     | 1                     |

    `theta` is (θ1 swing, θ2 boom, θ3 arm, θ4 bucket); lab joint limits (-2.4, -0.51, 0.30,
    -0.50) .. (2.4, 0.72, 2.85, 2.70) rad, slack = `JOINT_SLACK` 0.05 rad + 8 σ of the angle noise.
    `tip` x, y lie within ±(|r0| + L) and z within z0 ± L (the reach sphere). The rates are
    unbounded: a freed rock or a swing driven in torque mode can exceed the commanded limits.
    `sonar_range` reads max_range when there is no echo.

    ## Starting State, Seeding and Options

    `reset(seed=s)` resets the wrapped env with ``ExcavatorEnv.reset(seed=s)`` (the same first
    observation and noise stream as the closed loop's ``env.reset(seed=s)``). `reset()` with
    ``seed=None`` keeps the generator: the episode's seed is drawn from `np_random`, so the
    stream goes on (the very first unseeded reset seeds from the OS's entropy). `np_random` is
    the generator the simulator's noise draws from; ``info["seed"]`` is the episode's seed.
    `options` (a dict, each key optional, each setting kept for later episodes until changed):
    ``"scenario"``: a scenario name or `Scenario` (rebuilds the world; the machine and sonar
    range must match the declared spaces; without ``"jitter_seed"`` it is the nominal scenario),
    ``"jitter_seed"``: sample the given (or current) scenario's jitter ranges with this seed
    (None: nominal), ``"max_episode_time"``: seconds of simulated time.

    ## Rewards and Episode End

    Reward: ``reward_fn(obs, action, info)`` if given, else 0.0. Terminated: a reading is
    non-finite, or (``terminate_on_contact``, default True) the machine touches an obstacle
    (``info["contacts"]`` non-empty; the dump marker does not count). Truncated: simulated time
    reaches ``max_episode_time`` (default 60 s, as the runtime's LoopConfig.max_time).
    ``info`` is the ground truth `ExcavatorEnv.info()` plus ``"seed"``: metrics only, never
    a controller input.

    ## Rendering

    ``render_mode="rgb_array"``: a (height, width, 3) uint8 pybullet TinyRenderer camera image
    (``render_size`` = (width, height), default (320, 240)).
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(self, scenario: str | Scenario | None = None, *, config: EnvConfig | None = None,
                 jitter_seed: int | None = None, max_episode_time: float = 60.0,
                 reward_fn: RewardFn | None = None, terminate_on_contact: bool = True,
                 render_mode: str | None = None, render_size: tuple[int, int] = (320, 240)):
        if scenario is not None and config is not None:
            raise ValueError("give a scenario or an EnvConfig, not both")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, "
                             f"not {render_mode!r}")
        self.render_mode = render_mode
        self.render_size = (int(render_size[0]), int(render_size[1]))
        self.reward_fn = reward_fn
        self.terminate_on_contact = bool(terminate_on_contact)
        self.max_episode_time = _positive_time(max_episode_time)
        self._scenario: Scenario | None = None
        self._jitter_seed = jitter_seed
        if scenario is not None:
            self._scenario = _load(scenario, jitter_seed)
            cfg = self._scenario.env_config
        else:
            if jitter_seed is not None:
                raise ValueError("jitter_seed needs a scenario")
            cfg = config or EnvConfig()
        self.sim = ExcavatorEnv(cfg)
        self.machine = self.sim.machine
        self.observation_space = observation_space_for(self.machine, cfg.sonar, cfg.noise)
        self.action_space = action_space_for(self.machine)
        self.metadata = {**type(self).metadata, "render_fps": cfg.control_hz}
        self._episode_seed: int | None = None

    # --- gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._apply_options(options or {})
        episode_seed = seed if seed is not None else int(self.np_random.integers(0, 2**63 - 1))
        obs = self.sim.reset(seed=episode_seed)
        # the simulator's own generator (default_rng(episode_seed)) becomes np_random
        self._np_random, self._np_random_seed = self.sim.rng, episode_seed
        self._episode_seed = episode_seed
        return observation_dict(obs), self._info()

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (4,):
            raise ValueError(f"action needs shape (4,) (swing, boom, arm, bucket rad/s), got {a.shape}")
        a = np.clip(a, self.action_space.low, self.action_space.high)
        obs = self.sim.step(Command(joint_velocity=tuple(a[1:].tolist()), swing_velocity=float(a[0])))
        out, info = observation_dict(obs), self._info()
        terminated = not _finite(obs) or (self.terminate_on_contact and bool(info["contacts"]))
        half_step = 0.5 / self.sim.config.control_hz
        truncated = obs.t >= self.max_episode_time - half_step
        reward = float(self.reward_fn(out, a, info)) if self.reward_fn is not None else 0.0
        return out, reward, bool(terminated), bool(truncated), info

    def render(self):
        if self.render_mode is None:
            gymnasium.logger.warn("render() without a render_mode: give render_mode='rgb_array'")
            return None
        width, height = self.render_size
        c, reach = self.sim.client, sum(self.machine.lengths)
        view = c.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=[0.45 * reach, 0.25 * reach, 0.1 * reach], distance=1.6 * reach,
            yaw=30.0, pitch=-22.0, roll=0.0, upAxisIndex=2)
        proj = c.computeProjectionMatrixFOV(fov=50.0, aspect=width / height, nearVal=0.05,
                                            farVal=20.0 * reach)
        img = c.getCameraImage(width, height, view, proj, renderer=pybullet.ER_TINY_RENDERER)
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
        return np.ascontiguousarray(rgba[:, :, :3])

    def close(self):
        self.sim.close()

    # --- helpers -----------------------------------------------------------------------------
    def _info(self) -> dict:
        info = self.sim.info()
        info["seed"] = self._episode_seed
        return info

    def _apply_options(self, options: dict) -> None:
        unknown = sorted(set(options) - OPTION_KEYS)
        if unknown:
            raise ValueError(f"unknown reset options {unknown}; known: {sorted(OPTION_KEYS)}")
        if "max_episode_time" in options:
            self.max_episode_time = _positive_time(options["max_episode_time"])
        if "scenario" not in options and "jitter_seed" not in options:
            return
        jitter = options.get("jitter_seed", None if "scenario" in options else self._jitter_seed)
        target = options.get("scenario", self._scenario.name if self._scenario else None)
        if target is None:
            raise ValueError("the jitter_seed option needs a scenario (this env was built from an EnvConfig)")
        scenario = _load(target, jitter)
        if scenario == self._scenario:
            return
        cfg = scenario.env_config
        space = observation_space_for(cfg.machine, cfg.sonar, cfg.noise)
        if get_machine(cfg.machine) != self.machine or space != self.observation_space:
            raise ValueError(f"scenario {scenario.name!r} needs other spaces (machine {cfg.machine!r}, "
                             f"sonar range {cfg.sonar.max_range} m): make a new env for it")
        self.sim.close()
        self.sim = ExcavatorEnv(cfg)
        self._scenario, self._jitter_seed = scenario, jitter


def _load(scenario: str | Scenario, jitter_seed: int | None) -> Scenario:
    """A scenario by name, or as given; a jitter seed re-reads the scenario's file by its name."""
    if isinstance(scenario, Scenario) and jitter_seed is None:
        return scenario
    name = scenario.name if isinstance(scenario, Scenario) else scenario
    return load_scenario(name, jitter_seed=jitter_seed)


def _positive_time(value) -> float:
    t = float(value)
    if not (t > 0.0 and math.isfinite(t)):
        raise ValueError(f"max_episode_time must be a positive number of seconds, got {value!r}")
    return t


def register() -> None:
    """Register ``digfuzz/Excavator-v0`` with gymnasium (done on import; calling again is a no-op)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="digfuzz.sim.gym_env:ExcavatorGymEnv", nondeterministic=False)


register()
