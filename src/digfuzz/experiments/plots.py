"""Figures of an episode (matplotlib, Agg backend: files only, no display).

- ``plot_dig``: the paper's Fig. 4 style - curve 1 the planned path, curve 2 the actual
  tip path, in the dig plane; the rock's true outline and the ground line for reference.
- ``plot_transport``: swing angle and swing speed against the sonar distance estimate,
  with dd and d0 marked, and the true clearance over time.
- ``plot_pressures``: the cylinder head pressures and their change Δp over time, as the
  digging rules read them, the digging phase shaded.
- ``plot_rule_timeline``: every rule's firing degree over time as an image strip (rules x
  ticks), with the facts and events the rules conclude under it.

Every function takes a path or a binary file object (a report embeds the bytes).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..runtime import cycle

DPI = 110
PA_PER_MPA = 1e6


def agg_pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(plt, fig, path):
    """Lay out, write and close a figure (closing frees it: campaigns draw hundreds)."""
    fig.tight_layout()
    if isinstance(path, (str, os.PathLike)):
        path = Path(path)
    fig.savefig(path, dpi=DPI, format="png")
    plt.close(fig)
    return path


def plot_dig(episode, ctx, path, title: str | None = None, row: int = 0) -> Path:
    plt = agg_pyplot()
    a = episode.arrays()
    phase = a["phase"][:, row]
    tip = a["tip_rz"][:, row]
    dig = phase == cycle.DIG
    fig, ax = plt.subplots(figsize=(7, 4))
    plan = np.asarray(ctx.planned)
    # the plan drawn over the tip path: where the tip follows it, both stay visible
    ax.plot(plan[:, 0], plan[:, 1], "k--", lw=1.5, label="1: planned path", zorder=3)
    ax.plot(tip[dig, 0], tip[dig, 1], "C0-", lw=2, label="2: actual path")
    lift = np.isin(phase, (cycle.LIFT, cycle.DONE))
    if np.any(lift):
        ax.plot(tip[lift, 0], tip[lift, 1], "C0:", lw=1, label="lift")
    ax.axhline(0.0, color="0.5", lw=0.8)
    if ctx.rock_box is not None:
        r0, r1, z0, z1 = ctx.rock_box
        ax.add_patch(plt.Rectangle((r0, z0), r1 - r0, z1 - z0, color="0.6", alpha=0.6,
                                   label="rock (true, start)"))
    ax.set_xlabel("r, distance from the swing axis (m)")
    ax.set_ylabel("z, height (m)")
    ax.invert_xaxis()  # the dig moves toward the machine: left to right in the figure
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title or ctx.name)
    return save_figure(plt, fig, path)


def plot_transport(episode, ctx, path, title: str | None = None, row: int = 0) -> Path:
    plt = agg_pyplot()
    a = episode.arrays()
    phase = a["phase"][:, row]
    out = phase == cycle.SWING
    d = a["swing_d"][:, row] if "swing_d" in a else np.full(len(phase), np.inf)
    theta = a["theta"][:, row, 0]
    omega = a["theta_dot"][:, row, 0]
    t = a["t"][:, row]
    clearance = np.array([tr[row]["clearance"] for tr in episode.truth])
    seen = out & np.isfinite(d)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    ax1, ax2, ax3 = axes
    ax1.plot(d[seen], theta[seen], "C0.", ms=3)
    ax1.set_xlabel("sonar distance estimate d (m)")
    ax1.set_ylabel("swing angle θ1 (rad)")
    ax2.plot(d[seen], omega[seen], "C1.", ms=3)
    ax2.set_xlabel("sonar distance estimate d (m)")
    ax2.set_ylabel("swing speed θ̇1 (rad/s)")
    for ax in (ax1, ax2):
        if not np.any(seen):
            ax.text(0.5, 0.5, "the sonar saw no surface\nduring the swing", transform=ax.transAxes,
                    ha="center", va="center", color="0.4")
        ax.axvline(ctx.dd, color="r", lw=1, label="Δd (surface)")
        ax.axvline(ctx.d0, color="0.5", lw=1, ls="--", label="d0 (region)")
        ax.invert_xaxis()
        ax.legend(fontsize=8)
    ax3.plot(t, np.minimum(clearance, 1.0), "C2-", label="true clearance (capped 1 m)")
    ax3.axhline(ctx.dd, color="r", lw=1, label="Δd")
    ax3.axhspan(0.8 * ctx.dd, 1.2 * ctx.dd, color="r", alpha=0.1, label="Δd ± 20 %")
    ax3.set_xlabel("time (s)")
    ax3.set_ylabel("clearance (m)")
    ax3.legend(fontsize=8)
    fig.suptitle(title or ctx.name)
    return save_figure(plt, fig, path)


def _dig_spans(t, phase):
    """(start, end) times of each stretch of ticks in the DIG phase."""
    dig = np.concatenate([[False], phase == cycle.DIG, [False]])
    edges = np.flatnonzero(np.diff(dig.astype(np.int8)))
    return [(t[a], t[min(b, len(t) - 1)]) for a, b in zip(edges[::2], edges[1::2])]


def _shade_dig(ax, spans, label: bool = True):
    for k, (a, b) in enumerate(spans):
        ax.axvspan(a, b, color="C2", alpha=0.08, lw=0, label="digging" if label and k == 0 else None)


def pressure_change(p: np.ndarray, window: int, mean: bool) -> np.ndarray:
    """Δp of a (T, k) pressure series as the digging controller forms it: the difference of
    the means of the last two ``window``-tick windows (``mean``), else p(k) - p(k - window);
    0 until the history is full."""
    dp = np.zeros_like(p)
    if mean:
        c = np.cumsum(np.vstack([np.zeros((1, p.shape[1])), p]), axis=0)
        k = np.arange(2 * window - 1, len(p))  # sum of the last window minus the one before
        dp[k] = (c[k + 1] - 2 * c[k + 1 - window] + c[k + 1 - 2 * window]) / window
    else:
        dp[window:] = p[window:] - p[:-window]
    return dp


def plot_pressures(episode, path, title: str, window: int, mean: bool, row: int = 0,
                   names=("boom", "arm", "bucket")):
    """Head pressures (MPa) and Δp (MPa per sample, ``pressure_change``) against time."""
    plt = agg_pyplot()
    a = episode.arrays()
    t = a["t"][:, row]
    p = a["p_head"][:, row, :] / PA_PER_MPA
    dp = pressure_change(p, window, mean)
    spans = _dig_spans(t, a["phase"][:, row])
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 4.6), sharex=True)
    for j, name in enumerate(names):
        ax1.plot(t, p[:, j], f"C{j}-", lw=1, label=f"p{j + 2} {name}")
        ax2.plot(t, dp[:, j], f"C{j}-", lw=1, label=f"Δp{j + 2} {name}")
    _shade_dig(ax1, spans)
    _shade_dig(ax2, spans, label=False)
    ax1.set_ylabel("head pressure (MPa)")
    ax2.set_ylabel(f"Δp (MPa per {window} ticks)")
    ax2.axhline(0.0, color="0.5", lw=0.6)
    ax2.set_xlabel("time (s)")
    for ax in (ax1, ax2):  # beside the axes: inside, a legend hides a stretch of the traces
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax1.set_title(title)
    return save_figure(plt, fig, path)


def plot_rule_timeline(episode, rule_labels, path, title: str, row: int = 0,
                       fact_names=(), event_names=()):
    """Rules x time image of firing degrees (0 white, 1 dark), facts and events below a
    line; the digging phase marked along the top."""
    plt = agg_pyplot()
    a = episode.arrays()
    t = a["t"][:, row]
    degrees = [a["dig_rules"][:, row, :].astype(float)]
    labels = [f"rule {lab}" for lab in rule_labels]
    if "dig_facts" in a and a["dig_facts"].shape[-1]:
        degrees.append(a["dig_facts"][:, row, :].astype(float))
        labels += [f"fact {n}" for n in fact_names] or [f"fact {j}" for j in range(a["dig_facts"].shape[-1])]
    if "dig_events" in a and a["dig_events"].shape[-1]:
        degrees.append(a["dig_events"][:, row, :].astype(float))
        labels += [f"event {n}" for n in event_names] or [f"event {j}" for j in range(a["dig_events"].shape[-1])]
    image = np.concatenate(degrees, axis=1).T
    n_rules = len(rule_labels)
    fig, ax = plt.subplots(figsize=(10, 1.2 + 0.2 * len(labels)))
    shown = ax.imshow(image, aspect="auto", interpolation="nearest", cmap="Greys", vmin=0.0, vmax=1.0,
                      extent=(t[0], t[-1], len(labels) - 0.5, -0.5))
    ax.set_yticks(range(len(labels)))
    ax.set_yticklabels(labels, fontsize=8)
    ax.axhline(n_rules - 0.5, color="C3", lw=0.8)
    for start, end in _dig_spans(t, a["phase"][:, row]):
        ax.plot([start, end], [-0.5, -0.5], color="C2", lw=4, solid_capstyle="butt", clip_on=False)
    ax.set_xlabel("time (s); green bar on top: digging phase")
    ax.set_title(title)
    fig.colorbar(shown, ax=ax, label="degree", fraction=0.03, pad=0.01)
    return save_figure(plt, fig, path)
