"""The waypoint mission of Figure 4: sensors -> fusion -> map -> AMCL -> planners -> cmd_vel.

Phase 1 (mapping) drives home -> P0 ... P9 while the chosen mapper (`egm` or `gm`) builds the
map from the fused 360° scan and the wheel odometry. The mapping tour is driven like a
guided (teleoperated) mapping run: the driver knows where the robot is (ground truth) and
plans with A* on the true-world raster, while DWA avoids what the live merged scan shows.
Only the map built by SLAM from sensors + odometry leaves this phase (saved as map.yaml/pgm).

Phase 2 (navigation) starts a fresh run at home, localizes with AMCL on the saved map (initial
pose = home, known), keeps a costmap (static layer from the saved map, obstacle layer from
the live merged scan), plans with A* (replanning when the path is blocked, and every
`replan_period` s), drives with DWA and falls back to the recovery behaviours when stuck.

Each control tick: read the sensors, fuse every LiDAR scan and camera cloud into one 360°
scan (clouds projected in the robot's height band), update SLAM or AMCL, update the costmap,
plan, run DWA, step the world. Per segment: distance (∫|v|dt from odometry), time, goal
reached (true position within `goal_tolerance` when the planner stops, before the
timeout), collisions (World contacts), localization error against ground truth, overlap
ratio (fraction of AMCL particles within 0.5 m of the truth) and CPU time per module.

Modules: `config` (MissionConfig), `metrics` (Segment, SegmentContact, PhaseResult),
`sensors` (fusion_views), `reference` (shortest_paths, narrowest), `runner` (Mission).
"""

from egm_py.mission.config import MissionConfig
from egm_py.mission.metrics import MODULES, PhaseResult, Segment, SegmentContact
from egm_py.mission.reference import (
    REFERENCE_CLEARANCE,
    REFERENCE_RESOLUTION,
    grid_clearance,
    narrowest,
    path_length,
    shortest_paths,
)
from egm_py.mission.runner import Mission
from egm_py.mission.sensors import RANGE_MAX, fusion_views

__all__ = [
    "MODULES",
    "RANGE_MAX",
    "REFERENCE_CLEARANCE",
    "REFERENCE_RESOLUTION",
    "Mission",
    "MissionConfig",
    "PhaseResult",
    "Segment",
    "SegmentContact",
    "fusion_views",
    "grid_clearance",
    "narrowest",
    "path_length",
    "shortest_paths",
]
