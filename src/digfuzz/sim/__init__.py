"""digfuzz.sim

Importing the package loads nothing heavy: pybullet comes with `digfuzz.sim.env`, gymnasium with
`digfuzz.sim.gym_env` (also reached lazily as `digfuzz.sim.ExcavatorGymEnv`), which registers
`ENV_ID` with gymnasium.
"""

ENV_ID = "digfuzz/Excavator-v0"

__all__ = ["ENV_ID", "ExcavatorGymEnv"]


def __getattr__(name):
    if name == "ExcavatorGymEnv":
        from .gym_env import ExcavatorGymEnv

        return ExcavatorGymEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
