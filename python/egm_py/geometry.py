"""Planar geometry: the bound `Pose2`, `wrap_angle` and the `GridMap` map triple.

``Pose2(x, y, theta)`` is egm_core's pose: ``a * b`` composes (``b`` given in ``a``'s
frame, moved to ``a``'s parent), ``a.inverse()`` inverts, θ of a result is wrapped to
(-π, π]. It iterates as (x, y, θ), so ``tuple(p)`` and ``x, y, th = p`` work. Every API
that takes a pose accepts a ``Pose2`` or an (x, y, θ) tuple; poses come back as tuples.

``GridMap(grid, resolution, origin)`` is the one map triple: ``Slam.map()``,
``World.occupancy()``, ``read_map()`` and ``Costmap.map()`` return it; ``grid`` is (H, W)
with row 0 at the bottom, ``origin`` the (x, y, yaw) of cell (0, 0)'s outer corner.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from egm_py._egm import Pose2, wrap_angle

__all__ = ["GridMap", "Pose2", "compose_array", "points_in_polygon", "wrap_angle"]


class GridMap(NamedTuple):
    """A raster map: `grid` (H, W), row 0 at the bottom; `resolution` (m per cell);
    `origin` (x, y, yaw) of cell (0, 0)'s outer corner."""

    grid: npt.NDArray[np.generic]
    resolution: float
    origin: tuple[float, float, float]


def compose_array(a: Pose2 | tuple[float, float, float], poses: npt.ArrayLike) -> np.ndarray:
    """``a * p`` for every row (x, y, θ, ...) of `poses` (extra columns kept), θ wrapped to
    [-π, π) as numpy's modulo does."""
    a = tuple(a)
    out = np.array(poses, dtype=np.float64, copy=True)
    c, s = math.cos(a[2]), math.sin(a[2])
    x, y = out[:, 0].copy(), out[:, 1].copy()
    out[:, 0] = a[0] + c * x - s * y
    out[:, 1] = a[1] + s * x + c * y
    out[:, 2] = (out[:, 2] + a[2] + math.pi) % (2 * math.pi) - math.pi
    return out


def points_in_polygon(points: npt.ArrayLike, outline: npt.ArrayLike) -> np.ndarray:
    """Which of `points` (n, 2) lie inside the closed polygon `outline` (k, 2; the last
    vertex joins the first): the even-odd crossing test along +x (Haines, "Point in Polygon
    Strategies", Graphics Gems IV, 1994), with the same half-open convention for vertices
    on the test line as matplotlib's ``Path.contains_points``."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    v = np.asarray(outline, dtype=np.float64).reshape(-1, 2)
    inside = np.zeros(len(pts), dtype=bool)
    if len(v) < 3:
        return inside
    tx, ty = pts[:, 0], pts[:, 1]
    for (x0, y0), (x1, y1) in zip(v, np.roll(v, -1, axis=0), strict=True):
        above0, above1 = y0 >= ty, y1 >= ty
        crosses = above0 != above1
        # The edge crosses the horizontal line through the point right of it.
        right = ((y1 - ty) * (x0 - x1) >= (x1 - tx) * (y0 - y1)) == above1
        inside ^= crosses & right
    return inside
