"""The low layer of a mission's map: obstacles under the mapping band (a lamp's 3 cm base)
that the cameras' low band sees while the map is built.

SLAM maps the band at the robot's height, so the saved map does not hold them, and phase 2
would know such a base only from where it approaches it (the low band meets the floor 1.1
m out): going round it the robot met the side it had not seen (docs/concepts.md). Phase 1
keeps the low band's rays of every tick and casts them on the final map from SLAM's own
trajectory, the poses that map was built from, and counts as the SLAM map counts its
scans: a cell is occupied where the returns of `min_hits` ticks or more fall and they are
more than `occupied_share` of the ticks whose rays saw it (floor noise scatters, a walker
moves on, a base's edge repeats). It is saved as `map_low.yaml` beside `map.yaml`, a second
map for the costmap alone (AMCL localizes on the main map, whose scan does not see that
low), as nav2 lays a filter mask beside its map.
"""

from __future__ import annotations

import math

import numpy as np

from egm_py.geometry import GridMap

#: A cell of the low layer is occupied when the low-band returns of this many ticks fall in
#: it...
MIN_HITS = 3
#: ... and they are more than this share of the ticks that saw the cell (hit or seen free),
#: the rule of the main map (GMapping's `occ_thresh`, the SLAM config's
#: `map_occupied_threshold`): a walker's feet, which the low band sees where the main scan
#: (a moment apart) has already moved on, leave a trail of hits that the rays of other
#: ticks see free; a base is hit whenever it is in view.
OCCUPIED_SHARE = 0.25


class LowLayer:
    """The low band's rays per tick (base_link, by the scan's stamp) and the map they make
    on a SLAM map's grid. A ray vouches for free floor from `clear_from` (m; nearer, the
    cameras do not see the floor) to its return, or to the scan's `range_max` when it has
    none (+inf); a NaN bin says nothing."""

    def __init__(
        self,
        clear_from: float,
        min_hits: int = MIN_HITS,
        occupied_share: float = OCCUPIED_SHARE,
    ):
        if not min_hits >= 1:
            raise ValueError(f"low layer: min_hits = {min_hits!r}: must be >= 1")
        if not 0.0 <= occupied_share < 1.0:
            raise ValueError(f"low layer: occupied_share = {occupied_share!r}: must be in [0, 1)")
        if not (math.isfinite(clear_from) and clear_from >= 0.0):
            raise ValueError(f"low layer: clear_from = {clear_from!r}: must be finite and >= 0")
        self.clear_from = clear_from
        self.min_hits = min_hits
        self.occupied_share = occupied_share
        self._rays: dict[float, tuple[np.ndarray, np.ndarray, float]] = {}

    def add(self, stamp: float, scan) -> None:
        """Keeps `scan`'s rays (a `LaserScan` in base_link) for the tick at `stamp`."""
        r = np.asarray(scan.ranges, dtype=np.float64)
        a = scan.angle_min + scan.angle_increment * np.arange(len(r))
        hit = np.isfinite(r) & (r >= scan.range_min) & (r <= scan.range_max)
        seen = hit | (r == np.inf)
        self._rays[float(stamp)] = (a[seen], np.where(hit[seen], r[seen], np.inf), scan.range_max)

    def grid(self, trajectory: np.ndarray, like: GridMap) -> GridMap:
        """The layer on the cells of `like` (SLAM's map; 1 occupied, 0 free): every kept
        tick's rays cast from the `trajectory` row (stamp, x, y, θ, in the map's frame:
        `Slam.trajectory()`) of its stamp; ticks without a row are left out. The map's
        origin has no yaw, as SLAM's maps."""
        if like.origin[2] != 0.0:
            raise ValueError(f"low layer: map origin {like.origin!r}: a yaw is not supported")
        h, w = like.grid.shape
        res = like.resolution
        hits = np.zeros(h * w, dtype=np.int32)
        seen = np.zeros(h * w, dtype=np.int32)

        def cells(x, y):
            col = np.floor((x - like.origin[0]) / res).astype(np.int64)
            row = np.floor((y - like.origin[1]) / res).astype(np.int64)
            inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
            # One vote per tick and cell: a base seen by many beams of one scan is one
            # observation.
            return np.unique(row[inside] * w + col[inside])

        traj = np.asarray(trajectory, dtype=np.float64).reshape(-1, 4)
        for stamp, x0, y0, th in traj:
            rays = self._rays.get(float(stamp))
            if rays is None or not len(rays[0]):
                continue
            angle, r, range_max = rays
            ca, sa = np.cos(angle + th), np.sin(angle + th)
            hit = np.isfinite(r)
            hit_cells = cells(x0 + r[hit] * ca[hit], y0 + r[hit] * sa[hit])
            # Free floor along each ray, sampled every half cell, short of a return's cell.
            end = np.where(hit, r - 0.5 * res, range_max)
            t = self.clear_from + 0.5 * res * np.arange(
                max(0, math.ceil((range_max - self.clear_from) / (0.5 * res)))
            )
            along = t[None, :] < end[:, None]
            free_cells = cells(
                x0 + (ca[:, None] * t[None, :])[along], y0 + (sa[:, None] * t[None, :])[along]
            )
            hits[hit_cells] += 1
            seen[np.union1d(hit_cells, free_cells)] += 1
        occupied = (hits >= self.min_hits) & (hits > self.occupied_share * seen)
        layer = occupied.astype(np.float32).reshape(h, w)
        return GridMap(layer, res, tuple(like.origin))
