"""The reference path of each leg: the shortest collision-free path on the true world, the
denominator of the paper's path-length figures."""

from __future__ import annotations

import math

import numpy as np

from egm_py.nav import Costmap, plan
from egm_py.sim import World


def _line_free(costs: np.ndarray, origin, res: float, a, b, step: float | None = None) -> bool:
    """True when every cell along the segment a-b is below the inscribed cost (253),
    sampled every `step` m (default half a cell)."""
    step = res / 2 if step is None else step
    n = max(2, int(math.hypot(b[0] - a[0], b[1] - a[1]) / step) + 1)
    xs = np.linspace(a[0], b[0], n)
    ys = np.linspace(a[1], b[1], n)
    cols = np.floor((xs - origin[0]) / res).astype(int)
    rows = np.floor((ys - origin[1]) / res).astype(int)
    h, w = costs.shape
    if cols.min() < 0 or rows.min() < 0 or cols.max() >= w or rows.max() >= h:
        return False
    return bool((costs[rows, cols] < 253).all())


# The reference path keeps the robot's disc this far (m) from every true footprint, on a
# configuration-space raster with cells this small (m).
REFERENCE_CLEARANCE = 0.01
REFERENCE_RESOLUTION = 0.02


def shortest_paths(
    world: World,
    goals,
    clearance: float = REFERENCE_CLEARANCE,
    resolution: float = REFERENCE_RESOLUTION,
) -> list[np.ndarray | None]:
    """Per leg (home -> P0 -> ...), the shortest path (N, 2) along which the robot's disc
    stays `clearance` away from every true footprint present at the start (people, and
    objects that appear later, left out), or None when there is none.

    A* runs on a configuration-space raster whose free cells lie wholly beyond robot radius
    + `clearance` of every footprint, so its 8-connected path is collision-free by
    construction; it is then string-pulled (greedy line-of-sight shortcuts, each checked
    on the same raster every 1/8 cell), since a grid path is up to 8% longer."""
    r = world.robot_size[0]
    # `occupancy` blocks cells whose centre lies within inflation + res/2 of a footprint;
    # growing by half the cell's diagonal less half its edge covers the whole cell.
    grow = r + clearance + resolution * (math.sqrt(2.0) - 1.0) / 2.0
    grid, res, origin = world.occupancy(resolution=resolution, inflation=grow)
    tiny = res / 4  # the blocked cells themselves, nothing around them
    cm = Costmap(grid, res, origin, {"robot_radius": tiny, "inflation_radius": tiny})
    costs = cm.costs()
    out: list[np.ndarray | None] = []
    start = world.home
    for g in goals:
        goal = (g[0], g[1], 0.0)
        try:
            path = plan(cm, start, goal, "astar")[:, :2]
        except ValueError:
            out.append(None)
            start = goal
            continue
        keep, i = [path[0]], 0
        while i < len(path) - 1:
            j = len(path) - 1
            while j > i + 1 and not _line_free(costs, origin, res, path[i], path[j], res / 8):
                j -= 1
            keep.append(path[j])
            i = j
        out.append(np.asarray(keep))
        start = goal
    return out


def densify(path: np.ndarray, step: float = 0.01) -> np.ndarray:
    """The polyline's (N, 2) points every `step` m or less along each piece, ends kept."""
    pieces = [
        np.linspace(a, b, 2 + int(math.dist(a, b) / step), endpoint=False)
        for a, b in zip(path[:-1, :2], path[1:, :2], strict=True)
    ]
    return np.concatenate([*pieces, path[-1:, :2]]) if pieces else path[:, :2]


def narrowest(world: World, path: np.ndarray | None) -> float:
    """The least clearance (m) beyond the robot's disc along a path on the true world
    (sampled every 1 cm); NaN for None. The reference keeps at least its `clearance`;
    where it keeps less than the navigation's margins, that way is closed to the robot."""
    if path is None:
        return math.nan
    return float(world.clearance(densify(path)).min()) - world.robot_size[0]


def grid_clearance(grid_map, points: np.ndarray, threshold: float = 0.5) -> np.ndarray:
    """Distance (m) from each point (N, 2) to the nearest occupied cell of a map
    (`GridMap`; cells >= `threshold`, each a res x res square; 0 inside one, inf when
    none): what a planner on that map sees. On a 5 cm map an obstacle's edge anywhere in
    a cell fills it, so a gap narrows by up to a cell before any SLAM error."""
    grid, res, origin = np.asarray(grid_map.grid), grid_map.resolution, grid_map.origin
    if len(origin) > 2 and origin[2] != 0.0:
        raise ValueError(f"grid_clearance: map origin yaw {origin[2]!r}: only 0 is supported")
    rows, cols = np.nonzero(grid >= threshold)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    out = np.full(len(pts), np.inf)
    if len(rows) == 0:
        return out
    centres = np.stack([origin[0] + (cols + 0.5) * res, origin[1] + (rows + 0.5) * res], 1)
    chunk = max(1, 2_000_000 // len(centres))  # (chunk, cells, 2) floats at a time
    for i in range(0, len(pts), chunk):
        gap = np.maximum(np.abs(pts[i : i + chunk, None, :] - centres[None]) - res / 2, 0.0)
        out[i : i + chunk] = np.hypot(gap[..., 0], gap[..., 1]).min(axis=1)
    return out


def path_length(path: np.ndarray | None) -> float:
    """Length (m) of a polyline (N, 2); NaN for None."""
    if path is None:
        return math.nan
    return float(np.hypot(*np.diff(path[:, :2], axis=0).T).sum())
