"""The mission's sensor fusion: every LiDAR scan and camera cloud of the world into the
merged 360° scan and the cameras' own scans (main band, low band, full-view fan)."""

from __future__ import annotations

from egm_py.fusion import FusionViews
from egm_py.mission.config import MissionConfig

#: Range limit (m) of the merged 360° scan.
RANGE_MAX = 25.0


def fusion_views(band: tuple[float, float], cfg: MissionConfig) -> FusionViews:
    """Every LiDAR scan and camera cloud of the world -> the named views of a tick (Rust's
    `FusionViews`, each cloud projected once per band): the full 360° scan (SLAM, AMCL, the
    costmap's source 0, DWA), the cameras' main `band` alone (source 2), their low band
    minus what the full scan sees (source 1) and the cameras' scan within the fans where
    they see the robot's whole height (static clearing). See docs/concepts.md."""
    return FusionViews(
        {
            "range_min": 0.05,
            "range_max": RANGE_MAX,
            "camera_band": list(band),
            "camera_range": cfg.camera_range,
            "low_band": None if cfg.low_band is None else list(cfg.low_band),
            "low_range": cfg.low_range,
        }
    )
