"""Pictures: a pybullet camera image (TinyRenderer, headless) and matplotlib run plots (Agg)."""

from __future__ import annotations

import math

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # headless; must precede pyplot
    import matplotlib.pyplot as plt

    return plt


def camera_png(env, path: str, width: int = 640, height: int = 480) -> None:
    import pybullet

    c = env.client
    reach = sum(env.machine.lengths)
    view = c.computeViewMatrixFromYawPitchRoll(cameraTargetPosition=[0.45 * reach, 0.25 * reach, 0.1 * reach],
                                               distance=1.6 * reach, yaw=30.0, pitch=-22.0, roll=0.0,
                                               upAxisIndex=2)
    proj = c.computeProjectionMatrixFOV(fov=50.0, aspect=width / height, nearVal=0.05, farVal=20.0 * reach)
    img = c.getCameraImage(width, height, view, proj, renderer=pybullet.ER_TINY_RENDERER)
    rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
    _pyplot().imsave(path, rgba[:, :, :3])


def _rock_outline(ax, rock) -> None:
    spec = rock["spec"]
    x, _, z = spec.position
    w = spec.size[0]
    h = spec.size[0] if spec.shape == "sphere" else spec.size[2]
    ax.add_patch(_pyplot().Rectangle((x - w / 2, z - h / 2), w, h, fill=False, ls="--", color="0.4",
                                     label="rock (start)"))


def plot_dig(trace: dict, scenario, path: str) -> None:
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    ax1.plot(trace["plan_rz"][:, 0], trace["plan_rz"][:, 1], "--", color="C0", label="1: planned")
    ax1.plot(trace["tip_rz"][:, 0], trace["tip_rz"][:, 1], color="C3", label="2: actual tip")
    ax1.axhline(0.0, color="0.6", lw=0.8)
    for spec in scenario.env_config.rocks:
        _rock_outline(ax1, {"spec": spec})
    rock = trace["rock_pos"]
    if np.isfinite(rock).all():
        ax1.plot(rock[:, 0], rock[:, 2], ":", color="0.3", label="rock centre")
    ax1.set(xlabel="r (m)", ylabel="z (m)", title=f"{scenario.name}: bucket tip path", aspect="equal")
    ax1.legend(fontsize=8)
    relief = 24.5 if scenario.env_config.machine == "lab" else 35.0
    for i, name in enumerate(("p2 boom", "p3 arm", "p4 bucket")):
        ax2.plot(trace["t"], trace["p_head"][:, i] / 1e6, color=f"C{i}", label=f"{name} head")
        ax2.plot(trace["t"], trace["p_rod"][:, i] / 1e6, color=f"C{i}", lw=0.7, ls=":")
    ax2.axhline(relief, color="k", ls="--", lw=0.8, label="relief")
    ax2.set(xlabel="t (s)", ylabel="pressure (MPa)", title="cylinder pressures (dotted: rod side)")
    ax2.legend(fontsize=8)
    _finish(plt, fig, scenario, path)


def plot_transport(trace: dict, scenario, path: str) -> None:
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    t = trace["t"]
    ax1.plot(t, trace["theta"][:, 0], label="θ1 swing (rad)")
    ax1.plot(t, trace["tip_rz"][:, 1], label="tip z (m)")
    hit = trace["contacts"] > 0
    if hit.any():
        ax1.plot(t[hit], trace["theta"][hit, 0], "rx", ms=3, label="contact")
    ax1.set(xlabel="t (s)", title=f"{scenario.name}: scripted swing (no avoidance)")
    ax1.legend(fontsize=8)
    valid = trace["sonar_valid"].astype(bool)
    ax2.plot(t[valid], trace["sonar_range"][valid], ".", ms=2, label="sonar (valid)")
    ax2.plot(t[~valid], trace["sonar_range"][~valid], "x", ms=2, color="0.6", label="no echo")
    clr = np.where(np.isfinite(trace["clearance"]), trace["clearance"], np.nan)
    ax2.plot(t, clr, color="C3", label="true clearance")
    ax2.set(xlabel="t (s)", ylabel="m", title="ultrasonic range", ylim=(0, 4.2))
    ax2.legend(fontsize=8)
    _finish(plt, fig, scenario, path)


def _finish(plt, fig, scenario, path: str) -> None:
    """Title, lay out, write and close (closing frees the figure: run-all draws many)."""
    fig.suptitle(scenario.description, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_trace(trace: dict, scenario, path: str) -> None:
    (plot_dig if scenario.kind == "dig" else plot_transport)(trace, scenario, path)


def summary(trace: dict, scenario) -> str:
    info = trace["final_info"]
    relief = 24.5e6 if scenario.env_config.machine == "lab" else 35e6
    peak = trace["p_head"].max(axis=0) / relief * 100
    parts = [f"{scenario.name:4s} {scenario.label:13s} peak p2/p3/p4 {peak[0]:3.0f}/{peak[1]:3.0f}/{peak[2]:3.0f} % relief",
             f"fill {trace['fill'].max():.2f}"]
    for rock in info["rocks"]:
        parts.append(f"rock freed={rock['freed']} in_bucket={rock['in_bucket']} moved {rock['displacement']:.2f} m")
    if scenario.kind == "transport":
        clr = info["min_clearance"]
        parts.append(f"min clearance {clr:.2f} m" if math.isfinite(clr) else "no obstacle")
        parts.append(f"contact steps {info['contact_count']}")
    return ", ".join(parts)
