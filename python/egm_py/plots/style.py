"""The figures' common ground: the headless backend, the colours every figure uses for the
same things, the map raster, and `save`, which writes a figure atomically.

matplotlib is imported on first use (`pyplot()`), so importing egm_py stays fast and a
display is never needed (the Agg backend renders to files only)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from egm_py import atomic

#: Colours of what recurs across figures.
TRUTH = "green"  # the true trajectory
ESTIMATE = "darkorange"  # the estimated trajectory (SLAM, AMCL)
MAPPING_TOUR = "0.55"  # the mapping phase's true path, behind the navigation
REFERENCE = "black"  # the shortest collision-free path
WAYPOINT = "crimson"  # P0…P9
HOME = "blue"  # the robot's start
PARTICLES = "royalblue"  # a particle filter's samples
WALKER = "purple"  # a walking person and its route
LATE = "red"  # objects that appear during the run
#: The sensor setups and SLAM back ends, one colour each in every figure.
SETUP_COLORS = {"AS": "tab:green", "FB_CL": "tab:blue", "LRFB_C": "tab:purple", "FB_L": "tab:red"}
MAPPER_COLORS = {"egm": "tab:green", "gm": "tab:orange", "graph": "tab:blue"}
#: Map raster: unknown cells in this grey, free white, occupied black.
UNKNOWN_GREY = 0.75
DPI = 110


def pyplot():
    """matplotlib.pyplot on the headless Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: str | Path, **savefig_kw) -> Path:
    """Writes `fig` to `path` (the format from its suffix) whole or not at all, as every
    egm output file is written (`atomic.replacing`: a temporary file beside it, synced and
    renamed over it); closes the figure. Keyword arguments go to `Figure.savefig` (dpi,
    bbox_inches)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic.replacing(path) as tmp:
            fig.savefig(tmp, format=path.suffix.lstrip(".") or None, **savefig_kw)
    finally:
        pyplot().close(fig)
    return path


def map_image(grid: np.ndarray) -> np.ndarray:
    """An occupancy grid (probability 0..1, negative = unknown) as grey levels for imshow
    with cmap "gray", vmin 0, vmax 1."""
    grid = np.asarray(grid)
    return np.where(grid < 0, UNKNOWN_GREY, 1.0 - np.clip(grid, 0, 1))


def map_extent(shape, resolution: float, origin) -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) of a map of `shape` (H, W) whose cell (0, 0) has its
    outer corner at `origin` (the yaw is not drawn: the maps egm writes have none)."""
    h, w = shape
    return (origin[0], origin[0] + w * resolution, origin[1], origin[1] + h * resolution)


def draw_map(ax, grid, resolution: float, origin) -> None:
    """A map as a grey raster in world metres, equal axes."""
    ext = map_extent(np.shape(grid), resolution, origin)
    ax.imshow(map_image(grid), origin="lower", extent=ext, cmap="gray", vmin=0, vmax=1)
    axes_in_metres(ax)


def axes_in_metres(ax) -> None:
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")


def draw_waypoints(ax, waypoints, home) -> None:
    """Home as a square and P0…P9 as labelled dots."""
    ax.plot(home[0], home[1], "s", color=HOME, ms=8)
    ax.annotate("home", (home[0] + 0.15, home[1] - 0.35), color=HOME, fontsize=9)
    for i, (x, y) in enumerate(waypoints):
        ax.plot(x, y, "o", color=WAYPOINT, ms=7)
        ax.annotate(f"P{i}", (x + 0.15, y + 0.12), color=WAYPOINT, fontsize=10, weight="bold")
