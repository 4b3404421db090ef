"""The mission runner: phase 1 (mapping) and phase 2 (navigation), both driven by one
control loop (`Mission.drive`)."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from egm_py import Slam, read_map, write_map
from egm_py.geometry import GridMap, Pose2, compose_array, wrap_angle
from egm_py.mission.config import MissionConfig
from egm_py.mission.low_layer import LowLayer
from egm_py.mission.metrics import MODULES, PhaseResult, Segment, SegmentContact
from egm_py.mission.reference import narrowest, path_length, shortest_paths
from egm_py.mission.sensors import fusion_views
from egm_py.nav import Amcl, Navigator, overlap_ratio
from egm_py.sim import World, WorldState, scenario_path

#: The mission's AMCL settings on the built map (the rest are ROS amcl's defaults).
AMCL_CONFIG = {
    "update_min_d": 0.1,
    "update_min_a": 0.15,
    "laser_max_beams": 90,
    "laser_sigma_hit": 0.1,
    "odom_alpha1": 0.1,
    "odom_alpha2": 0.1,
    "odom_alpha3": 0.1,
    "odom_alpha4": 0.1,
    # Random particles when the fit collapses (a walker may push the robot, which the
    # wheel odometry does not see).
    "recover_alpha_slow": 0.001,
    "recover_alpha_fast": 0.1,
}


#: The recovery order of phase 2 with cameras alone: back up first, then clear, then turn.
#: Stuck beside something, the robot is inside the cameras' blind ring (nothing nearer than
#: 0.3 m from the lens), where the near-field memory holds what they saw on the way in;
#: clearing first forgot it and the robot drove into what it had been kept from (the sofa
#: on seed 29). Backing away brings it into view again. With a LiDAR there is no blind
#: ring, and the default order (clear, turn, back up: move_base's) stays.
CAMERA_RECOVERY = ("back_up", "clear_costmap", "rotate")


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
        #: Phase 1's low layer (`egm_py.mission.low_layer`), a GridMap on the map's cells.
        self.low_map = None
        self._kidnap_shift: Pose2 | None = None

    # ----- helpers -----
    @staticmethod
    def low_yaml(map_yaml: Path) -> Path:
        """The low layer's map file beside a mission's `map.yaml` (`map_low.yaml`)."""
        return map_yaml.with_name(map_yaml.stem + "_low.yaml")

    def make_world(self, seed: int) -> World:
        path = str(scenario_path(self.cfg.scenario))
        return World.from_file(path, self.cfg.setup, seed, config=self.cfg.world_config)

    def _slam_odom(self, state: WorldState) -> tuple[float, float, float]:
        """The odometry SLAM receives: the world's, displaced by `cfg.kidnap` (in the robot
        frame at the kidnap's time) from that time on; the increments after it are the
        world's."""
        k = self.cfg.kidnap
        if k is None or state.time < k[0]:
            return state.odom_pose
        odom = Pose2(*state.odom_pose)
        if self._kidnap_shift is None:
            self._kidnap_shift = odom * Pose2(k[1], k[2], k[3]) * odom.inverse()
        return (self._kidnap_shift * odom).to_tuple()

    def _band(self, world: World) -> tuple[float, float]:
        if self.cfg.height_band is not None:
            return tuple(self.cfg.height_band)
        return (0.05, world.robot_size[1] + 0.05)

    def goals(self, world: World) -> list[tuple[float, float]]:
        wps = list(world.waypoints)
        return wps[: self.cfg.waypoints] if self.cfg.waypoints else wps

    def make_navigator(self, world: World, grid, res: float, origin, clear_static: bool):
        """The Rust navigator (costmap on `grid`, A*, DWA, recovery, goal policy) with the
        mission's settings. `clear_static`: the static layer is a saved map, which the
        cameras may correct (`static_clear_from`)."""
        return Navigator(grid, res, origin, self.navigator_config(world, clear_static))

    @property
    def camera_only(self) -> bool:
        """No LiDAR feeds the scan (LRFB_C): SLAM and AMCL see the room through the cameras'
        four 58° fans, and AMCL's error (about 0.2 m) exceeds the navigation margins."""
        return self.cfg.setup == "LRFB_C"

    def navigator_config(self, world: World, clear_static: bool) -> dict:
        """The `NavigatorConfig` (as a dict) of the mission's navigator; a subclass may
        change it (scripts/nav_seeds.py sweeps margins this way)."""
        cfg = self.cfg
        r = world.robot_size[0]
        limits = world.robot_limits
        # Phase 2 (a saved map) with cameras alone: the near-field memory and its recoveries.
        phase2_cameras = clear_static and self.camera_only
        return {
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
                # The raw scan check: keep the costmap's inscribed radius (3 cm beyond the
                # footprint) from every return, read on 1 cm cells as a lower bound of the
                # true distance (on the costmap's 5 cm cells, as before, it was up to 3.5 cm
                # off either way and needed 4 cm); a robot found inside that margin (a
                # localization jump beside a corner) may drive out of it, never nearer
                # than 1 cm.
                "robot_radius": r + 0.03,
                "footprint_radius": r + 0.01,
                # Turn on the spot onto a path that starts behind or beside the robot
                # (after a waypoint, a wait or a recovery) instead of driving a loop.
                "rotate_to_path": math.pi / 4,
            },
            "recovery": {
                "progress_timeout": 8.0,
                "footprint_radius": r + 0.02,
                **({"behaviors": list(CAMERA_RECOVERY)} if phase2_cameras else {}),
            },
            "replan_period": cfg.replan_period,
            "goal_tolerance": cfg.goal_tolerance,
            "dwa_scan_range": cfg.dwa_scan_range,
            "low_clear_from": cfg.low_clear_from,
            "camera_clear_from": cfg.camera_clear_from,
            "static_clear_from": cfg.static_clear_from if clear_static else None,
            "static_clear_margin": cfg.static_clear_margin,
            # Phase 2 (a saved map) steers by AMCL, whose corrections move the map frame;
            # with a LiDAR they stay within the margins (docs/concepts.md).
            "near_field": {"memory": cfg.near_field_memory if phase2_cameras else None},
        }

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
        measured) into it; a person walking into a standing (or turning) robot, or into
        one moving away from them (toward them at 0.02 m/s or less), is `struck`."""
        cmds = np.asarray(self.cmd_log)
        for c in contacts:
            k = int(np.searchsorted(cmds[:, 0], c.time, side="right")) - 1 if len(cmds) else -1
            v, vm = (float(cmds[k, 1]), float(cmds[k, 3])) if k >= 0 else (0.0, 0.0)
            driving = abs(v) > 0.02 or abs(vm) > 0.05
            if driving and c.kind == "person" and c.approach <= 0.02:
                driving = False  # they walked into a robot moving away from them
            if driving:
                seg.collisions += 1
            else:
                seg.struck += 1
            seg.contacts.append(
                SegmentContact(c.time, c.object, c.part, driving, v, vm, c.approach)
            )

    # ----- the control loop shared by both phases -----
    def drive(
        self, world: World, phase: str, locate, update_filter, nav, goals, cpu, estimate=None
    ):
        """Drives through `goals` with the navigator `nav`. `locate(state)` gives the pose
        the robot steers by from the world's `WorldState`, `update_filter(state, scan,
        seg, views)` runs SLAM or AMCL (and records errors; `views`: the tick's
        `FusionViews`), `estimate(state)` the filter's pose for the logs (default:
        `locate`). A tick: sensors and fusion (`FusionViews.sense`)
        -> localization -> `nav.step` -> `world.step` (which returns the next state) ->
        metrics: five calls into Rust with data, and a pose composition and `wrap_angle`
        (the filter's estimate and overlap also when it updates)."""
        estimate = estimate or locate
        cfg = self.cfg
        fusion = fusion_views(self._band(world), cfg)
        segments: list[Segment] = []
        reference = shortest_paths(world, goals)
        truth_log, est_log, self.cmd_log = [], [], []
        state = world.state
        prev_odom = state.odom_pose
        prev_name = "home"
        vel = (0.0, 0.0)
        step_cpu = 0.0
        for gi, goal in enumerate(goals):
            seg = Segment(phase, gi, f"{prev_name}→P{gi}", goal)
            seg.shortest, seg._reference = path_length(reference[gi]), reference[gi]
            seg.narrowest = narrowest(world, reference[gi])
            prev_name = f"P{gi}"
            t_start = state.time
            contacts0 = len(world.contacts)
            n_cmd0 = len(self.cmd_log)
            nav.set_goal(*goal)
            while True:
                now = state.time
                t0 = time.process_time()
                scan = fusion.sense(world)
                t1 = time.process_time()
                cpu["fusion"] += t1 - t0
                update_filter(state, scan, seg, fusion)
                pose = locate(state)
                est = estimate(state)
                truth_log.append((now, *state.true_pose))
                est_log.append((now, *est))
                if self.rec is not None:
                    self.rec.tick(phase, now, state.true_pose, est, state.odom_pose, scan)
                t2 = time.process_time()
                v, w, status = nav.step(pose, vel, fusion, now, odom=state.odom_pose)
                step_cpu += time.process_time() - t2
                if status in ("goal_reached", "exhausted"):
                    seg.end = status
                    break
                if now - t_start > cfg.segment_timeout:
                    seg.end = "timeout"
                    break
                self.cmd_log.append((now, v, w, vel[0], vel[1]))
                t5 = time.process_time()
                state = world.step(v, w, self.dt)
                cpu["sim"] += time.process_time() - t5
                odom = state.odom_pose
                d = math.hypot(odom[0] - prev_odom[0], odom[1] - prev_odom[1])
                seg.distance += d
                # Velocity for DWA from odometry (the base's twist), signed by direction.
                fwd = math.cos(math.atan2(odom[1] - prev_odom[1], odom[0] - prev_odom[0]) - odom[2])
                vel = (
                    math.copysign(d, fwd) / self.dt,
                    wrap_angle(odom[2] - prev_odom[2]) / self.dt,
                )
                prev_odom = odom
            stats = nav.stats()
            seg.replans, seg.recoveries = stats["replans"], stats["recoveries"]
            seg.static_freed = stats["static_freed"]
            state = world.step(0.0, 0.0, self.dt)  # brake command between legs
            vel = (0.0, 0.0)
            prev_odom = state.odom_pose
            seg.time = state.time - t_start
            tx, ty, _ = state.true_pose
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
        world = self.make_world(cfg.seed)
        grid, res, origin = world.occupancy(resolution=0.05)
        nav = self.make_navigator(world, grid, res, origin, clear_static=False)
        # The graph back end has no visit limit (its submaps keep probabilities).
        over = {} if cfg.mapper == "graph" else {"map_visit_limit": cfg.map_visit_limit}
        if self.camera_only:
            # Camera-only: a no-return bin means "nothing within the camera's range", and
            # no bin says anything about the band nearer than where the view meets it.
            over["no_return_range"] = cfg.camera_range
            over["clear_from"] = cfg.camera_clear_from
        over.update(cfg.slam_config or {})
        slam = Slam(cfg.mapper, over, particles=cfg.particles, seed=cfg.seed)
        cpu = dict.fromkeys(MODULES, 0.0)
        # SLAM's frame starts at its first pose; the map is anchored at the known home pose
        # (as an operator places a map), so that map = world frame for phase 2 and the truth.
        home = Pose2(*world.home)
        low = LowLayer(cfg.low_clear_from) if cfg.low_layer and cfg.low_band is not None else None

        def update(state, scan, seg, views):
            low_scan = views.low() if low is not None else None
            if low_scan is not None:
                low.add(scan.stamp, low_scan)
            t = time.process_time()
            if slam.update(self._slam_odom(state), scan):
                bx, by, _ = home * slam.best_pose
                tx, ty, _ = state.true_pose
                seg._err.append(math.hypot(bx - tx, by - ty))
                cpu["slam"] += time.process_time() - t
                # The overlap ratio of the SLAM particles (Table 5), in the world frame.
                parts = compose_array(home, slam.particles)
                seg._ovl.append(overlap_ratio(parts, state.true_pose))
                if self.rec is not None:
                    self.rec.particles("mapping", state.time, parts)
                    if self.rec.wants_map("mapping", state.time):
                        grid, res, origin = slam.map()
                        self.rec.map("mapping", state.time, grid, res, home * origin)
            else:
                cpu["slam"] += time.process_time() - t

        segments, truth, est = self.drive(
            world,
            "mapping",
            lambda state: state.true_pose,
            update,
            nav,
            self.goals(world),
            cpu,
            estimate=lambda state: (home * slam.best_pose).to_tuple(),
        )
        # The estimate of phase 1 is SLAM's trajectory (best particle at each processed scan).
        traj = slam.trajectory()
        for row in traj:
            row[1:] = (home * row[1:]).to_tuple()
        grid, res, origin = slam.map()
        if low is not None:
            # On the map's own cells and in its frame, by the poses it was built from.
            layer = low.grid(slam.trajectory(), GridMap(grid, res, origin))
        origin = (home * origin).to_tuple()
        self.slam_map = (grid, res, origin)
        if low is not None:
            self.low_map = GridMap(layer.grid, res, origin)
        if self.rec is not None:
            self.rec.map("mapping", world.time, grid, res, origin)
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)
            self.map_yaml = self.out / "map.yaml"
            write_map(str(self.map_yaml), grid, res, origin)
            if self.low_map is not None:
                write_map(str(self.low_yaml(self.map_yaml)), *self.low_map)
        res = PhaseResult("mapping", segments, cpu, truth, traj if len(traj) else est)
        res.wall_time = time.perf_counter() - wall
        res.commands = np.asarray(self.cmd_log).reshape(-1, 5)
        return res

    # ----- phase 2 -----
    def run_navigation(self) -> PhaseResult:
        cfg = self.cfg
        wall = time.perf_counter()
        low = self.low_map
        if self.map_yaml is not None:
            grid, res, origin = read_map(str(self.map_yaml))
            low_yaml = self.low_yaml(self.map_yaml)
            low = read_map(str(low_yaml)) if low_yaml.exists() else None
        elif self.slam_map is not None:
            grid, res, origin = self.slam_map
        else:
            raise ValueError("run_navigation needs a map: run_mapping first")
        world = self.make_world(cfg.seed + 1)
        nav = self.make_navigator(world, grid, res, origin, clear_static=True)
        if low is not None and cfg.low_layer:
            nav.set_low_layer(*low)
        if self.rec is not None:
            self.rec.map("navigation", 0.0, grid, res, origin)  # static: once
        amcl = Amcl(
            grid,
            res,
            origin,
            config=AMCL_CONFIG,
            min_particles=cfg.amcl_min_particles,
            max_particles=cfg.amcl_max_particles,
            seed=cfg.seed,
        )
        home = Pose2(*world.home)
        amcl.set_initial_pose(home, np.diag([0.05**2, 0.05**2, 0.03**2]))
        cpu = dict.fromkeys(MODULES, 0.0)
        covariance = []  # per AMCL update: t, var x, var y, cov xy (its estimate's)
        # map <- odom correction, refreshed at each AMCL update (as ROS amcl's tf).
        tf = {"map_odom": home * Pose2(*world.odom_pose).inverse()}

        def locate(state):
            # The pose `update` (which `drive` calls first in each tick) steered by.
            return tf["pose"]

        def update(state, scan, seg, views):
            t = time.process_time()
            odom = state.odom_pose
            if amcl.update(odom, scan):
                est, cov = amcl.estimate()
                covariance.append((state.time, cov[0, 0], cov[1, 1], cov[0, 1]))
                tf["map_odom"] = Pose2(*est) * Pose2(*odom).inverse()
                seg._ovl.append(amcl.overlap_ratio(state.true_pose, 0.5))
                if self.rec is not None:
                    self.rec.particles(
                        "navigation",
                        state.time,
                        np.column_stack([amcl.particles(), amcl.weights()]),
                    )
            cpu["amcl"] += time.process_time() - t
            p = tf["pose"] = (tf["map_odom"] * state.odom_pose).to_tuple()
            tp = state.true_pose
            seg._err.append(math.hypot(p[0] - tp[0], p[1] - tp[1]))

        segments, truth, est = self.drive(
            world, "navigation", locate, update, nav, self.goals(world), cpu
        )
        res = PhaseResult("navigation", segments, cpu, truth, est)
        res.wall_time = time.perf_counter() - wall
        res.commands = np.asarray(self.cmd_log).reshape(-1, 5)
        res.covariance = np.asarray(covariance, dtype=float).reshape(-1, 4)
        self.final_particles = amcl.particles()
        return res

    def run(self) -> tuple[PhaseResult, PhaseResult | None]:
        mapping = self.run_mapping()
        nav = self.run_navigation() if self.cfg.navigate else None
        return mapping, nav
