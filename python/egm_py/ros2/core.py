"""Every call the ROS 2 nodes make into egm, in one place (so an API change is a few lines
here): the SLAM filter, AMCL, the scan merger, the simulated world, map files, and 2D pose
algebra. Poses are (x, y, theta) tuples; a scan is a `Scan`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

import egm_py
from egm_py.fusion import ScanMerger
from egm_py.geometry import Pose2, wrap_angle
from egm_py.nav import Amcl
from egm_py.sim import SENSOR_SETUPS as _SETUPS


@dataclass
class Scan:
    """A LaserScan (REP 117: +inf no return, NaN dropout) in its sensor's frame."""

    ranges: np.ndarray  # float32
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    stamp: float
    frame: str = ""


def _laser(scan: Scan) -> egm_py.LaserScan:
    return egm_py.LaserScan(
        np.ascontiguousarray(scan.ranges, dtype=np.float32),
        scan.angle_min,
        scan.angle_increment,
        scan.range_min,
        scan.range_max,
        scan.stamp,
    )


# ----- 2D poses -----
def compose(a, b):
    """a ⊕ b of (x, y, theta) poses."""
    return (Pose2(*a) * b).to_tuple()


def inverse(a):
    return Pose2(*a).inverse().to_tuple()


def wrap(a: float) -> float:
    return wrap_angle(a)


def interpolate(a, b, f: float):
    """The pose a fraction `f` of the way from a to b (angles along the short way)."""
    return Pose2(*a).interpolate(b, f).to_tuple()


# ----- SLAM -----
def slam_presets() -> list[str]:
    return list(egm_py.slam_presets())


class SlamFilter:
    """egm's Rao-Blackwellized particle filter. `overlay` is a dict of SlamConfig fields
    laid over `preset`."""

    def __init__(self, preset: str, overlay: dict, seed: int):
        self._slam = egm_py.Slam(preset, overlay, seed=seed)

    def config(self) -> dict:
        return self._slam.config()

    def update(self, odom, scan: Scan, mount=(0.0, 0.0, 0.0)) -> bool:
        """One scan with the robot's odometry pose; True when the filter updated (GIL
        released inside, so other threads run meanwhile)."""
        return self._slam.update(tuple(odom), _laser(scan), tuple(mount))

    @property
    def best_pose(self):
        return self._slam.best_pose

    def particles(self) -> np.ndarray:
        """(N, 4): x, y, theta, normalised weight."""
        return np.asarray(self._slam.particles)

    def map(self):
        """(grid (H, W) float32: 1 occupied, 0 free, -1 unknown, row 0 at the bottom;
        resolution; origin (x, y, theta))."""
        return self._slam.map()

    def save_trajectory(self, path: str | Path) -> None:
        self._slam.save_trajectory(str(path))

    def trajectory(self) -> np.ndarray:
        """(N, 4): stamp, x, y, theta of every scan processed."""
        return np.asarray(self._slam.trajectory())

    def save_map(self, yaml_path: str | Path) -> None:
        self._slam.save_map(str(yaml_path))

    @property
    def scans_processed(self) -> int:
        return self._slam.scans_processed


def write_tum(path: str | Path, trajectory: np.ndarray) -> None:
    """A TUM file of an (N, 4) array: stamp, x, y, theta."""
    egm_py.write_tum(str(path), np.ascontiguousarray(trajectory, dtype=np.float64))


def weight_entropy(weights: np.ndarray) -> float:
    """-Σ w log w of normalised weights (slam_gmapping's ~entropy)."""
    w = np.asarray(weights, dtype=np.float64)
    w = w[w > 0]
    return float(-(w * np.log(w)).sum())


# ----- AMCL -----
class Localizer:
    """egm's AMCL on an occupancy grid; `config` = dict of AmclConfig fields."""

    def __init__(self, grid, resolution, origin, config: dict, seed: int):
        self._amcl = Amcl(
            np.asarray(grid, dtype=np.float32), float(resolution), tuple(origin), config, seed=seed
        )

    def set_initial_pose(self, pose, cov: np.ndarray | None = None) -> None:
        if cov is None:
            self._amcl.set_initial_pose(tuple(pose))
        else:
            self._amcl.set_initial_pose(tuple(pose), np.asarray(cov, dtype=np.float64))

    def global_localization(self) -> None:
        self._amcl.global_localization()

    def update(self, odom, scan: Scan) -> bool:
        return self._amcl.update(tuple(odom), _laser(scan))

    def estimate(self):
        """(pose, 3×3 covariance) of the heaviest cluster."""
        pose, cov = self._amcl.estimate()
        return tuple(pose), np.asarray(cov)

    def particles(self) -> np.ndarray:
        return np.asarray(self._amcl.particles())


def read_map(yaml_path: str | Path):
    """A map_server map: (grid, resolution, origin) as `SlamFilter.map`."""
    grid, res, origin = egm_py.read_map(str(yaml_path))
    return np.asarray(grid), float(res), tuple(origin)


# ----- fusion -----
class Merger:
    """The fault-tolerant scan merger (one 360° scan in base_link from N inputs)."""

    def __init__(self, config: dict):
        self._m = ScanMerger(config)

    def add_laser(self, sid: str, mount: dict, timeout: float, filters: list | None):
        self._m.add_laser_sensor(sid, mount, timeout=timeout, filters=filters or None)

    def add_cloud(self, sid: str, mount: dict, projection: dict, timeout: float, filters):
        self._m.add_cloud_sensor(sid, mount, projection, timeout=timeout, filters=filters or None)

    def scan_in(self, sid: str, scan: Scan) -> str:
        return self._m.add_scan(sid, _laser(scan))

    def cloud_in(self, sid: str, points: np.ndarray, stamp: float) -> str:
        return self._m.add_cloud(sid, np.ascontiguousarray(points, dtype=np.float32), stamp)

    def odometry(self, stamp: float, pose) -> None:
        self._m.add_odometry(stamp, tuple(pose))

    def merge(self, now: float, range_min: float, range_max: float) -> Scan:
        s = self._m.merge(now)
        return Scan(s.ranges, s.angle_min, s.angle_increment, range_min, range_max, s.stamp)

    def status(self) -> list[dict]:
        return list(self._m.status())


# ----- the simulated world -----
SENSOR_SETUPS = tuple(_SETUPS)


def open_world(scenario: str, setup: str, seed: int):
    """The egm-sim world of a scenario (name or TOML path) with a sensor setup."""
    from egm_py.sim import World, scenario_path

    return World.from_file(str(scenario_path(scenario)), setup=setup, seed=seed)


def world_occupancy(world, resolution: float = 0.05):
    """The world's true occupancy as (grid, resolution, origin)."""
    grid, res, origin = world.occupancy(resolution=resolution)
    return np.asarray(grid), float(res), tuple(origin)


def reference_paths(world) -> list:
    """The mission's shortest collision-free path (N, 2) per leg home → P0 → ... ."""
    from egm_py.mission import shortest_paths

    return shortest_paths(world, world.waypoints)
