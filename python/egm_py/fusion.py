"""Multi-sensor fusion: point cloud → scan projection, filters, the fault-tolerant merger.

Thin re-exports of the compiled module (see ``crates/egm-py/src/fusion.rs``):

* ``project_cloud(points, mount, config=None, stamp=0.0) -> dict`` projects an (n, 3)
  cloud (sensor frame) into a LaserScan in base_link (ROS pointcloud_to_laserscan
  parameters: min_height, max_height, angle_min, angle_max, angle_increment, range_min,
  range_max, use_inf, inf_epsilon; plus unseen_nan).
* ``filter_scan(ranges, filters, angle_min, angle_increment, ...) -> ndarray`` runs a
  filter chain given as a list of dicts (``{"type": "median", "half_window": 2}``).
* ``ScanMerger(config=None)``: ``add_laser_sensor`` / ``add_cloud_sensor`` once, then
  ``add_scan`` / ``add_cloud`` / ``add_odometry`` as data arrives, ``merge(now)`` →
  ``(angle_min, angle_increment, ranges)``, ``status()`` → one dict per sensor.

A mount is ``(x, y, yaw)``, ``(x, y, z, roll, pitch, yaw)`` or a dict of those keys.
"""

from egm_py._egm import ScanMerger, filter_scan, project_cloud

__all__ = ["ScanMerger", "filter_scan", "project_cloud", "scan_angles"]


def scan_angles(angle_min: float, angle_increment: float, n: int):
    """Beam angles of a scan (numpy array), e.g. for the output of ``ScanMerger.merge``."""
    import numpy as np

    return angle_min + angle_increment * np.arange(n, dtype=np.float64)
