"""The low layer of a mission's map: obstacles under the mapping band (a lamp's 3 cm base)
that the cameras' low band sees while the map is built.

SLAM maps the band at the robot's height, so the saved map does not hold them, and phase 2
would know such a base only from where it approaches it (the low band meets the floor 1.1
m out): going round it the robot met the side it had not seen (docs/concepts.md). Phase 1
keeps the low band's returns of every SLAM update and lays them on the final map by SLAM's
own trajectory, the poses that map was built from. A cell is occupied where the returns of
`min_hits` or more updates fall: floor noise scatters, a base's edge repeats. It is saved as
`map_low.yaml` beside `map.yaml`, a second map for the costmap alone (AMCL localizes on the
main map, whose scan does not see that low), as nav2 lays a filter mask beside its map.
"""

from __future__ import annotations

import numpy as np

from egm_py.geometry import GridMap

#: A cell of the low layer is occupied when the low-band returns of this many SLAM updates
#: fall in it.
MIN_HITS = 3


class LowLayer:
    """The low band's returns per tick (base_link points, by the scan's stamp) and
    the map they make on a SLAM map's grid."""

    def __init__(self, min_hits: int = MIN_HITS):
        if min_hits < 1:
            raise ValueError(f"low layer: min_hits = {min_hits!r}: must be >= 1")
        self.min_hits = min_hits
        self._points: dict[float, np.ndarray] = {}

    def add(self, stamp: float, scan) -> None:
        """Keeps `scan`'s returns (a `LaserScan` in base_link) for the update at `stamp`."""
        r = np.asarray(scan.ranges, dtype=np.float64)
        a = scan.angle_min + scan.angle_increment * np.arange(len(r))
        hit = np.isfinite(r) & (r >= scan.range_min) & (r <= scan.range_max)
        self._points[float(stamp)] = np.column_stack(
            [r[hit] * np.cos(a[hit]), r[hit] * np.sin(a[hit])]
        )

    def grid(self, trajectory: np.ndarray, like: GridMap) -> GridMap:
        """The layer on the cells of `like` (SLAM's map; 1 occupied, 0 free): every kept
        update's returns placed by the `trajectory` row (stamp, x, y, θ, in the map's
        frame: `Slam.trajectory()`) of its stamp; updates without a row are left out. The
        map's origin has no yaw, as SLAM's maps."""
        if like.origin[2] != 0.0:
            raise ValueError(f"low layer: map origin {like.origin!r}: a yaw is not supported")
        h, w = like.grid.shape
        hits = np.zeros(h * w, dtype=np.int32)
        poses = np.asarray(trajectory, dtype=np.float64).reshape(-1, 4)[:, 1:4]
        for stamp, pose in zip(np.asarray(trajectory).reshape(-1, 4)[:, 0], poses, strict=True):
            pts = self._points.get(float(stamp))
            if pts is None or not len(pts):
                continue
            c, s = np.cos(pose[2]), np.sin(pose[2])
            x = pose[0] + c * pts[:, 0] - s * pts[:, 1]
            y = pose[1] + s * pts[:, 0] + c * pts[:, 1]
            col = np.floor((x - like.origin[0]) / like.resolution).astype(np.int64)
            row = np.floor((y - like.origin[1]) / like.resolution).astype(np.int64)
            inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
            # One vote per update and cell: a base seen by many beams of one scan is one
            # observation.
            hits[np.unique(row[inside] * w + col[inside])] += 1
        layer = (hits >= self.min_hits).astype(np.float32).reshape(h, w)
        return GridMap(layer, like.resolution, tuple(like.origin))
