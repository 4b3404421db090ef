"""The simulated world (egm-sim) from Python, and its top view.

`World.from_file(path, setup="AS", seed=0)` loads a scenario; `step(v, w, dt)` drives;
`read_sensors()` returns the readings produced meanwhile (dicts: a LiDAR's `scan` is a
`LaserScan`, a camera's `points` an (n, 3) array in the camera frame with x forward, y left,
z up); `true_pose`, `odom_pose`, `contacts` (`Contact` records), `time` tell the rest;
`occupancy()` is a `GridMap`.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from egm_py._egm import SENSOR_SETUPS, World

__all__ = ["SENSOR_SETUPS", "Contact", "World", "render_top_view", "scenario_path"]


class Contact(NamedTuple):
    """A contact the robot started: at `time` (s), with `part` of `object` of type `kind`."""

    time: float
    object: str
    kind: str
    part: str


#: The shipped scenarios: package data (the repository's `scenarios/` links here), so an
#: installed wheel finds its worlds.
SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"


def scenario_path(name_or_path: str) -> Path:
    """A scenario by name (simple, moderate, complex) or by path."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    return SCENARIO_DIR / f"{name_or_path}.toml"


def render_top_view(world: World, out: str | Path, dpi: int = 110) -> Path:
    """Draws the world from above: parts coloured by the top of their height band, walls dark,
    objects that appear later hatched, walkers with their current place, home and P0..P9."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle, FancyArrow, Polygon

    sx, sy = world.size
    fig, ax = plt.subplots(figsize=(sx * 0.75 + 2.0, sy * 0.75 + 0.8), dpi=dpi)
    parts = world.parts()
    zmax = max((p["z_max"] for p in parts if p["type"] != "wall"), default=2.0)
    cmap = plt.get_cmap("viridis")
    norm = matplotlib.colors.Normalize(vmin=0.0, vmax=max(zmax, 1.2))
    walls, others, colors = [], [], []
    for p in parts:
        poly = Polygon(np.asarray(p["outline"]), closed=True)
        if p["type"] == "wall":
            walls.append(poly)
            continue
        others.append(poly)
        colors.append(p["z_max"])
        if p["appear_at"] is not None:
            ax.add_patch(
                Polygon(np.asarray(p["outline"]), closed=True, fill=False, hatch="///", ec="red")
            )
    ax.add_collection(PatchCollection(walls, facecolor="0.25", edgecolor="0.25"))
    pc = PatchCollection(others, cmap=cmap, norm=norm, edgecolor="k", linewidth=0.4, alpha=0.9)
    pc.set_array(np.asarray(colors))
    ax.add_collection(pc)
    fig.colorbar(pc, ax=ax, fraction=0.03, pad=0.01, label="top of part (m)")
    for p in parts:
        if p["appear_at"] is not None and p["part"] in ("body", "top", "torso"):
            c = np.asarray(p["outline"]).mean(axis=0)
            ax.annotate(f"t={p['appear_at']:.0f}s", c, color="red", fontsize=7, ha="center")
        if p["moving"] and p["part"] == "torso":
            c = np.asarray(p["outline"]).mean(axis=0)
            ax.annotate("walking", c + [0.0, 0.35], color="purple", fontsize=7, ha="center")
    for _name, path, looped, _speed in world.walkers:
        pts = np.asarray(path + path[:1] if looped else path)
        ax.plot(pts[:, 0], pts[:, 1], ":", color="purple", lw=1.0)
    r, _ = world.robot_size
    hx, hy, ht = world.home
    ax.add_patch(Circle((hx, hy), r, fc="none", ec="blue", lw=1.5))
    ax.add_patch(FancyArrow(hx, hy, r * np.cos(ht), r * np.sin(ht), width=0.03, color="blue"))
    ax.annotate("home", (hx, hy - r - 0.25), color="blue", fontsize=8, ha="center")
    wps = np.asarray(world.waypoints)
    ax.plot(np.r_[hx, wps[:, 0]], np.r_[hy, wps[:, 1]], "--", color="crimson", lw=0.8, alpha=0.6)
    for i, (x, y) in enumerate(wps):
        ax.add_patch(Circle((x, y), 0.12, color="crimson"))
        ax.annotate(f"P{i}", (x + 0.15, y + 0.12), color="crimson", fontsize=9, weight="bold")
    ax.set_xlim(-0.3, sx + 0.3)
    ax.set_ylim(-0.3, sy + 0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{world.name}: {len(parts)} parts")
    ax.grid(True, lw=0.3, alpha=0.5)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out
