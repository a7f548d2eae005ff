"""Shared test setup: one hypothesis profile (derandomised when CI is set), x64 available."""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, settings

from tests.profile import PROFILE, examples

settings.register_profile(
    PROFILE, derandomize=bool(os.environ.get("CI")), deadline=None, print_blob=True,
    max_examples=examples(100), suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(PROFILE)

# The kernel is tested in float64 as well as float32; x64 must be on before jax is used.
os.environ.setdefault("JAX_ENABLE_X64", "1")
os.environ.setdefault("JAX_PLATFORMS", "cpu")


def pytest_collection_modifyitems(config, items):
    """`@pytest.mark.slow` tests (the long sweeps, the deepest scale cases) run only when
    asked for with `-m slow`; `make test` stays the profile a newcomer and CI run."""
    if "slow" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="long: run with -m slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
