"""The mission's settings: one dataclass whose `validate()` names the first bad field."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from egm_py.sim import SENSOR_SETUPS, scenario_path

#: The SLAM presets a mission may map with.
MAPPERS = ("egm", "gm", "graph")


@dataclass
class MissionConfig:
    """Everything a mission run needs; `validate()` names the first bad field."""

    #: Scenario name (simple, moderate, complex) or a TOML path.
    scenario: str = "moderate"
    #: Sensor setup: AS, FB_CL, LRFB_C or FB_L.
    setup: str = "AS"
    #: SLAM preset used in phase 1: "egm" or "gm" (the particle filters) or "graph" (the
    #: pose-graph back end, the graph-based peer where the paper ran RTAB-Map).
    mapper: str = "egm"
    #: SLAM config fields laid over the preset (e.g. {"initial_spread": {"sigma_xy": 0.3}});
    #: None = the preset's.
    slam_config: dict | None = None
    #: egm_sim WorldConfig fields laid over the defaults (e.g. {"odometry": {"alpha3":
    #: 4e-4}} for noisier wheels); None = the defaults.
    world_config: dict | None = None
    #: (t, dx, dy, dθ): from simulated time t (s) of phase 1 on, the odometry SLAM
    #: receives is displaced by (dx, dy, dθ) in the robot frame while the robot is not (a
    #: kidnap as the filter sees it); None = off.
    kidnap: tuple[float, float, float, float] | None = None
    #: SLAM particles (None = the preset's).
    particles: int | None = 30
    #: AMCL particle bounds (KLD-sampling adapts between them).
    amcl_min_particles: int = 100
    amcl_max_particles: int = 1000
    #: Seed of the world (phase 2 uses seed + 1), SLAM and AMCL.
    seed: int = 0
    #: Control rate (Hz): sensors are fused and the planners run once per period.
    control_rate: float = 10.0
    #: A goal counts as reached when the true position is this close (m) when the robot stops.
    goal_tolerance: float = 0.3
    #: A segment that takes longer than this (s, simulated) fails.
    segment_timeout: float = 120.0
    #: Drive only the first N waypoints (None = all).
    waypoints: int | None = None
    #: Forward speed limit (m/s) of DWA.
    max_speed: float = 0.5
    #: Height band (m, base_link) in which camera clouds become scan readings; None =
    #: [0.05, robot height + 0.05].
    height_band: tuple[float, float] | None = None
    #: Camera points farther than this (m) are ignored (depth noise grows with d²).
    camera_range: float = 4.5
    #: Height band (m) below the main band in which camera points mark low obstacles (lamp
    #: bases, 3 cm) in a costmap source of their own; None = off. Its floor is set by the
    #: depth noise: at `low_range` the floor's σ_z is about 0.4 cm, 1/5 of 0.02 m.
    low_band: tuple[float, float] | None = (0.02, 0.05)
    #: Range (m) of the low band: near, where the depth noise is small.
    low_range: float = 1.6
    #: The low band's rays clear the costmap only beyond this (m): the cameras (1.0 m high,
    #: tilted 20° down, ±22.5° vertical view) see the floor from 1.3 m out, so nearer than
    #: that they cannot tell that a lamp base they saw is gone.
    low_clear_from: float = 1.3
    #: The cameras' main band is seen whole only from this far out (m; their view meets
    #: the band's floor there), so their rays clear only beyond it: in the costmap
    #: (`camera_clear_from` of the navigator), and in the SLAM map when only cameras feed
    #: the scan (LRFB_C; the SLAM config's `clear_from`). Nearer, a camera's first return
    #: in a bin can be the far part of a table top whose near edge is below its view.
    camera_clear_from: float = 1.3
    #: In phase 2 the cameras' main-band scan frees saved-map cells it sees empty (a person
    #: who stood still while the robot mapped) beyond this (m), where the cameras see
    #: the robot's whole height: their top row looks 2.3° up, so 1.1 m is in view from
    #: 2.75 m out at 24° off the axis (`Fusion.FULL_VIEW_HALF_ANGLE`), plus 0.2 m from
    #: base_link. None = off.
    static_clear_from: float | None = 3.1
    #: ... freeing only cells that lie this far (m) from every return of that scan: AMCL's
    #: error is about 5 cm, and a pose that far off would free a wall's edge cells.
    static_clear_margin: float = 0.15
    #: Replan at least this often (s) even if the path is not blocked.
    replan_period: float = 3.0
    #: SLAM map cells keep about this many observations (the SLAM config's
    #: `map_visit_limit`); smaller forgets a person who stood still while the robot mapped
    #: sooner. 255 = GMapping; 32 did no better over 30 complex seeds (docs/concepts.md).
    map_visit_limit: int = 255
    #: Phase 1 casts the low band's rays from SLAM's trajectory onto the map's cells, a low
    #: layer saved beside the map (`map_low.yaml`) that phase 2's costmap holds as lethal
    #: (`egm_py.mission.low_layer`): a lamp's base known from every side the mapping run saw
    #: it from. Needs `low_band`. Off by default: with today's planner it changes nothing
    #: measurable; with the ROS tuning guide's planner weights it is what keeps the robot
    #: off lamp5's base (docs/concepts.md).
    low_layer: bool = False
    #: Obstacle points for DWA: merged-scan returns within this range (m).
    dwa_scan_range: float = 3.0
    #: In phase 2 of the cameras-only setup (LRFB_C), DWA keeps the cameras' near returns
    #: in the odometry frame for up to this long (s; the navigator's `near_field.memory`):
    #: AMCL's corrections, about 0.2 m there, move the costmap's camera marks off a table
    #: top the cameras no longer see. With a LiDAR they stay within the margins, and phase
    #: 1 steers by the true pose, whose frame does not move: no memory. None = off.
    near_field_memory: float | None = 60.0
    #: Run phase 2 (navigation) after mapping.
    navigate: bool = True

    def validate(self) -> None:
        def bad(name: str, value, why: str):
            raise ValueError(f"mission config: {name} = {value!r}: {why}")

        if self.setup not in SENSOR_SETUPS:
            bad("setup", self.setup, f"expected one of {', '.join(SENSOR_SETUPS)}")
        if self.mapper not in MAPPERS:
            bad("mapper", self.mapper, f"expected one of {', '.join(MAPPERS)}")
        for name in ("slam_config", "world_config"):
            v = getattr(self, name)
            if v is not None and not isinstance(v, dict):
                bad(name, v, "must be a dict of config fields or None")
        if self.kidnap is not None:
            k = self.kidnap
            if not (
                len(k) == 4
                and all(isinstance(x, (int, float)) and math.isfinite(x) for x in k)
                and k[0] >= 0
            ):
                bad("kidnap", k, "must be (t >= 0, dx, dy, dtheta), all finite")
        if self.particles is not None and self.particles < 1:
            bad("particles", self.particles, "must be >= 1")
        if self.amcl_min_particles < 1:
            bad("amcl_min_particles", self.amcl_min_particles, "must be >= 1")
        if self.amcl_max_particles < self.amcl_min_particles:
            bad("amcl_max_particles", self.amcl_max_particles, "must be >= amcl_min_particles")
        for name in (
            "control_rate",
            "goal_tolerance",
            "segment_timeout",
            "max_speed",
            "camera_range",
            "low_range",
            "replan_period",
            "dwa_scan_range",
        ):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                bad(name, v, "must be finite and > 0")
        c = self.camera_clear_from
        if not (isinstance(c, (int, float)) and math.isfinite(c) and c >= 0):
            bad("camera_clear_from", c, "must be finite and >= 0")
        if self.control_rate > 100:
            bad("control_rate", self.control_rate, "must be <= 100 Hz (physics runs at 100 Hz)")
        if self.waypoints is not None and self.waypoints < 1:
            bad("waypoints", self.waypoints, "must be >= 1")
        if not (isinstance(self.map_visit_limit, int) and 2 <= self.map_visit_limit <= 255):
            bad("map_visit_limit", self.map_visit_limit, "must be an integer in 2..255")
        if self.static_clear_from is not None:
            v = self.static_clear_from
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                bad("static_clear_from", v, "must be finite and > 0, or None")
        v = self.near_field_memory
        if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            bad("near_field_memory", v, "must be finite and > 0, or None")
        v = self.static_clear_margin
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            bad("static_clear_margin", v, "must be finite and >= 0")
        if self.height_band is not None:
            lo, hi = self.height_band
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                bad("height_band", self.height_band, "must be finite (min, max) with min < max")
        if self.low_band is not None:
            lo, hi = self.low_band
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
                bad("low_band", self.low_band, "must be finite (min, max) with 0 <= min < max")
        if not Path(scenario_path(self.scenario)).exists():
            bad("scenario", self.scenario, "no such scenario name or file")
