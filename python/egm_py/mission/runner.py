"""The mission runner: phase 1 (mapping) and phase 2 (navigation), both driven by one
control loop (`Mission._drive`)."""

from __future__ import annotations

import math
import re
import time
from pathlib import Path

import numpy as np

from egm_py import LaserScan, Slam, read_map
from egm_py.mission.config import MissionConfig
from egm_py.mission.metrics import MODULES, PhaseResult, Segment, SegmentContact
from egm_py.mission.reference import path_length, shortest_paths
from egm_py.mission.sensors import Fusion
from egm_py.nav import Amcl, Costmap, Dwa, Recovery, path_blocked, plan
from egm_py.sim import World, scenario_path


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


def scan_points(pose, scan: LaserScan, max_range: float) -> np.ndarray:
    """Finite returns of `scan` (in base_link, the robot at `pose`) within `max_range` as
    map points (M, 2)."""
    a, ranges = scan.angles(), scan.ranges
    ok = np.isfinite(ranges) & (ranges < max_range)
    r = ranges[ok].astype(np.float64)
    a = a[ok] + pose[2]
    return np.column_stack([pose[0] + r * np.cos(a), pose[1] + r * np.sin(a)])


def free_prefix(costmap, path: np.ndarray, stop_short: float) -> np.ndarray | None:
    """`path` up to `stop_short` (m, along it) before its first pose in lethal or inscribed
    space (unknown counts as free, as for the planner; inscribed poses at its start, where
    the robot escapes the margin it stands in, do not count); None when that leaves
    nothing."""
    costs = [costmap.cost_at(x, y) for x, y, _ in path]
    lead = next((i for i, c in enumerate(costs) if c != 253), len(costs))
    k = next(
        (i for i, c in enumerate(costs) if i >= lead and (c is None or 253 <= c < 255)),
        None,
    )
    if k is None:
        return path
    along = np.r_[0.0, np.cumsum(np.hypot(*np.diff(path[: k + 1, :2], axis=0).T))]
    keep = int(np.searchsorted(along, along[-1] - stop_short, side="right"))
    return path[:keep] if keep >= 2 else None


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

    def _dwa(self, robot_radius: float) -> Dwa:
        return Dwa(
            {
                "max_vel_x": self.cfg.max_speed,
                "acc_lim_x": 1.0,  # the simulated base's limits
                "acc_lim_theta": 2.0,
                "max_vel_theta": 1.0,
                "sim_period": self.dt,
                "xy_goal_tolerance": min(0.15, self.cfg.goal_tolerance),
                "yaw_goal_tolerance": math.pi,  # waypoints have no heading
                # The raw scan check: keep 4 cm beyond the footprint; a robot found
                # inside that margin (a localization jump beside a corner) may drive
                # out of it, never nearer than 1 cm (the mask's cells).
                "robot_radius": robot_radius + 0.04,
                "footprint_radius": robot_radius + 0.01,
                # Turn on the spot onto a path that starts behind or beside the robot
                # (after a waypoint, a wait or a recovery) instead of driving a loop.
                "rotate_to_path": math.pi / 4,
            }
        )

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
        self,
        world: World,
        phase: str,
        locate,
        update_filter,
        costmap,
        goals,
        cpu,
        estimate=None,
        clear_static: bool = False,
    ):
        """Drives through `goals`; `locate()` gives the pose the robot steers by,
        `update_filter(odom, scan, now)` runs SLAM or AMCL (and records errors), `estimate()`
        the filter's pose for the logs (default: `locate`). `clear_static`: the costmap's
        static layer is a saved map, which the cameras may correct (`static_clear_from`)."""
        estimate = estimate or locate
        cfg = self.cfg
        clear_static = clear_static and cfg.static_clear_from is not None
        r_robot = world.robot_size[0]
        fusion = Fusion(self._band(world), cfg.camera_range, cfg.low_band, cfg.low_range)
        dwa = self._dwa(r_robot)
        recovery = Recovery({"progress_timeout": 8.0, "footprint_radius": r_robot + 0.02})
        # A person standing on the waypoint makes the goal cell inscribed: plan to the free
        # cell nearest the goal within this distance (m; navfn's default_tolerance) and wait
        # there, replanning every tick, until the goal is free. The segment still needs the
        # goal itself.
        occupied_goal_tolerance = 1.0
        occupied_goal_clear_period = 4.0
        # ... and counts as reached only this much (m) inside the goal tolerance by the
        # estimate, which may be ~0.1 m off (else the truth often lies just outside).
        occupied_goal_margin = 0.1
        # ... and DWA drives to within this (m) of the path's end (the free edge), not
        # within its usual goal tolerance, which stops it up to 0.15 m further out.
        occupied_goal_approach = 0.05
        free_goal_approach = dwa.config()["xy_goal_tolerance"]
        blocked_stop_short = 0.3
        segments: list[Segment] = []
        reference = shortest_paths(world, goals)
        truth_log, est_log, self.cmd_log = [], [], []
        prev_odom = world.odom_pose
        prev_name = "home"
        vel = (0.0, 0.0)
        dwa_approach = free_goal_approach
        for gi, goal in enumerate(goals):
            seg = Segment(phase, gi, f"{prev_name}→P{gi}", goal)
            seg.shortest, seg._reference = path_length(reference[gi]), reference[gi]
            prev_name = f"P{gi}"
            t_start = world.time
            contacts0 = len(world.contacts)
            n_cmd0 = len(self.cmd_log)
            path = None
            last_plan = -math.inf
            dwa.reset()
            recovery.reset()
            rec_active = False
            wait_since = None  # waiting next to an occupied goal since (s)
            while True:
                now = world.time
                t0 = time.process_time()
                fusion.odometry(now, world.odom_pose)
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
                costmap.update_scan(scan, pose)
                cams = fusion.merge_cameras(now)
                if cams is not None and fusion.has_lidar:  # else the merged scan is this
                    costmap.update_scan(cams, pose, source=2)
                if cams is not None and clear_static:
                    seg.static_freed += costmap.clear_static(
                        fusion.full_view(cams),
                        pose,
                        cfg.static_clear_from,
                        cfg.static_clear_margin,
                    )
                low = fusion.merge_low(now, scan)
                if low is not None:
                    costmap.update_scan(low, pose, source=1, clear_from=cfg.low_clear_from)
                gpose = (goal[0], goal[1], math.atan2(goal[1] - pose[1], goal[0] - pose[0]))
                short = path is not None and math.dist(path[-1, :2], goal) > 1e-6
                need = path is None or short or now - last_plan >= cfg.replan_period
                if not need:
                    k = int(np.argmin(np.hypot(path[:, 0] - pose[0], path[:, 1] - pose[1])))
                    path = path[k:]
                    need = path_blocked(costmap, path)
                if need:
                    try:
                        path = plan(
                            costmap, pose, gpose, "astar", goal_tolerance=occupied_goal_tolerance
                        )
                        seg.replans += 1
                    except ValueError:
                        # The goal is cut off (a person in a passage): keep the last path up
                        # to just before the blockage and wait there, replanning every tick,
                        # rather than stop dead and spin (the waiting below).
                        if path is not None:
                            path = free_prefix(costmap, path, blocked_stop_short)
                    last_plan = now
                t3 = time.process_time()
                cpu["planning"] += t3 - t2
                # The plan ends short of the goal: someone stands on it or in the way.
                ends_short = (
                    path is not None and len(path) > 0 and math.dist(path[-1, :2], goal) > 1e-6
                )
                if path is not None and len(path) > 0:
                    approach = occupied_goal_approach if ends_short else free_goal_approach
                    if approach != dwa_approach:
                        dwa.reconfigure({"xy_goal_tolerance": approach})
                        dwa.reset()  # releases a goal latched with the old tolerance
                        dwa_approach = approach
                    pts = scan_points(pose, scan, cfg.dwa_scan_range)
                    v, w, status = dwa.step(costmap, pose, vel, path, pts)
                else:
                    v, w, status = 0.0, 0.0, "no_valid_trajectory"
                t4 = time.process_time()
                cpu["dwa"] += t4 - t3
                # Within the goal tolerance by the estimate, with room for its error.
                near_goal = math.dist(pose[:2], goal) <= cfg.goal_tolerance - occupied_goal_margin
                if status == "goal_reached" and ends_short and near_goal:
                    # Someone stands on the goal and the robot is as close as they allow,
                    # well within the goal tolerance: the waypoint is reached (waiting would
                    # make a person who waits for the robot wait for ever).
                    seg.end = "goal_reached"
                    break
                if status == "goal_reached" and ends_short:
                    # At the edge of whoever stands on the goal or in the way (the path ends
                    # short of the goal): wait for them to leave (the
                    # segment timeout bounds it; recovery stays idle, this is no fault), and
                    # forget the scan obstacles now and then in case it is a ghost.
                    v, w = 0.0, 0.0
                    wait_since = now if wait_since is None else wait_since
                    if now - wait_since >= occupied_goal_clear_period:
                        costmap.clear_obstacles()
                        wait_since = now
                elif status == "goal_reached":
                    seg.end = "goal_reached"
                    break
                else:
                    wait_since = None
                kind, rv, rw, behavior = recovery.update(now, pose, status, costmap)
                if kind == "command" and not rec_active and near_goal:
                    # No progress for the recovery's timeout, within the goal tolerance by
                    # the estimate (with room for its error): as near as the local planner
                    # gets (a walker waiting beside the goal). The robot stands: reached.
                    seg.end = "goal_reached"
                    break
                if kind == "command":
                    v, w = rv, rw
                    if not rec_active:
                        seg.recoveries += 1
                    rec_active = True
                elif kind == "finished":
                    path, rec_active = None, False
                elif kind == "exhausted":
                    seg.end = "exhausted"  # every behaviour tried: give the goal up
                    break
                else:
                    rec_active = False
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
        return segments, np.asarray(truth_log), np.asarray(est_log)

    # ----- phase 1 -----
    def run_mapping(self) -> PhaseResult:
        cfg = self.cfg
        wall = time.perf_counter()
        world = self._world(cfg.seed)
        r_robot = world.robot_size[0]
        grid, res, origin = world.occupancy(resolution=0.05)
        costmap = Costmap(grid, res, origin, self._costmap_config(r_robot))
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
            costmap,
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
        r_robot = world.robot_size[0]
        costmap = Costmap(grid, res, origin, self._costmap_config(r_robot))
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
            world, "navigation", locate, update, costmap, self._goals(world), cpu, clear_static=True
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
