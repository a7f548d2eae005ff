"""Experiments over the closed loop: campaigns of (scenario, seed) episodes run in parallel
worker processes, with typed plans and results (``campaign``), and the persistent jax
compilation cache the CLI and the workers enable (``cache``).

This package wires the layers together (like ``digfuzz.cli``): it may import all of them.
"""

from __future__ import annotations

from .cache import cache_dir, enable_compile_cache
from .campaign import CampaignResult, EpisodeResult, Plan, default_workers, run_campaign

__all__ = ["CampaignResult", "EpisodeResult", "Plan", "cache_dir", "default_workers",
           "enable_compile_cache", "run_campaign"]
