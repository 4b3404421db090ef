"""The mission's sensor fusion: every LiDAR scan and camera cloud of the world into the
merged 360° scan and the cameras' own scans (main band, low band, full-view fan)."""

from __future__ import annotations

import math

import numpy as np

from egm_py import LaserScan
from egm_py.fusion import ScanMerger


class Fusion:
    """Every LiDAR scan and camera cloud of the world -> one 360° scan in base_link (the
    costmap's source 0, SLAM, AMCL, DWA), plus two camera-only scans for the costmap's own
    sources: the main band (source 2) and the low band below the LiDARs' and the main
    band's reach (source 1)."""

    RANGE_MAX = 25.0
    #: Bearings (rad) off a camera's axis where its image spans every height, from the
    #: floor to its top row: that row (2.3° up; pitch 20°, 58° × 45° view) reaches 27.2° off
    #: the axis, the lower rows farther. Beyond it a bin holds only the floor nearby and
    #: reads "nothing in the band" (+inf) without having looked at the band. 24° leaves a
    #: bin and the 0.2 m between the camera and base_link.
    FULL_VIEW_HALF_ANGLE = math.radians(24.0)

    def __init__(self, band: tuple[float, float], camera_range: float, low_band, low_range):
        cfg = {"range_min": 0.05, "range_max": self.RANGE_MAX}
        # A camera's "nothing within 4.5 m" where a LiDAR beam dropped out reads NaN in the
        # merged scan (the merger's default), not +inf: SLAM must not clear through walls.
        self.merger = ScanMerger(cfg)
        self.low = ScanMerger({"range_min": 0.05, "range_max": low_range})
        # The cameras' main band alone: the costmap's camera source, whose marks (a torso
        # over legs, a desk top) the LiDARs' rays below them cannot clear.
        self.cams = ScanMerger({"range_min": 0.05, "range_max": camera_range})
        self.camera_yaws: list[float] = []
        self._fan: tuple[tuple, np.ndarray] | None = None  # (scan layout, full-view bins)
        self.has_camera = False
        self.has_lidar = False
        self.band = band
        self.camera_range = camera_range
        self.low_band = low_band
        self.low_range = low_range
        self.known: set[str] = set()
        self.last_odom = -math.inf

    def _register(self, r: dict) -> None:
        sid = r["sensor"]
        if r["type"] == "lidar":
            self.has_lidar = True
            self.merger.add_laser_sensor(sid, dict(r["mount"]), timeout=0.5)
        else:
            self.has_camera = True
            proj = {
                "min_height": self.band[0],
                "max_height": self.band[1],
                "range_max": self.camera_range,
            }
            self.merger.add_cloud_sensor(sid, dict(r["mount"]), proj, timeout=0.5)
            self.cams.add_cloud_sensor(sid, dict(r["mount"]), proj, timeout=0.5)
            self.camera_yaws.append(r["mount"]["yaw"])
            self._fan = None
            if self.low_band is not None:
                low = {
                    "min_height": self.low_band[0],
                    "max_height": self.low_band[1],
                    "range_max": self.low_range,
                }
                self.low.add_cloud_sensor(sid, dict(r["mount"]), low, timeout=0.5)
        self.known.add(sid)

    def odometry(self, stamp: float, pose) -> None:
        if stamp > self.last_odom:
            self.merger.add_odometry(stamp, pose)
            self.low.add_odometry(stamp, pose)
            self.cams.add_odometry(stamp, pose)
            self.last_odom = stamp

    def feed(self, readings: list[dict]) -> None:
        for r in readings:
            if r["sensor"] not in self.known:
                self._register(r)
            self.odometry(r["stamp"], r["odom_pose"])
            if r["type"] == "lidar":
                self.merger.add_scan(r["sensor"], r["scan"])
            else:
                self.merger.add_cloud(r["sensor"], r["points"], r["stamp"])
                self.cams.add_cloud(r["sensor"], r["points"], r["stamp"])
                if self.low_band is not None:
                    self.low.add_cloud(r["sensor"], r["points"], r["stamp"])

    def merge(self, now: float) -> LaserScan:
        """The merged 360° scan, stamped `now` (the control tick)."""
        return self.merger.merge(now).replace(stamp=now)

    def merge_cameras(self, now: float) -> LaserScan | None:
        """The cameras' main-band scan alone (same layout), or None without cameras."""
        return self.cams.merge(now) if self.has_camera else None

    def full_view(self, cams: LaserScan) -> LaserScan:
        """`cams` (from `merge_cameras`) with NaN outside `FULL_VIEW_HALF_ANGLE` of every
        camera's axis: the only scan that may free saved-map cells. Where fields of view
        overlap, a bin holds the nearest return of all cameras, never farther than the
        one whose full view it lies in."""
        layout = (cams.angle_min, cams.angle_increment, len(cams))
        if self._fan is None or self._fan[0] != layout:
            bearings = cams.angles()
            inside = np.zeros(len(cams), dtype=bool)
            for yaw in self.camera_yaws:
                off = (bearings - yaw + math.pi) % (2 * math.pi) - math.pi
                inside |= np.abs(off) <= self.FULL_VIEW_HALF_ANGLE
            self._fan = (layout, inside)
        return cams.replace(ranges=np.where(self._fan[1], cams.ranges, np.float32(np.nan)))

    #: A low-band return within this distance (m) of the main scan's return in its bin is
    #: something the main scan sees too (a leg, a wall): left to the main source.
    LOW_SEEN_BY_MAIN = 0.08

    def merge_low(self, now: float, main: LaserScan | None = None) -> LaserScan | None:
        """The cameras' low-band scan (same layout), or None without cameras. With the main
        merged scan `main`, only what the main scan misses stays (a lamp base under its
        pole's reading, not a person's feet): the low source cannot clear near the robot,
        so marks there would outlive people who walk on."""
        if not (self.has_camera and self.low_band is not None):
            return None
        low = self.low.merge(now)
        if main is not None:
            low = low.replace(ranges=unseen_by_main(low.ranges, main.ranges, self.LOW_SEEN_BY_MAIN))
        return low


def unseen_by_main(low: np.ndarray, main: np.ndarray, tol: float) -> np.ndarray:
    """`low` with NaN where the main scan has a return within `tol` of it (same bins)."""
    with np.errstate(invalid="ignore"):  # inf - inf: no return in both, nothing to keep
        seen = np.abs(low - main) <= tol
    return np.where(seen, np.float32(np.nan), low).astype(low.dtype)
