"""egm: Enhanced GMapping 2D SLAM and navigation (Rust core, Python face).

Public modules: `egm_py` (SLAM, logs, `LaserScan`), `egm_py.geometry` (`Pose2`, `GridMap`),
`egm_py.fusion`, `egm_py.nav`, `egm_py.sim`, `egm_py.mission`, `egm_py.experiments`.
"""

from egm_py._egm import (
    EgmFormatError,
    LaserLog,
    LaserScan,
    Slam,
    __version__,
    evaluate_relations,
    read_kitti,
    read_map,
    slam_presets,
    synthetic_drive,
    write_kitti,
    write_map,
    write_tum,
)
from egm_py.geometry import GridMap, Pose2
from egm_py.logs import open_log, read_bag

__all__ = [
    "EgmFormatError",
    "GridMap",
    "LaserLog",
    "LaserScan",
    "Pose2",
    "Slam",
    "__version__",
    "evaluate_relations",
    "open_log",
    "read_bag",
    "read_kitti",
    "read_map",
    "slam_presets",
    "synthetic_drive",
    "write_kitti",
    "write_map",
    "write_tum",
]
