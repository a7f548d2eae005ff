"""The Wilson interval against worked values (Wilson 1927; Newcombe 1998, table I)."""

from __future__ import annotations

import pytest

from digfuzz.experiments.stats import wilson_interval


@pytest.mark.parametrize(("k", "n", "lo", "hi"), [
    (81, 263, 0.2553, 0.3662),  # Newcombe's example 1: 81/263
    (15, 148, 0.0624, 0.1605),  # example 2
    (0, 20, 0.0, 0.1611),  # example 3
    (1, 29, 0.0061, 0.1718),  # example 4
    (200, 200, 0.9812, 1.0),
])
def test_worked_values(k, n, lo, hi):
    got = wilson_interval(k, n)
    assert got == pytest.approx((lo, hi), abs=5e-5)


def test_bounds_and_bad_counts():
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson_interval(5, 4)
