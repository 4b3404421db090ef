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
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from egm_py import Slam, read_map
from egm_py.fusion import FusionViews
from egm_py.nav import Amcl, Costmap, Navigator, plan
from egm_py.sim import SENSOR_SETUPS, World, scenario_path

MODULES = ("fusion", "slam", "amcl", "planning", "dwa", "sim")


@dataclass
class MissionConfig:
    """Everything a mission run needs; `validate()` names the first bad field."""

    #: Scenario name (simple, moderate, complex) or a TOML path.
    scenario: str = "moderate"
    #: Sensor setup: AS, FB_CL, LRFB_C or FB_L.
    setup: str = "AS"
    #: SLAM preset used in phase 1: "egm" or "gm".
    mapper: str = "egm"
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
    #: In phase 2 the cameras' main-band scan frees saved-map cells it sees empty (a person
    #: who stood still while the robot mapped) beyond this (m), where the cameras see
    #: the robot's whole height: their top row looks 2.3° up, so 1.1 m is in view from
    #: 2.75 m out at 24° off the axis (`FusionViewsConfig::full_view_half_angle`), plus 0.2 m from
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
    #: Obstacle points for DWA: merged-scan returns within this range (m).
    dwa_scan_range: float = 3.0
    #: Run phase 2 (navigation) after mapping.
    navigate: bool = True

    def validate(self) -> None:
        def bad(name: str, value, why: str):
            raise ValueError(f"mission config: {name} = {value!r}: {why}")

        if self.setup not in SENSOR_SETUPS:
            bad("setup", self.setup, f"expected one of {', '.join(SENSOR_SETUPS)}")
        if self.mapper not in ("egm", "gm"):
            bad("mapper", self.mapper, 'expected "egm" or "gm"')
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


@dataclass(frozen=True)
class SegmentContact:
    """A contact of the robot (`egm_py.sim.Contact`) classified: `driving` when the robot
    was translating (a collision; `cmd_v`, `odom_v` the commanded and measured speeds),
    else a walking person struck the standing robot."""

    time: float
    object: str
    part: str
    driving: bool
    cmd_v: float = 0.0
    odom_v: float = 0.0

    def __str__(self) -> str:
        if self.driving:
            how = f"driving: cmd v={self.cmd_v:.2f}, odom v={self.odom_v:.2f}"
        else:
            how = "standing"
        return f"{self.time:.1f}:{self.object}:{self.part}({how})"


@dataclass
class Segment:
    """One leg of the tour (start -> goal) with its figures."""

    phase: str
    index: int
    name: str
    goal: tuple[float, float]
    distance: float = 0.0
    time: float = 0.0
    reached: bool = False
    final_error: float = math.nan  # true distance to the goal at the end (m)
    collisions: int = 0  # contacts while the robot was driving (translating)
    struck: int = 0  # contacts of a walking person with the robot standing still
    shortest: float = math.nan  # shortest collision-free path on the true world (m)
    #: Each contact, classified (the CSV writes them as "t:object:part(how); ...").
    contacts: list[SegmentContact] = field(default_factory=list)
    v_mean: float = math.nan  # commanded linear velocity: mean and standard deviation (m/s)
    v_std: float = math.nan
    w_std: float = math.nan  # commanded angular velocity: standard deviation (rad/s)
    loc_error_mean: float = math.nan
    loc_error_max: float = math.nan
    overlap_mean: float = math.nan
    replans: int = 0
    recoveries: int = 0
    static_freed: int = 0  # saved-map cells the cameras saw free (`static_clear_from`)
    end: str = ""  # goal_reached / timeout / exhausted
    _err: list = field(default_factory=list, repr=False)
    _ovl: list = field(default_factory=list, repr=False)
    #: The shortest collision-free path (N, 2) behind `shortest` (None: no path).
    _reference: np.ndarray | None = field(default=None, repr=False)

    def close(self) -> None:
        if self._err:
            self.loc_error_mean = float(np.mean(self._err))
            self.loc_error_max = float(np.max(self._err))
        if self._ovl:
            self.overlap_mean = float(np.mean(self._ovl))

    def row(self) -> dict:
        d = {k: v for k, v in asdict(self).items() if not k.startswith("_")}
        d["goal"] = f"{self.goal[0]:.2f} {self.goal[1]:.2f}"
        d["contacts"] = "; ".join(str(c) for c in self.contacts)
        return d


