"""Figures of a results file: success rates per scenario with their 95 % Wilson intervals,
and the same per variation (one panel per scenario) where the file has variations.
"""

from __future__ import annotations

import math

import numpy as np

from ..plots import agg_pyplot, save_figure
from .data import BASELINE, Rate

PANEL_COLUMNS = 3  # sensitivity panels per row


def _errors(rates) -> np.ndarray:
    """(2, n) distances from each rate down to lo and up to hi, in %."""
    return 100 * np.array([[r.rate - r.lo for r in rates], [r.hi - r.rate for r in rates]])


def plot_success_rates(rates: tuple[Rate, ...], path, title: str = "success rate per scenario"):
    """A dot per scenario at its rate, whiskers over its Wilson interval, n beside it."""
    plt = agg_pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 0.9 + 0.38 * len(rates)))
    y = np.arange(len(rates))
    ax.errorbar([100 * r.rate for r in rates], y, xerr=_errors(rates), fmt="o", color="C0",
                ecolor="C0", capsize=3)
    beside = ax.get_yaxis_transform()  # x in axes fractions: the counts right of the frame
    for k, r in enumerate(rates):
        ax.text(1.01, k, f"{r.passed}/{r.n}", transform=beside, va="center", fontsize=8)
    ax.set_yticks(y)
    ax.set_yticklabels([r.scenario for r in rates])
    ax.invert_yaxis()
    ax.set_xlim(-2, 102)
    ax.set_xlabel("runs passed (%), whiskers: 95 % Wilson interval")
    ax.grid(axis="x", color="0.9")
    ax.set_title(title, fontsize=10)
    return save_figure(plt, fig, path)


def plot_sensitivity(rates: tuple[Rate, ...], scenarios, variations, path):
    """One panel per scenario: its success rate under each variation, the baseline first."""
    plt = agg_pyplot()
    cols = min(PANEL_COLUMNS, len(scenarios))
    nrows = math.ceil(len(scenarios) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 0.8 + (0.9 + 0.3 * len(variations)) * nrows),
                             squeeze=False, sharex=True)
    for ax, name in zip(axes.flat, scenarios):
        mine = {r.variation: r for r in rates if r.scenario == name}
        shown = [mine[v] for v in variations if v in mine]
        y = np.array([variations.index(r.variation) for r in shown])
        colours = ["C1" if r.variation == BASELINE else "C0" for r in shown]
        ax.errorbar([100 * r.rate for r in shown], y, xerr=_errors(shown), fmt="none", ecolor="0.5",
                    capsize=2)
        ax.scatter([100 * r.rate for r in shown], y, c=colours, zorder=3, s=18)
        ax.set_yticks(range(len(variations)))
        ax.set_yticklabels(variations, fontsize=8)
        ax.set_ylim(len(variations) - 0.5, -0.5)
        ax.set_xlim(-2, 102)
        ax.grid(axis="x", color="0.9")
        ax.set_title(name, fontsize=9)
    for ax in list(axes.flat)[len(scenarios):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("passed (%)", fontsize=8)
    # the page's caption says what the colours and whiskers are
    return save_figure(plt, fig, path)
