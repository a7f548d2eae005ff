"""The contract between rulesets, kernels and machines (docs/runtime.md, "The contract").

A leaf package: it imports nothing else of digfuzz, so the language, the compiler, the
runtime and the simulator can all depend on it.

- ``units``: the unit vocabulary (symbol, dimension, SI value);
- ``profile``: machine profiles (sensor signals, actuation channels, roles) from TOML;
- ``signature``: a kernel's public Signature and the KernelLike protocol;
- ``kernel_state``: a kernel's State and Trace (typed pytrees, every kernel form alike).
"""

from .kernel_state import SampledSet, State, Trace
from .profile import (GIVE_UP, OBSTACLE, TRIES, Channel, MachineProfile, Role, Signal,
                      load_profile, profile_names)
from .signature import Gate, KernelLike, Port, RoleBinding, Signature

__all__ = ["GIVE_UP", "OBSTACLE", "TRIES", "Channel", "Gate", "KernelLike", "MachineProfile", "Port", "Role", "RoleBinding",
           "Signal", "Signature", "load_profile", "profile_names"]
