"""Experiments over the closed loop: experiment specs (``spec``, ``spec_toml``) run on a
backend (``runner``, ``backends``: worker processes or Ray) into Parquet results
(``results``, ``summary``); the process pool and typed plans underneath (``campaign``), one
episode's wiring (``episode``), and the persistent jax compilation cache the CLI and the
workers enable (``cache``). docs/experiments.md.

This package wires the layers together (like ``digfuzz.cli``): it may import all of them.
"""

from __future__ import annotations

from .cache import cache_dir, enable_compile_cache
from .campaign import CampaignResult, EpisodeResult, Plan, default_workers, run_campaign
from .runner import RunResult, run_experiment, run_spec
from .spec import Experiment, RunSpec, SpecError

__all__ = ["CampaignResult", "EpisodeResult", "Experiment", "Plan", "RunResult", "RunSpec",
           "SpecError", "cache_dir", "default_workers", "enable_compile_cache", "run_campaign",
           "run_experiment", "run_spec"]
