"""Navigation: AMCL localization, the costmap, global planning, DWA and recovery.

* ``Amcl(grid, resolution, origin=None, config=None, ...)``: ROS amcl on a map (a
  ``GridMap``'s fields, so ``Amcl(*slam.map(), config={...})`` works); ``update(odom,
  scan, mount=None) -> bool``; ``estimate() -> (pose, cov)``; ``overlap_ratio(true_pose)``.
* ``Costmap(grid, resolution, origin=None, config=None)``: static layer from the map,
  obstacle layers from scans (``update_scan(scan, robot_pose, ...)``), inflation;
  ``costs()``, ``map()`` (a GridMap of the costs), ``cost_at(x, y)``.
* ``plan(costmap, start, goal, ...)`` → path (N, 3); ``path_blocked(costmap, path)``.
* ``Dwa(config=None)``: ``step(costmap, pose, velocity, path, scan_points) -> (v, w,
  status)``; ``Recovery(config=None)``: ``update(t, pose, status, costmap)``.
* ``Navigator(grid, resolution, origin=None, config=None)``: the whole navigation loop
  (costmap, A*, DWA, recovery, goal policy; one nested config); ``set_goal(x, y)``, then
  per tick ``step(pose, velocity, fusion_views, now, odom=None) -> (v, w, status)`` (with
  the odometry pose and ``{"near_field": {"memory": 60.0}}`` in the config it keeps the
  cameras' near returns for DWA while they look over them, ``near_field_points(pose, odom,
  now)``; off by default, on in the mission's phase 2 with cameras alone); ``stats()``,
  ``cpu()``, ``path()``.
* ``overlap_ratio(particles, true_pose, radius=0.5)``: the paper's overlap ratio (eqs.
  11–12) of any particle cloud, AMCL's own count.

Configs are dicts of the Rust structs' fields (ROS names), laid over the defaults;
``config()`` returns the full one. Poses are ``Pose2`` or (x, y, θ) tuples; scans are
``egm_py.LaserScan``.
"""

from egm_py._egm import (
    Amcl,
    Costmap,
    Dwa,
    Navigator,
    Recovery,
    overlap_ratio,
    path_blocked,
    plan,
)

__all__ = [
    "Amcl",
    "Costmap",
    "Dwa",
    "Navigator",
    "Recovery",
    "overlap_ratio",
    "path_blocked",
    "plan",
]
