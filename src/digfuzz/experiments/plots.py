"""Figures of an episode (matplotlib, Agg backend: files only, no display).

- ``plot_dig``: the paper's Fig. 4 style - curve 1 the planned path, curve 2 the actual
  tip path, in the dig plane; the rock's true outline and the ground line for reference.
- ``plot_transport``: swing angle and swing speed against the sonar distance estimate,
  with dd and d0 marked, and the true clearance over time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..runtime import cycle


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, path) -> Path:
    """Lay out, write and close a figure (closing frees it: campaigns draw hundreds)."""
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_dig(episode, ctx, path, title: str | None = None, row: int = 0) -> Path:
    plt = _pyplot()
    a = episode.arrays()
    phase = a["phase"][:, row]
    tip = a["tip_rz"][:, row]
    dig = phase == cycle.DIG
    fig, ax = plt.subplots(figsize=(7, 4))
    plan = np.asarray(ctx.planned)
    ax.plot(plan[:, 0], plan[:, 1], "k--", lw=1.5, label="1: planned path")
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
    return _save(plt, fig, path)


def plot_transport(episode, ctx, path, title: str | None = None, row: int = 0) -> Path:
    plt = _pyplot()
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
    return _save(plt, fig, path)
