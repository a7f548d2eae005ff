"""Signal conditioning: linear scaling between sensor units and rule universes, rate
and saturation limits, a first-order filter. Pure numpy over arrays with a leading
batch axis; nothing here keeps state of its own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LinearMap:
    """Maps ``src`` ranges onto ``dst`` ranges element-wise (one pair per channel).

    ``u = dst_lo + (x - src_lo) (dst_hi - dst_lo) / (src_hi - src_lo)``, the formula of
    docs/semantics.md §1 step 2 for ``input ... in [lo, hi] from [s0, s1]``.
    """

    src_lo: np.ndarray
    src_hi: np.ndarray
    dst_lo: np.ndarray
    dst_hi: np.ndarray

    @classmethod
    def of(cls, src, dst) -> LinearMap:
        """``src``/``dst``: sequences of (lo, hi) pairs, one per channel."""
        s = np.asarray(src, dtype=float).reshape(-1, 2)
        d = np.asarray(dst, dtype=float).reshape(-1, 2)
        if s.shape != d.shape:
            raise ValueError(f"{len(s)} source ranges for {len(d)} destination ranges")
        if np.any(s[:, 0] == s[:, 1]):
            raise ValueError("a source range has zero width")
        return cls(s[:, 0], s[:, 1], d[:, 0], d[:, 1])

    def __call__(self, x):
        x = np.asarray(x, dtype=float)
        gain = (self.dst_hi - self.dst_lo) / (self.src_hi - self.src_lo)
        return self.dst_lo + (x - self.src_lo) * gain

    def inverse(self) -> LinearMap:
        return LinearMap(self.dst_lo, self.dst_hi, self.src_lo, self.src_hi)


def saturate(x, lo, hi):
    """Clip to [lo, hi]; NaN stays NaN (the safety layer decides what a NaN means)."""
    return np.minimum(np.maximum(x, lo), hi)


def rate_limit(previous, target, max_step):
    """Move from ``previous`` toward ``target`` by at most ``max_step`` per call."""
    step = np.clip(np.asarray(target, float) - previous, -np.asarray(max_step), max_step)
    return previous + step


def low_pass(previous, sample, alpha):
    """Exponential smoothing, alpha in (0, 1]: 1 passes the sample through."""
    return previous + alpha * (np.asarray(sample, float) - previous)


def finite_or(x, fallback):
    """``x`` where finite, else ``fallback`` (broadcast)."""
    x = np.asarray(x, dtype=float)
    return np.where(np.isfinite(x), x, fallback)
