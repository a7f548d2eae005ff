"""How much the property tests draw: one profile for everyone who runs `make test`.

A newcomer and CI draw the same number of examples per property (CI derandomised, so a
landing is reproducible; everyone else from a fresh seed, so every seed must pass).
`make test-long` sets DIGFUZZ_TEST_PROFILE=long: ten times the examples, same properties.
"""

from __future__ import annotations

import os

PROFILE = os.environ.get("DIGFUZZ_TEST_PROFILE", "default")
if PROFILE not in ("default", "long"):
    raise SystemExit(f"DIGFUZZ_TEST_PROFILE={PROFILE!r}: expected 'default' or 'long'")
SCALE = 10 if PROFILE == "long" else 1


def examples(n: int) -> int:
    """The number of examples a property with budget n draws in this profile."""
    return n * SCALE
