"""Multi-sensor fusion: point cloud → scan projection, filters, the fault-tolerant merger.

The compiled core (see ``crates/egm-py/src/fusion.rs``):

* ``project_cloud(points, mount, config=None, stamp=0.0) -> LaserScan`` projects an (n, 3)
  cloud (sensor frame) into a scan in base_link (ROS pointcloud_to_laserscan parameters:
  min_height, max_height, angle_min, angle_max, angle_increment, range_min, range_max,
  use_inf, inf_epsilon; plus unseen_nan).
* ``filter_scan(scan, filters) -> LaserScan`` runs a filter chain given as a list of dicts
  (``{"type": "median", "half_window": 2}``).
* ``ScanMerger(config=None)``: ``add_laser_sensor`` / ``add_cloud_sensor`` once, then
  ``add_scan(id, scan)`` / ``add_cloud(id, points, stamp)`` / ``add_odometry(stamp, pose)``
  as data arrives, ``merge(now)`` → the 360° ``LaserScan``, ``status()`` → one dict per
  sensor.

* ``FusionViews(config=None)``: a mission's fusion front end. ``feed(World.read_sensors())``
  and ``add_odometry`` as data arrives, ``merge(now)`` -> the full 360° ``LaserScan``; then
  ``cameras()``, ``low()`` (the low band minus what the full scan sees) and ``full_view()``
  (the cameras' scan within the fans where they see the robot's whole height). Each cloud
  is projected once per band.

A mount is a ``Pose2``, ``(x, y, yaw)``, ``(x, y, z, roll, pitch, yaw)`` or a dict of those
keys.
"""

from egm_py._egm import FusionViews, LaserScan, ScanMerger, filter_scan, project_cloud

__all__ = ["FusionViews", "LaserScan", "ScanMerger", "filter_scan", "project_cloud"]
