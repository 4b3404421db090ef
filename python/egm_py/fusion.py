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

* ``FusionViews(config=None)``: a mission's fusion front end. ``feed(World.read_sensors())``
  and ``add_odometry`` as data arrives, ``merge(now)`` -> the full 360° scan; then
  ``cameras()``, ``low()`` (the low band minus what the full scan sees) and ``full_view()``
  (the cameras' scan within the fans where they see the robot's whole height). Each cloud
  is projected once per band.

A mount is ``(x, y, yaw)``, ``(x, y, z, roll, pitch, yaw)`` or a dict of those keys.
"""

from egm_py._egm import FusionViews, ScanMerger, filter_scan, project_cloud

__all__ = ["FusionViews", "ScanMerger", "filter_scan", "project_cloud", "scan_angles"]


def scan_angles(angle_min: float, angle_increment: float, n: int):
    """Beam angles of a scan (numpy array), e.g. for the output of ``ScanMerger.merge``."""
    import numpy as np

    return angle_min + angle_increment * np.arange(n, dtype=np.float64)
