"""Figures of single runs: the demo's trajectories, a mission's map and trajectories, and
`egm view --static`'s figures of a recording. Each takes plain arrays (poses as rows
x, y[, θ]) and the file to write."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from egm_py.plots import style


def demo_trajectories(path: str | Path, truth, odom, aligned: dict) -> Path:
    """`egm demo`: ground truth and odometry ((n, ≥2) x, y) and each preset's aligned
    trajectory (`aligned`: preset -> (n, 2))."""
    plt = style.pyplot()
    fig, ax = plt.subplots(figsize=(8, 5.5))
    ax.plot(truth[:, 0], truth[:, 1], "k-", lw=2, label="ground truth")
    ax.plot(odom[:, 0], odom[:, 1], ":", color="grey", label="odometry")
    for (preset, xy), style_ in zip(aligned.items(), ("C0-", "C1--", "C2-."), strict=False):
        ax.plot(xy[:, 0], xy[:, 1], style_, lw=1, label=f"{preset} (seed 1, aligned)")
    ax.set(title="Synthetic room: trajectories", xlabel="x (m)", ylabel="y (m)", aspect="equal")
    ax.legend(loc="upper right")
    return style.save(fig, path, dpi=style.DPI, bbox_inches="tight")


def mission_map(path: str | Path, grid, resolution: float, origin, waypoints, home) -> Path:
    """`egm mission`'s map.png: the saved SLAM map with home and P0…P9."""
    plt = style.pyplot()
    fig, ax = plt.subplots(figsize=(9, 6.5), dpi=style.DPI)
    style.draw_map(ax, grid, resolution, origin)
    style.draw_waypoints(ax, waypoints, home)
    ax.set_title("SLAM map (saved) with home and P0…P9")
    fig.tight_layout()
    return style.save(fig, path)


def mission_trajectory(
    path: str | Path,
    grid,
    resolution: float,
    origin,
    mapping_truth,
    nav_truth,
    nav_estimate,
    references,
    waypoints,
    home,
) -> Path:
    """`egm mission`'s trajectory.png: on the saved map, the mapping tour (truth), the
    navigation's truth and AMCL estimate (rows x, y) and the shortest collision-free path
    of each segment (`references`: (m, 2) arrays)."""
    plt = style.pyplot()
    fig, ax = plt.subplots(figsize=(9, 6.5), dpi=style.DPI)
    style.draw_map(ax, grid, resolution, origin)
    if mapping_truth is not None:
        tr = mapping_truth
        ax.plot(
            tr[:, 0], tr[:, 1], "-", color=style.MAPPING_TOUR, lw=1.0, label="mapping tour (truth)"
        )
    if nav_truth is not None:
        tr, es = nav_truth, nav_estimate
        ax.plot(tr[:, 0], tr[:, 1], "-", color=style.TRUTH, lw=2.0, label="navigation: truth")
        ax.plot(es[:, 0], es[:, 1], "--", color=style.ESTIMATE, lw=1.2, label="navigation: AMCL")
        for k, ref in enumerate(references):
            label = "shortest collision-free path" if k == 0 else None
            ax.plot(ref[:, 0], ref[:, 1], ":", color=style.REFERENCE, lw=1.2, label=label)
    style.draw_waypoints(ax, waypoints, home)
    # Below the map: inside, it covered the waypoints in the top right corner (P4).
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=4, fontsize=8)
    ax.set_title("Navigation: ground truth, AMCL estimate and the shortest collision-free path")
    fig.tight_layout()
    return style.save(fig, path)


# ----- egm view --static -----
def _recorded_map(ax, snapshot) -> None:
    """A recording's map snapshot (or just metre axes when the phase has none)."""
    if snapshot is not None:
        style.draw_map(ax, snapshot.grid, snapshot.resolution, snapshot.origin)
    style.axes_in_metres(ax)


