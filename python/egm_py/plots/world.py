"""The simulated world drawn from above: `egm world`'s top view, and the true world as the
background of the experiment figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from egm_py.plots import style


def top_view(world, path: str | Path, dpi: int = style.DPI) -> Path:
    """Draws `world` (an `egm_py.sim.World`) from above: parts coloured by the top of their
    height band, walls dark, objects that appear later hatched, walkers with their current
    place, home and P0..P9."""
    plt = style.pyplot()
    from matplotlib.collections import PatchCollection
    from matplotlib.colors import Normalize
    from matplotlib.patches import Circle, FancyArrow, Polygon

    sx, sy = world.size
    fig, ax = plt.subplots(figsize=(sx * 0.75 + 2.0, sy * 0.75 + 0.8), dpi=dpi)
    parts = world.parts()
    zmax = max((p["z_max"] for p in parts if p["type"] != "wall"), default=2.0)
    cmap = plt.get_cmap("viridis")
    norm = Normalize(vmin=0.0, vmax=max(zmax, 1.2))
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
                Polygon(
                    np.asarray(p["outline"]), closed=True, fill=False, hatch="///", ec=style.LATE
                )
            )
    ax.add_collection(PatchCollection(walls, facecolor="0.25", edgecolor="0.25"))
    pc = PatchCollection(others, cmap=cmap, norm=norm, edgecolor="k", linewidth=0.4, alpha=0.9)
    pc.set_array(np.asarray(colors))
    ax.add_collection(pc)
    fig.colorbar(pc, ax=ax, fraction=0.03, pad=0.01, label="top of part (m)")
    for p in parts:
        if p["appear_at"] is not None and p["part"] in ("body", "top", "torso"):
            c = np.asarray(p["outline"]).mean(axis=0)
            ax.annotate(f"t={p['appear_at']:.0f}s", c, color=style.LATE, fontsize=7, ha="center")
        if p["moving"] and p["part"] == "torso":
            c = np.asarray(p["outline"]).mean(axis=0)
            ax.annotate("walking", c + [0.0, 0.35], color=style.WALKER, fontsize=7, ha="center")
    for _name, route, looped, _speed in world.walkers:
        pts = np.asarray(route + route[:1] if looped else route)
        ax.plot(pts[:, 0], pts[:, 1], ":", color=style.WALKER, lw=1.0)
    r, _ = world.robot_size
    hx, hy, ht = world.home
    ax.add_patch(Circle((hx, hy), r, fc="none", ec=style.HOME, lw=1.5))
    ax.add_patch(FancyArrow(hx, hy, r * np.cos(ht), r * np.sin(ht), width=0.03, color=style.HOME))
    ax.annotate("home", (hx, hy - r - 0.25), color=style.HOME, fontsize=8, ha="center")
    wps = np.asarray(world.waypoints)
    ax.plot(
        np.r_[hx, wps[:, 0]], np.r_[hy, wps[:, 1]], "--", color=style.WAYPOINT, lw=0.8, alpha=0.6
    )
    for i, (x, y) in enumerate(wps):
        ax.add_patch(Circle((x, y), 0.12, color=style.WAYPOINT))
        ax.annotate(f"P{i}", (x + 0.15, y + 0.12), color=style.WAYPOINT, fontsize=9, weight="bold")
    ax.set_xlim(-0.3, sx + 0.3)
    ax.set_ylim(-0.3, sy + 0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{world.name}: {len(parts)} parts")
    ax.grid(True, lw=0.3, alpha=0.5)
    fig.tight_layout()
    return style.save(fig, path)


def world_background(ax, world) -> None:
    """The true world (what the robot collides with) in grey, with home and waypoints."""
    grid, res, origin = world.occupancy(resolution=0.05)
    ext = style.map_extent(grid.shape, res, origin)
    ax.imshow(1.0 - 0.6 * grid, origin="lower", extent=ext, cmap="gray", vmin=0, vmax=1)
    ax.plot(*world.home[:2], "ks", ms=7)
    for i, (x, y) in enumerate(world.waypoints):
        ax.plot(x, y, "o", color=style.WAYPOINT, ms=5)
        ax.annotate(f"P{i}", (x + 0.12, y + 0.12), color=style.WAYPOINT, fontsize=8)
    style.axes_in_metres(ax)
