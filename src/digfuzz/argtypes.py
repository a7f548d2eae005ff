"""argparse types the command lines share (`digfuzz` and `python -m digfuzz.sim`): a bad
value is a usage error naming the flag (exit code 2), never an internal error later."""

from __future__ import annotations

import argparse


def _integer(text: str, low: int, expected: str, below: str) -> int:
    """An integer >= low; ``below`` is the message for a smaller one ({value} in it)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
    if value < low:
        raise argparse.ArgumentTypeError(below.format(value=value))
    return value


def positive_int(text: str) -> int:
    """An integer >= 1."""
    return _integer(text, 1, "a positive integer", "must be at least 1, got {value}")


def seed(text: str) -> int:
    """A seed: an integer >= 0 (numpy's generators take no negative seed)."""
    return _integer(text, 0, "a seed (an integer >= 0)", "a seed is an integer >= 0, got {value}")


def seconds(text: str) -> float:
    """A duration in seconds >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value