def phase_map(path: str | Path, name: str, snapshot, truth, estimate, title: str) -> Path:
    """A phase's final map (a `recording.MapSnapshot` or None) with its true and estimated
    trajectory (rows x, y, ...)."""
    plt = style.pyplot()
    fig, ax = plt.subplots(figsize=(9, 6.5), dpi=style.DPI)
    _recorded_map(ax, snapshot)
    ax.plot(truth[:, 0], truth[:, 1], "-", color=style.TRUTH, lw=1.8, label="ground truth")
    ax.plot(estimate[:, 0], estimate[:, 1], "--", color=style.ESTIMATE, lw=1.2, label="estimate")
    if len(truth):
        ax.plot(*truth[0, :2], "s", color=style.HOME, ms=7, label="start")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"{name}: final map, true and estimated trajectory\n{title}", fontsize=10)
    fig.tight_layout()
    return style.save(fig, path)


def errors_over_time(path: str | Path, series: dict, title: str) -> Path:
    """Position (m) and heading (deg) error over time, one line per phase (`series`: name ->
    (t, position error, heading error))."""
    plt = style.pyplot()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), dpi=style.DPI, sharex=True)
    for name, (t, e, h) in series.items():
        mean = f"{e.mean():.3f}" if len(e) else "–"
        a1.plot(t, e, lw=1.0, label=f"{name} (mean {mean} m)")
        a2.plot(t, h, lw=1.0, label=name)
    a1.set_ylabel("position error (m)")
    a2.set_ylabel("heading error (deg)")
    a2.set_xlabel("simulated time (s)")
    a1.legend(fontsize=8)
    a2.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a2.grid(alpha=0.3)
    a1.set_title(f"Estimate vs ground truth over time\n{title}", fontsize=10)
    fig.tight_layout()
    return style.save(fig, path)


def particle_snapshots(path: str | Path, panels: list[dict], title: str) -> Path:
    """One panel per phase: its last particle snapshot on its map. Each panel: `name`, `t`
    (s, phase clock), `particles` (n, 4: x, y, θ, weight), `snapshot` (map or None),
    `truth` and `estimate` ((x, y) at `t`, or None)."""
    plt = style.pyplot()
    fig, axes = plt.subplots(
        1, len(panels), figsize=(6 * len(panels), 5.5), dpi=style.DPI, squeeze=False
    )
    for ax, panel in zip(axes[0], panels, strict=True):
        _particles(ax, **panel)
    fig.suptitle(f"Last particle snapshot per phase\n{title}", fontsize=10)
    fig.tight_layout()
    return style.save(fig, path)


def _particles(ax, name: str, t: float, particles, snapshot, truth, estimate) -> None:
    _recorded_map(ax, snapshot)
    p = particles
    w = np.clip(np.nan_to_num(p[:, 3]), 0.0, None)
    size = 6 + 40 * (w / w.max() if w.max() > 0 else np.ones_like(w))  # marker area ∝ weight
    ax.scatter(
        p[:, 0], p[:, 1], s=size, c=style.PARTICLES, alpha=0.5, label=f"particles ({len(p)})"
    )
    ax.quiver(
        p[:, 0],
        p[:, 1],
        np.cos(p[:, 2]),
        np.sin(p[:, 2]),
        color=style.PARTICLES,
        alpha=0.4,
        width=0.003,
    )
    pts = [p[:, :2]]
    if truth is not None:
        ax.plot(*truth[:2], "o", color=style.TRUTH, ms=9, label="ground truth")
        ax.plot(*estimate[:2], "x", color=style.ESTIMATE, ms=10, mew=2, label="estimate")
        pts.append(np.array([truth[:2], estimate[:2]]))
    allp = np.vstack(pts)
    c = allp.mean(axis=0)
    half = max(1.0, float(np.abs(allp - c).max()) + 0.5)
    ax.set_xlim(c[0] - half, c[0] + half)
    ax.set_ylim(c[1] - half, c[1] + half)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"{name} at t = {t:.1f} s (phase clock)")