@dataclass
class PhaseResult:
    phase: str
    segments: list[Segment]
    cpu: dict[str, float]
    truth: np.ndarray  # (n, 4): t, x, y, θ
    estimate: np.ndarray  # (n, 4): t, x, y, θ (SLAM best pose / AMCL pose)
    wall_time: float = 0.0
    #: (n, 5): t, commanded v, ω, measured v, ω (one row per control tick).
    commands: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))

    def totals(self) -> dict:
        s = self.segments
        err = np.concatenate([np.asarray(x._err) for x in s]) if s else np.zeros(0)
        ovl = np.concatenate([np.asarray(x._ovl) for x in s]) if s else np.zeros(0)
        return {
            "distance": sum(x.distance for x in s),
            "time": sum(x.time for x in s),
            "reached": sum(x.reached for x in s),
            "goals": len(s),
            "collisions": sum(x.collisions for x in s),
            "struck": sum(x.struck for x in s),
            "shortest": sum(x.shortest for x in s),
            "loc_error_mean": float(err.mean()) if err.size else math.nan,
            "loc_error_max": float(err.max()) if err.size else math.nan,
            "overlap_mean": float(ovl.mean()) if ovl.size else math.nan,
        }


def compose(a, b):
    """a ∘ b for (x, y, θ) poses."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap(a[2] + b[2]))


def inverse(a):
    c, s = math.cos(a[2]), math.sin(a[2])
    return (-c * a[0] - s * a[1], s * a[0] - c * a[1], wrap(-a[2]))


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def compose_particles(a, particles: np.ndarray) -> np.ndarray:
    """a ∘ p for every row (x, y, θ, ...) of `particles` (extra columns kept)."""
    out = np.array(particles, dtype=np.float64, copy=True)
    c, s = math.cos(a[2]), math.sin(a[2])
    x, y = out[:, 0].copy(), out[:, 1].copy()
    out[:, 0] = a[0] + c * x - s * y
    out[:, 1] = a[1] + s * x + c * y
    out[:, 2] = (out[:, 2] + a[2] + math.pi) % (2 * math.pi) - math.pi
    return out


def overlap_ratio(particles: np.ndarray, truth, radius: float = 0.5) -> float:
    """Fraction of particles within `radius` of the true position (eqs. 11–12)."""
    d = np.hypot(particles[:, 0] - truth[0], particles[:, 1] - truth[1])
    return float(np.mean(d <= radius)) if len(d) else math.nan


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


def _line_free(costs: np.ndarray, origin, res: float, a, b, step: float | None = None) -> bool:
    """True when every cell along the segment a-b is below the inscribed cost (253),
    sampled every `step` m (default half a cell)."""
    step = res / 2 if step is None else step
    n = max(2, int(math.hypot(b[0] - a[0], b[1] - a[1]) / step) + 1)
    xs = np.linspace(a[0], b[0], n)
    ys = np.linspace(a[1], b[1], n)
    cols = np.floor((xs - origin[0]) / res).astype(int)
    rows = np.floor((ys - origin[1]) / res).astype(int)
    h, w = costs.shape
    if cols.min() < 0 or rows.min() < 0 or cols.max() >= w or rows.max() >= h:
        return False
    return bool((costs[rows, cols] < 253).all())


# The reference path keeps the robot's disc this far (m) from every true footprint, on a
# configuration-space raster with cells this small (m).
REFERENCE_CLEARANCE = 0.01
REFERENCE_RESOLUTION = 0.02


def shortest_paths(
    world: World,
    goals,
    clearance: float = REFERENCE_CLEARANCE,
    resolution: float = REFERENCE_RESOLUTION,
) -> list[np.ndarray | None]:
    """Per leg (home -> P0 -> ...), the shortest path (N, 2) along which the robot's disc
    stays `clearance` away from every true footprint present at the start (people, and
    objects that appear later, left out), or None when there is none.

    A* runs on a configuration-space raster whose free cells lie wholly beyond robot radius
    + `clearance` of every footprint, so its 8-connected path is collision-free by
    construction; it is then string-pulled (greedy line-of-sight shortcuts, each checked
    on the same raster every 1/8 cell), since a grid path is up to 8% longer."""
    r = world.robot_size[0]
    # `occupancy` blocks cells whose centre lies within inflation + res/2 of a footprint;
    # growing by half the cell's diagonal less half its edge covers the whole cell.
    grow = r + clearance + resolution * (math.sqrt(2.0) - 1.0) / 2.0
    grid, res, origin = world.occupancy(resolution=resolution, inflation=grow)
    tiny = res / 4  # the blocked cells themselves, nothing around them
    cm = Costmap(grid, res, origin, {"robot_radius": tiny, "inflation_radius": tiny})
    costs = cm.costs()
    out: list[np.ndarray | None] = []
    start = world.home
    for g in goals:
        goal = (g[0], g[1], 0.0)
        try:
            path = plan(cm, start, goal, "astar")[:, :2]
        except ValueError:
            out.append(None)
            start = goal
            continue
        keep, i = [path[0]], 0
        while i < len(path) - 1:
            j = len(path) - 1
            while j > i + 1 and not _line_free(costs, origin, res, path[i], path[j], res / 8):
                j -= 1
            keep.append(path[j])
            i = j
        out.append(np.asarray(keep))
        start = goal
    return out


def path_length(path: np.ndarray | None) -> float:
    """Length (m) of a polyline (N, 2); NaN for None."""
    if path is None:
        return math.nan
    return float(np.hypot(*np.diff(path[:, :2], axis=0).T).sum())


class Mission:
    """Runs the two phases; `run()` returns (mapping, navigation) PhaseResults."""

    def __init__(
        self, config: MissionConfig, out: str | Path | None = None, log=None, recorder=None
    ):
        config.validate()
        self.cfg = config
        self.out = Path(out) if out is not None else None
        self.log = log or (lambda msg: None)
        #: An `egm_py.recording.Recorder` (or None): poses, scans, particles and maps.
        self.rec = recorder
        self.dt = 1.0 / config.control_rate
        self.map_yaml: Path | None = None
        self.slam_map = None

    # ----- helpers -----
    def _world(self, seed: int) -> World:
        return World.from_file(str(scenario_path(self.cfg.scenario)), self.cfg.setup, seed)

    def _band(self, world: World) -> tuple[float, float]:
        if self.cfg.height_band is not None:
            return tuple(self.cfg.height_band)
        return (0.05, world.robot_size[1] + 0.05)

    def _goals(self, world: World) -> list[tuple[float, float]]:
        wps = list(world.waypoints)
        return wps[: self.cfg.waypoints] if self.cfg.waypoints else wps

    def _navigator(self, world: World, grid, res: float, origin, clear_static: bool):
        """The Rust navigator (costmap on `grid`, A*, DWA, recovery, goal policy) with the
        mission's settings. `clear_static`: the static layer is a saved map, which the
        cameras may correct (`static_clear_from`)."""
        cfg = self.cfg
        r = world.robot_size[0]
        limits = world.robot_limits
        config = {
            "costmap": self._costmap_config(r),
            # A person standing on the waypoint makes the goal cell inscribed: plan to the
            # free cell nearest the goal within this distance (m; navfn's
            # default_tolerance) and wait there until the goal is free.
            "planner": {"goal_tolerance": 1.0},
            "dwa": {
                "max_vel_x": cfg.max_speed,
                "acc_lim_x": limits["max_acc_v"],  # the base's own limits
                "acc_lim_theta": limits["max_acc_w"],
                "max_vel_theta": 1.0,
                "sim_period": self.dt,
                "xy_goal_tolerance": min(0.15, cfg.goal_tolerance),
                "yaw_goal_tolerance": math.pi,  # waypoints have no heading
                # The raw scan check: keep 4 cm beyond the footprint; a robot found inside
                # that margin (a localization jump beside a corner) may drive out of it,
                # never nearer than 1 cm (the mask's cells).
                "robot_radius": r + 0.04,
                "footprint_radius": r + 0.01,
                # Turn on the spot onto a path that starts behind or beside the robot
                # (after a waypoint, a wait or a recovery) instead of driving a loop.
                "rotate_to_path": math.pi / 4,
            },
            "recovery": {"progress_timeout": 8.0, "footprint_radius": r + 0.02},
            "replan_period": cfg.replan_period,
            "goal_tolerance": cfg.goal_tolerance,
            "dwa_scan_range": cfg.dwa_scan_range,
            "low_clear_from": cfg.low_clear_from,
            "static_clear_from": cfg.static_clear_from if clear_static else None,
            "static_clear_margin": cfg.static_clear_margin,
        }
        return Navigator(grid, res, origin, config)

    @staticmethod
    def _costmap_config(robot_radius: float) -> dict:
        return {
            # The footprint plus a padding for the 5 cm cells (ROS footprint_padding);
            # DWA checks the raw scan with a wider margin. (+0.08 closed the east
            # room's 0.85 m passage to 15 cm.)
            "robot_radius": robot_radius + 0.03,
            # costmap_2d's inflation (0.55 m for this base, factor 10): paths keep to
            # the middle of a passage without bowing round furniture. The wider band
            # used before (r + 0.45 m, factor 6) drove 0.95 m further in the complex
            # office (median of 30 paired seeds), 0.5 m in the others, and kept no
            # goal or collision more (docs/concepts.md).
            "inflation_radius": robot_radius + 0.28,
            "cost_scaling_factor": 10.0,
            # See people early enough to replan around them.
            "obstacle_range": 4.0,
            "raytrace_range": 5.0,
        }

    def _classify_contacts(self, seg: Segment, contacts) -> None:
        """A contact counts as a collision when the robot was translating (commanded or
        measured); a person walking into a standing (or turning) robot is `struck`."""
        cmds = np.asarray(self.cmd_log)
        for c in contacts:
            k = int(np.searchsorted(cmds[:, 0], c.time, side="right")) - 1 if len(cmds) else -1
            v, vm = (float(cmds[k, 1]), float(cmds[k, 3])) if k >= 0 else (0.0, 0.0)
            driving = abs(v) > 0.02 or abs(vm) > 0.05
            if driving:
                seg.collisions += 1
                seg.contacts.append(SegmentContact(c.time, c.object, c.part, True, v, vm))
            else:
                seg.struck += 1
                seg.contacts.append(SegmentContact(c.time, c.object, c.part, False))

    # ----- the control loop shared by both phases -----
    def _drive(
        self, world: World, phase: str, locate, update_filter, nav, goals, cpu, estimate=None
    ):
        """Drives through `goals` with the navigator `nav`; `locate()` gives the pose the
        robot steers by, `update_filter(world, scan, now, seg)` runs SLAM or
        AMCL (and records errors), `estimate()` the filter's pose for the logs (default:
        `locate`). A tick: sensors -> fusion -> localization -> `nav.step` -> `world.step`."""
        estimate = estimate or locate
        cfg = self.cfg
        fusion = fusion_views(self._band(world), cfg)
        segments: list[Segment] = []
        reference = shortest_paths(world, goals)
        truth_log, est_log, self.cmd_log = [], [], []
        prev_odom = world.odom_pose
        prev_name = "home"
        vel = (0.0, 0.0)
        step_cpu = 0.0
        for gi, goal in enumerate(goals):
            seg = Segment(phase, gi, f"{prev_name}→P{gi}", goal)
            seg.shortest, seg._reference = path_length(reference[gi]), reference[gi]
            prev_name = f"P{gi}"
            t_start = world.time
            contacts0 = len(world.contacts)
            n_cmd0 = len(self.cmd_log)
            nav.set_goal(*goal)
            while True:
                now = world.time
                t0 = time.process_time()
                fusion.add_odometry(now, world.odom_pose)
                fusion.feed(world.read_sensors())
                scan = fusion.merge(now)
                t1 = time.process_time()
                cpu["fusion"] += t1 - t0
                update_filter(world, scan, now, seg)
                pose = locate(world)
                est = estimate(world)
                truth_log.append((now, *world.true_pose))
                est_log.append((now, *est))
                if self.rec is not None:
                    self.rec.tick(phase, now, world.true_pose, est, world.odom_pose, scan)
                t2 = time.process_time()
                v, w, status = nav.step(pose, vel, fusion, now)
                step_cpu += time.process_time() - t2
                if status in ("goal_reached", "exhausted"):
                    seg.end = status
                    break
                if now - t_start > cfg.segment_timeout:
                    seg.end = "timeout"
                    break
                self.cmd_log.append((now, v, w, vel[0], vel[1]))
                t5 = time.process_time()
                world.step(v, w, self.dt)
                cpu["sim"] += time.process_time() - t5
                odom = world.odom_pose
                d = math.hypot(odom[0] - prev_odom[0], odom[1] - prev_odom[1])
                seg.distance += d
                # Velocity for DWA from odometry (the base's twist), signed by direction.
                fwd = math.cos(math.atan2(odom[1] - prev_odom[1], odom[0] - prev_odom[0]) - odom[2])
                vel = (math.copysign(d, fwd) / self.dt, wrap(odom[2] - prev_odom[2]) / self.dt)
                prev_odom = odom
            stats = nav.stats()
            seg.replans, seg.recoveries = stats["replans"], stats["recoveries"]
            seg.static_freed = stats["static_freed"]
            world.step(0.0, 0.0, self.dt)  # brake command between legs
            vel = (0.0, 0.0)
            prev_odom = world.odom_pose
            seg.time = world.time - t_start
            tx, ty, _ = world.true_pose
            seg.final_error = math.hypot(tx - goal[0], ty - goal[1])
            seg.reached = seg.end == "goal_reached" and seg.final_error <= cfg.goal_tolerance
            self._classify_contacts(seg, world.contacts[contacts0:])
            cmds = np.asarray(self.cmd_log[n_cmd0:])
            if len(cmds):
                seg.v_mean, seg.v_std = float(cmds[:, 1].mean()), float(cmds[:, 1].std())
                seg.w_std = float(cmds[:, 2].std())
            seg.close()
            segments.append(seg)
            self.log(
                f"[{phase}] {seg.name}: {'reached' if seg.reached else 'FAILED (' + seg.end + ')'}"
                f" d={seg.distance:.2f} m t={seg.time:.1f} s err={seg.loc_error_mean:.3f} m"
                f" overlap={seg.overlap_mean:.2f} collisions={seg.collisions} struck={seg.struck}"
                + (f" freed={seg.static_freed}" if seg.static_freed else "")
            )
        # The navigator's own CPU split: costmap + global planning, and the rest of the step
        # (DWA, goal policy, recovery, the call itself).
        split = nav.cpu()
        cpu["planning"] += split["costmap"] + split["planning"]
        cpu["dwa"] += step_cpu - split["costmap"] - split["planning"]
        return segments, np.asarray(truth_log), np.asarray(est_log)

    # ----- phase 1 -----
    def run_mapping(self) -> PhaseResult:
        cfg = self.cfg
        wall = time.perf_counter()
        world = self._world(cfg.seed)
        grid, res, origin = world.occupancy(resolution=0.05)
        nav = self._navigator(world, grid, res, origin, clear_static=False)
        over = {"map_visit_limit": cfg.map_visit_limit}
        if cfg.setup == "LRFB_C":
            # Camera-only: a no-return bin means "nothing within the camera's range".
            over["no_return_range"] = cfg.camera_range
        slam = Slam(cfg.mapper, over, particles=cfg.particles, seed=cfg.seed)
        cpu = dict.fromkeys(MODULES, 0.0)
        # SLAM's frame starts at its first pose; the map is anchored at the known home pose
        # (as an operator places a map), so that map = world frame for phase 2 and the truth.
        home = world.home

        def update(world, scan, now, seg):
            t = time.process_time()
            if slam.update(world.odom_pose, scan):
                bx, by, _ = compose(home, slam.best_pose)
                tx, ty, _ = world.true_pose
                seg._err.append(math.hypot(bx - tx, by - ty))
                cpu["slam"] += time.process_time() - t
                # The overlap ratio of the SLAM particles (Table 5), in the world frame.
                parts = compose_particles(home, slam.particles)
                seg._ovl.append(overlap_ratio(parts, world.true_pose))
                if self.rec is not None:
                    self.rec.particles("mapping", now, parts)
                    if self.rec.wants_map("mapping", now):
                        grid, res, origin = slam.map()
                        self.rec.map("mapping", now, grid, res, compose(home, origin))
            else:
                cpu["slam"] += time.process_time() - t

        segments, truth, est = self._drive(
            world,
            "mapping",
            lambda w: w.true_pose,
            update,
            nav,
            self._goals(world),
            cpu,
            estimate=lambda w: compose(home, slam.best_pose),
        )
        # The estimate of phase 1 is SLAM's trajectory (best particle at each processed scan).
        traj = slam.trajectory()
        for row in traj:
            row[1:] = compose(home, tuple(row[1:]))
        grid, res, origin = slam.map()
        origin = compose(home, origin)
        self.slam_map = (grid, res, origin)
        if self.rec is not None:
            self.rec.map("mapping", world.time, grid, res, origin)
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)
            self.map_yaml = self.out / "map.yaml"
            slam.save_map(str(self.map_yaml))
            text = re.sub(
                r"^origin: .*$",
                f"origin: [{origin[0]!r}, {origin[1]!r}, {origin[2]!r}]",
                self.map_yaml.read_text(),
                flags=re.M,
            )
            self.map_yaml.write_text(text)
        res = PhaseResult("mapping", segments, cpu, truth, traj if len(traj) else est)
        res.wall_time = time.perf_counter() - wall
        res.commands = np.asarray(self.cmd_log).reshape(-1, 5)
        return res

    # ----- phase 2 -----
    def run_navigation(self) -> PhaseResult:
        cfg = self.cfg
        wall = time.perf_counter()
        if self.map_yaml is not None:
            grid, res, origin = read_map(str(self.map_yaml))
        elif self.slam_map is not None:
            grid, res, origin = self.slam_map
        else:
            raise ValueError("run_navigation needs a map: run_mapping first")
        world = self._world(cfg.seed + 1)
        nav = self._navigator(world, grid, res, origin, clear_static=True)
        if self.rec is not None:
            self.rec.map("navigation", 0.0, grid, res, origin)  # static: once
        amcl = Amcl(
            grid,
            res,
            origin,
            config={
                "update_min_d": 0.1,
                "update_min_a": 0.15,
                "laser_max_beams": 90,
                "laser_sigma_hit": 0.1,
                "odom_alpha1": 0.1,
                "odom_alpha2": 0.1,
                "odom_alpha3": 0.1,
                "odom_alpha4": 0.1,
                # Random particles when the fit collapses (a walker may push the robot,
                # which the wheel odometry does not see).
                "recover_alpha_slow": 0.001,
                "recover_alpha_fast": 0.1,
            },
            min_particles=cfg.amcl_min_particles,
            max_particles=cfg.amcl_max_particles,
            seed=cfg.seed,
        )
        home = world.home
        amcl.set_initial_pose(home, np.diag([0.05**2, 0.05**2, 0.03**2]))
        cpu = dict.fromkeys(MODULES, 0.0)
        # map <- odom correction, refreshed at each AMCL update (as ROS amcl's tf).
        state = {"map_odom": compose(home, inverse(world.odom_pose))}

        def locate(w):
            return compose(state["map_odom"], w.odom_pose)

        def update(world, scan, now, seg):
            t = time.process_time()
            odom = world.odom_pose
            if amcl.update(odom, scan):
                est, _ = amcl.estimate()
                state["map_odom"] = compose(est, inverse(odom))
                seg._ovl.append(amcl.overlap_ratio(world.true_pose, 0.5))
                if self.rec is not None:
                    self.rec.particles(
                        "navigation", now, np.column_stack([amcl.particles(), amcl.weights()])
                    )
            cpu["amcl"] += time.process_time() - t
            p, tp = locate(world), world.true_pose
            seg._err.append(math.hypot(p[0] - tp[0], p[1] - tp[1]))

        segments, truth, est = self._drive(
            world, "navigation", locate, update, nav, self._goals(world), cpu
        )
        res = PhaseResult("navigation", segments, cpu, truth, est)
        res.wall_time = time.perf_counter() - wall
        res.commands = np.asarray(self.cmd_log).reshape(-1, 5)
        self.final_particles = amcl.particles()
        return res

    def run(self) -> tuple[PhaseResult, PhaseResult | None]:
        mapping = self.run_mapping()
        nav = self.run_navigation() if self.cfg.navigate else None
        return mapping, nav
