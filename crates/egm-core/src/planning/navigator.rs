//! The navigation loop of one robot (issue 17), as move_base / nav2 run it: per control
//! period the costmap takes the period's scans, the global plan is kept, trimmed or
//! replanned, DWA follows it and the recovery behaviours take over when it is stuck.
//! One [`NavigatorConfig`] holds every tuning constant, so a mission can set and sweep
//! them.
//!
//! A period, [`Navigator::step`]:
//! 1. costmap: the merged scan marks and clears source 0; the cameras' own band source 2
//!    (when a LiDAR fed the merged scan, else it is the same scan); the full-view camera
//!    scan frees saved-map cells it sees empty from `static_clear_from` out; the low band
//!    marks source 1, clearing only from `low_clear_from` out.
//! 2. plan: replan when there is no path, when it ends short of the goal (someone stands
//!    on it), every `replan_period`, or when the path ahead (from its pose nearest the
//!    robot) is blocked. A goal in lethal or inscribed space is planned to the nearest free
//!    cell within `planner.goal_tolerance`. When no plan is found the last path is kept up
//!    to `blocked_stop_short` before its blockage ([`first_blocked`]) and the robot waits
//!    there, replanning every period.
//! 3. control: DWA follows the path; its goal tolerance is `occupied_goal_approach` while
//!    the path ends short of the goal (drive up to the free edge), else the configured one.
//! 4. goal policy: DWA at the end of a path that ends short of the goal means waiting for
//!    whoever stands there (the scan obstacles are forgotten every
//!    `occupied_goal_clear_period`, in case they are a ghost) unless the robot is within
//!    `goal_tolerance − goal_margin` of the goal by its estimate: then the goal is reached.
//! 5. recovery: no valid trajectory or no progress starts the behaviours; a robot that
//!    stops making progress within that same distance of the goal has reached it (as near
//!    as the local planner gets beside a waiting walker) instead of recovering.

use super::costmap::{Costmap, CostmapConfig};
use super::dwa::{Dwa, DwaConfig, DwaStatus};
use super::global::{first_blocked, GlobalPlanner, GlobalPlannerConfig};
use super::near_field::{NearField, NearFieldConfig};
use super::recovery::{Recovery, RecoveryBehavior, RecoveryConfig, RecoveryOutput};
use crate::check;
use crate::cpu_time::ThreadClock;
use crate::error::{EgmError, Result};
use crate::fusion::FusedViews;
use crate::geometry::Pose2;
use crate::grid::OccupancyMap;
use crate::scan::LaserScan;
use serde::{Deserialize, Serialize};

/// The costmap observation source of the cameras' low band.
const LOW_SOURCE: usize = 1;

/// Every setting of the navigation loop (the mission's values by default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NavigatorConfig {
    pub costmap: CostmapConfig,
    /// The global planner; its `goal_tolerance` (m, navfn's `default_tolerance` 1.0) is how
    /// far from an occupied goal the plan may end.
    pub planner: GlobalPlannerConfig,
    /// The local planner; its `xy_goal_tolerance` is the approach to a free goal.
    pub dwa: DwaConfig,
    pub recovery: RecoveryConfig,
    /// Replan at least this often (s) even if the path is not blocked (3.0).
    pub replan_period: f64,
    /// A goal counts as reached when the true position is this close (m) (0.3): the
    /// navigator, which knows only its estimate, stops early only within `goal_tolerance −
    /// goal_margin`.
    pub goal_tolerance: f64,
    /// Room (m) for the estimate's error, about 0.1 m (else the truth often lies just
    /// outside the tolerance) (0.1).
    pub goal_margin: f64,
    /// DWA's goal tolerance (m) while the path ends short of the goal: it drives to within
    /// this of the free edge, not its usual tolerance, which stops it up to 0.15 m farther
    /// out (0.05).
    pub occupied_goal_approach: f64,
    /// Waiting at an occupied goal, forget the scan obstacles this often (s) (4.0).
    pub occupied_goal_clear_period: f64,
    /// No plan to the goal: keep the last path up to this far (m, along it) before its
    /// blockage (0.3).
    pub blocked_stop_short: f64,
    /// DWA's obstacle points: the merged scan's returns within this range (m) (3.0).
    pub dwa_scan_range: f64,
    /// The low band's rays clear the costmap only beyond this (m) (1.3): the cameras (1.0 m
    /// high, tilted 20° down, ±22.5° vertical view) see the floor from 1.3 m out, so nearer
    /// than that they cannot tell that a lamp base they saw is gone.
    pub low_clear_from: f64,
    /// The full-view camera scan frees saved-map cells it sees empty beyond this (m) (3.1):
    /// the cameras' top row (2.3° up) has 1.1 m in view from 2.75 m out at 24° off the
    /// axis, plus 0.2 m from base_link. `None` = the static layer is never cleared (it is the
    /// true world, or clearing is off).
    pub static_clear_from: Option<f64>,
    /// ... freeing only cells this far (m) from every return of that scan (0.15): AMCL's
    /// error is about 5 cm, and a pose that far off would free a wall's edge cells.
    pub static_clear_margin: f64,
    /// The cameras' rays clear the costmap only beyond this (m) (1.3): nearer, their view
    /// (1.0 m high, tilted 20° down, ±22.5° vertical, 0.3 m minimum depth) misses the lower
    /// part of the band, so a camera that no longer sees a chair seat or a person's torso
    /// beside the robot must not erase it. Applies to the cameras' own source, and to the
    /// merged scan when no LiDAR feeds it (the cameras-only setup).
    pub camera_clear_from: f64,
    /// ... and what the cameras marked and have not seen again for this long (s) is
    /// forgotten (4.0): the near-field memory, which otherwise keeps a walker's trail
    /// beside the robot until the cameras look at it from `camera_clear_from` out. `None` =
    /// the marks stay until a ray clears them.
    pub camera_memory: Option<f64>,
    /// The cameras' returns near the robot kept in the odometry frame for DWA's clearance
    /// check, while the camera looks over them (see [`super::near_field`]); used when
    /// its `memory` is set (off by default) and [`Navigator::step`] is given the odometry.
    pub near_field: NearFieldConfig,
}

impl Default for NavigatorConfig {
    fn default() -> Self {
        NavigatorConfig {
            costmap: CostmapConfig::default(),
            planner: GlobalPlannerConfig {
                goal_tolerance: 1.0,
                ..GlobalPlannerConfig::default()
            },
            dwa: DwaConfig::default(),
            recovery: RecoveryConfig::default(),
            replan_period: 3.0,
            goal_tolerance: 0.3,
            goal_margin: 0.1,
            occupied_goal_approach: 0.05,
            occupied_goal_clear_period: 4.0,
            blocked_stop_short: 0.3,
            dwa_scan_range: 3.0,
            low_clear_from: 1.3,
            static_clear_from: Some(3.1),
            static_clear_margin: 0.15,
            camera_clear_from: 1.3,
            camera_memory: Some(4.0),
            near_field: NearFieldConfig::default(),
        }
    }
}

impl NavigatorConfig {
    /// Checks every field (the parts' own checks included); errors name the field.
    pub fn validate(&self) -> Result<()> {
        self.costmap.validate()?;
        self.dwa.validate()?;
        self.recovery.validate()?;
        GlobalPlanner::new(self.planner.clone())?;
        check::positive("replan_period", self.replan_period)?;
        check::positive("goal_tolerance", self.goal_tolerance)?;
        check::non_negative("goal_margin", self.goal_margin)?;
        check::positive("occupied_goal_approach", self.occupied_goal_approach)?;
        check::positive(
            "occupied_goal_clear_period",
            self.occupied_goal_clear_period,
        )?;
        check::non_negative("blocked_stop_short", self.blocked_stop_short)?;
        check::positive("dwa_scan_range", self.dwa_scan_range)?;
        check::non_negative("low_clear_from", self.low_clear_from)?;
        if let Some(v) = self.static_clear_from {
            check::positive("static_clear_from", v)?;
        }
        check::non_negative("static_clear_margin", self.static_clear_margin)?;
        check::non_negative("camera_clear_from", self.camera_clear_from)?;
        if let Some(v) = self.camera_memory {
            check::non_negative("camera_memory", v)?;
        }
        self.near_field.validate()?;
        Ok(())
    }
}

/// The period's scans, all in base_link and taken at the pose given to
/// [`Navigator::step`] (see [`crate::fusion::FusedViews`]).
#[derive(Debug, Clone, Copy)]
pub struct NavScans<'a> {
    /// The merged 360° scan: costmap source 0 and DWA's obstacle points.
    pub main: &'a LaserScan,
    /// The cameras' main band alone, costmap source 2; `None` without cameras or when
    /// `main` is this scan (no LiDAR).
    pub cameras: Option<&'a LaserScan>,
    /// The cameras' low band minus what `main` sees, costmap source 1.
    pub low: Option<&'a LaserScan>,
    /// The camera scan masked to the bearings where the image spans the robot's height:
    /// frees saved-map cells (with `static_clear_from`).
    pub full_view: Option<&'a LaserScan>,
    /// `main` holds only the cameras' returns (no LiDAR): it clears as a camera does
    /// (`camera_clear_from`, `camera_memory`).
    pub main_from_cameras: bool,
}

impl<'a> NavScans<'a> {
    /// The named views of a [`crate::fusion::FusionViews`] merge; the cameras' band is a source of its own
    /// only when a LiDAR fed the merged scan (else it is that scan).
    pub fn from_views(views: &'a FusedViews) -> Self {
        NavScans {
            main: views.full(),
            cameras: views.cameras().filter(|_| views.has_lidar()),
            low: views.low(),
            full_view: views.full_view(),
            main_from_cameras: !views.has_lidar() && views.cameras().is_some(),
        }
    }

    /// Only a merged scan.
    pub fn main(main: &'a LaserScan) -> Self {
        NavScans {
            main,
            cameras: None,
            low: None,
            full_view: None,
            main_from_cameras: false,
        }
    }
}

/// What the navigator is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NavStatus {
    /// No goal set.
    Idle,
    /// Following the path.
    Moving,
    /// No valid trajectory (or no path) this period: standing.
    Blocked,
    /// At the free edge of whoever stands on the goal or in the way: waiting.
    Waiting,
    /// A recovery behaviour is driving.
    Recovering(RecoveryBehavior),
    /// The goal is reached (until the next [`Navigator::set_goal`]).
    GoalReached,
    /// Every recovery behaviour was tried without progress: the goal is given up.
    Exhausted,
}

impl NavStatus {
    /// The goal is over (reached or given up).
    pub fn is_final(&self) -> bool {
        matches!(self, NavStatus::GoalReached | NavStatus::Exhausted)
    }
}

/// One period's answer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NavCommand {
    /// Linear velocity, m/s.
    pub v: f64,
    /// Angular velocity, rad/s.
    pub w: f64,
    pub status: NavStatus,
}

/// Counts of the current goal.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct NavStats {
    /// Plans made.
    pub replans: usize,
    /// Recovery behaviours started.
    pub recoveries: usize,
    /// Saved-map cells the cameras saw free.
    pub static_freed: usize,
}

/// CPU time (s, this thread's) spent per part since the navigator was built.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct NavCpu {
    /// Costmap updates from the scans.
    pub costmap: f64,
    /// Global planning and the path checks.
    pub planning: f64,
    /// DWA (with its obstacle points), the goal policy and the recovery behaviours.
    pub control: f64,
}

/// The navigator: costmap, global planner, DWA, recovery and the goal policy.
#[derive(Debug, Clone)]
pub struct Navigator {
    config: NavigatorConfig,
    costmap: Costmap,
    planner: GlobalPlanner,
    dwa: Dwa,
    recovery: Recovery,
    goal: Option<(f64, f64)>,
    path: Option<Vec<Pose2>>,
    last_plan: f64,
    /// DWA's goal tolerance now (switched between the free and the occupied approach).
    approach: f64,
    recovering: bool,
    wait_since: Option<f64>,
    done: Option<NavStatus>,
    stats: NavStats,
    cpu: NavCpu,
    points: Vec<(f64, f64)>,
    /// The near-field memories of the cameras' band and of their low band.
    near: [NearField; 2],
}

impl Navigator {
    /// A navigator on `map` (the costmap's static layer).
    pub fn new(map: &OccupancyMap, config: NavigatorConfig) -> Result<Self> {
        config.validate()?;
        let costmap = Costmap::from_map(map, config.costmap.clone())?;
        Self::with_costmap(costmap, config)
    }

    /// A navigator on a costmap built elsewhere (its config replaces `config.costmap`).
    pub fn with_costmap(costmap: Costmap, mut config: NavigatorConfig) -> Result<Self> {
        config.costmap = costmap.config().clone();
        config.validate()?;
        Ok(Navigator {
            near: [
                NearField::new(config.near_field.clone())?,
                NearField::new(config.near_field.clone())?,
            ],
            planner: GlobalPlanner::new(config.planner.clone())?,
            dwa: Dwa::new(config.dwa.clone())?,
            recovery: Recovery::new(config.recovery.clone())?,
            approach: config.dwa.xy_goal_tolerance,
            costmap,
            config,
            goal: None,
            path: None,
            last_plan: f64::NEG_INFINITY,
            recovering: false,
            wait_since: None,
            done: None,
            stats: NavStats::default(),
            cpu: NavCpu::default(),
            points: Vec::new(),
        })
    }

    /// Lays a saved map's low layer on the costmap ([`Costmap::set_low_layer`]); with
    /// `static_clear_from` set, the low band frees its cells where it sees whole cells of
    /// floor free from `low_clear_from` out ([`Costmap::clear_low`], margin
    /// `static_clear_margin`). Returns the number of cells laid.
    pub fn set_low_layer(&mut self, low: &OccupancyMap) -> Result<usize> {
        self.costmap.set_low_layer(low)
    }

    pub fn config(&self) -> &NavigatorConfig {
        &self.config
    }

    pub fn costmap(&self) -> &Costmap {
        &self.costmap
    }

    /// The path being followed (map), empty when there is none.
    pub fn path(&self) -> &[Pose2] {
        self.path.as_deref().unwrap_or(&[])
    }

    /// The goal's counts (reset by [`Self::set_goal`]).
    pub fn stats(&self) -> NavStats {
        self.stats
    }

    pub fn cpu(&self) -> NavCpu {
        self.cpu
    }

    pub fn goal(&self) -> Option<(f64, f64)> {
        self.goal
    }

    /// A new goal position (map; waypoints have no heading): forgets the path, the goal
    /// latch and the recovery state, and the counts. DWA's approach setting is kept.
    pub fn set_goal(&mut self, x: f64, y: f64) -> Result<()> {
        if !(x.is_finite() && y.is_finite()) {
            return Err(EgmError::invalid(
                "goal",
                format!("({x}, {y})"),
                "must be finite",
            ));
        }
        self.goal = Some((x, y));
        self.path = None;
        self.last_plan = f64::NEG_INFINITY;
        self.dwa.reset();
        self.recovery.reset();
        self.recovering = false;
        self.wait_since = None;
        self.done = None;
        self.stats = NavStats::default();
        Ok(())
    }

    /// The near-field memory's cells (cameras' band, then low band) as map points, for a
    /// robot at `pose` (map) and `odom` (odom): what DWA checked beside the scan at the
    /// last step when given that step's poses (cells seen at `now` are in the scan).
    pub fn near_field_points(&self, pose: &Pose2, odom: &Pose2, now: f64) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        for memory in &self.near {
            memory.points_in(pose, odom, now, &mut out);
        }
        out
    }

    /// One control period at time `now` (s): `pose` is base_link in map (the estimate),
    /// `odom` base_link in odom (the odometry, for the near-field memory; `None` = no
    /// memory), `velocity` the base's (v, ω), `scans` the period's scans taken at `pose`.
    pub fn step(
        &mut self,
        pose: &Pose2,
        odom: Option<&Pose2>,
        velocity: (f64, f64),
        scans: &NavScans<'_>,
        now: f64,
    ) -> Result<NavCommand> {
        if !(pose.is_finite() && now.is_finite() && odom.is_none_or(|o| o.is_finite())) {
            return Err(EgmError::invalid(
                "navigator input",
                format!("pose {pose:?}, odom {odom:?}, now {now}"),
                "must be finite",
            ));
        }
        if !(velocity.0.is_finite() && velocity.1.is_finite()) {
            return Err(EgmError::invalid(
                "velocity",
                format!("{velocity:?}"),
                "must be finite",
            ));
        }
        let stop = |status| NavCommand {
            v: 0.0,
            w: 0.0,
            status,
        };
        let Some(goal) = self.goal else {
            return Ok(stop(NavStatus::Idle));
        };
        if let Some(done) = self.done {
            return Ok(stop(done));
        }
        let clock = ThreadClock::start();
        self.update_costmap(pose, scans, now)?;
        self.update_near_field(odom, scans, now);
        let t1 = clock.elapsed();
        self.update_plan(pose, goal, now)?;
        let t2 = clock.elapsed();
        let cmd = self.control(pose, odom, velocity, scans.main, goal, now);
        let t3 = clock.elapsed();
        self.cpu.costmap += t1;
        self.cpu.planning += t2 - t1;
        self.cpu.control += t3 - t2;
        cmd
    }

    fn update_costmap(&mut self, pose: &Pose2, scans: &NavScans<'_>, now: f64) -> Result<()> {
        let base = Pose2::IDENTITY;
        let cfg = &self.config;
        let cm = &mut self.costmap;
        cm.set_clock(now)?;
        let main_from = if scans.main_from_cameras {
            cfg.camera_clear_from
        } else {
            0.0
        };
        cm.update_obstacles_from(0, scans.main, pose, &base, main_from)?;
        if let Some(cams) = scans.cameras {
            cm.update_obstacles_from(2, cams, pose, &base, cfg.camera_clear_from)?;
        }
        if let Some(age) = cfg.camera_memory {
            if scans.cameras.is_some() {
                cm.expire(2, age)?;
            }
            if scans.main_from_cameras {
                cm.expire(0, age)?;
            }
        }
        if let (Some(full), Some(from)) = (scans.full_view, self.config.static_clear_from) {
            self.stats.static_freed +=
                cm.clear_static(full, pose, &base, from, self.config.static_clear_margin)?;
        }
        if let Some(low) = scans.low {
            cm.update_obstacles_from(LOW_SOURCE, low, pose, &base, cfg.low_clear_from)?;
            if cfg.static_clear_from.is_some() {
                self.stats.static_freed += cm.clear_low(
                    low,
                    pose,
                    &base,
                    cfg.low_clear_from,
                    cfg.static_clear_margin,
                )?;
            }
        }
        Ok(())
    }

    fn update_near_field(&mut self, odom: Option<&Pose2>, scans: &NavScans<'_>, now: f64) {
        let Some(odom) = odom else {
            self.clear_near_field();
            return;
        };
        let band = scans
            .cameras
            .or(Some(scans.main).filter(|_| scans.main_from_cameras));
        for (memory, scan) in self.near.iter_mut().zip([band, scans.low]) {
            match scan {
                Some(scan) => memory.update(odom, scan, now),
                None => memory.clear(),
            }
        }
    }

    fn clear_near_field(&mut self) {
        self.near.iter_mut().for_each(NearField::clear);
    }

    /// The path ends short of the goal: someone stands on it or in the way.
    fn ends_short(&self, goal: (f64, f64)) -> bool {
        self.path
            .as_ref()
            .and_then(|p| p.last())
            .is_some_and(|e| (e.x - goal.0).hypot(e.y - goal.1) > 1e-6)
    }

    fn update_plan(&mut self, pose: &Pose2, goal: (f64, f64), now: f64) -> Result<()> {
        let mut need = self.path.is_none()
            || self.ends_short(goal)
            || now - self.last_plan >= self.config.replan_period;
        if !need {
            if let Some(path) = self.path.as_mut() {
                // From the pose nearest the robot on (the first of equals).
                let mut k = 0;
                let mut best = f64::INFINITY;
                for (i, p) in path.iter().enumerate() {
                    let d = (p.x - pose.x).hypot(p.y - pose.y);
                    if d < best {
                        best = d;
                        k = i;
                    }
                }
                path.drain(..k);
                need = first_blocked(&self.costmap, path, 0).is_some();
            }
        }
        if !need {
            return Ok(());
        }
        let target = Pose2::new(goal.0, goal.1, (goal.1 - pose.y).atan2(goal.0 - pose.x));
        match self.planner.plan(&self.costmap, pose, &target) {
            Ok(plan) => {
                self.path = Some(plan.poses);
                self.stats.replans += 1;
            }
            // The goal is cut off (a person in a passage): keep the last path up to just
            // before the blockage and wait there, replanning every period, rather than
            // stop dead and spin.
            Err(_) => {
                if let Some(path) = self.path.take() {
                    self.path = free_prefix(&self.costmap, path, self.config.blocked_stop_short);
                }
            }
        }
        self.last_plan = now;
        Ok(())
    }

    fn control(
        &mut self,
        pose: &Pose2,
        odom: Option<&Pose2>,
        velocity: (f64, f64),
        main: &LaserScan,
        goal: (f64, f64),
        now: f64,
    ) -> Result<NavCommand> {
        let ends_short = self.ends_short(goal);
        let (mut v, mut w, status) = match self.path.as_deref() {
            Some(path) if !path.is_empty() => {
                let approach = if ends_short {
                    self.config.occupied_goal_approach
                } else {
                    self.config.dwa.xy_goal_tolerance
                };
                if approach != self.approach {
                    let mut cfg = self.dwa.config.clone();
                    cfg.xy_goal_tolerance = approach;
                    self.dwa.reconfigure(cfg)?;
                    self.dwa.reset(); // releases a goal latched with the old tolerance
                    self.approach = approach;
                }
                scan_points(pose, main, self.config.dwa_scan_range, &mut self.points);
                if let Some(odom) = odom {
                    for memory in &self.near {
                        memory.points_in(pose, odom, now, &mut self.points);
                    }
                }
                let cmd = self
                    .dwa
                    .step(&self.costmap, pose, velocity, path, &self.points)?;
                (cmd.v, cmd.w, cmd.status)
            }
            _ => (0.0, 0.0, DwaStatus::NoValidTrajectory),
        };
        let cfg = &self.config;
        // Within the goal tolerance by the estimate, with room for its error.
        let near_goal =
            (pose.x - goal.0).hypot(pose.y - goal.1) <= cfg.goal_tolerance - cfg.goal_margin;
        let mut nav = match status {
            DwaStatus::Moving => NavStatus::Moving,
            DwaStatus::NoValidTrajectory => NavStatus::Blocked,
            DwaStatus::GoalReached => NavStatus::Waiting,
        };
        if status == DwaStatus::GoalReached && (!ends_short || near_goal) {
            // At a free goal; or as close as whoever stands on it allows, well within the
            // goal tolerance (waiting would make a person who waits for the robot wait for
            // ever).
            return Ok(self.finish(NavStatus::GoalReached));
        }
        if status == DwaStatus::GoalReached {
            // Wait for them to leave (the caller's timeout bounds it; recovery stays idle,
            // this is no fault), and forget the scan obstacles now and then in case it is
            // a ghost.
            (v, w) = (0.0, 0.0);
            let since = *self.wait_since.get_or_insert(now);
            if now - since >= cfg.occupied_goal_clear_period {
                self.costmap.clear_obstacles();
                self.clear_near_field();
                self.wait_since = Some(now);
            }
        } else {
            self.wait_since = None;
        }
        match self.recovery.update(now, pose, status, &mut self.costmap)? {
            RecoveryOutput::Command {
                v: rv,
                w: rw,
                behavior,
            } => {
                if !self.recovering && near_goal {
                    // No progress for the recovery's timeout within the goal tolerance by the
                    // estimate: as near as the local planner gets (a walker waiting beside
                    // the goal). The robot stands: reached.
                    return Ok(self.finish(NavStatus::GoalReached));
                }
                (v, w) = (rv, rw);
                if !self.recovering {
                    self.stats.recoveries += 1;
                }
                self.recovering = true;
                nav = NavStatus::Recovering(behavior);
            }
            RecoveryOutput::Finished(behavior) => {
                if !self.recovering {
                    // Started and finished in this period (a clear; a back-up with no room
                    // behind): no command, but a behaviour ran.
                    self.stats.recoveries += 1;
                }
                // The clear-costmap recovery is for ghosts: it empties the near field too
                // (kept through it, people's trails boxed the robot in: 14 goals lost in
                // 30 runs).
                if behavior == RecoveryBehavior::ClearCostmap {
                    self.clear_near_field();
                }
                self.path = None;
                self.recovering = false;
            }
            RecoveryOutput::Exhausted => return Ok(self.finish(NavStatus::Exhausted)),
            RecoveryOutput::Idle => self.recovering = false,
        }
        Ok(NavCommand { v, w, status: nav })
    }

    fn finish(&mut self, status: NavStatus) -> NavCommand {
        self.done = Some(status);
        NavCommand {
            v: 0.0,
            w: 0.0,
            status,
        }
    }
}

/// The finite returns of `scan` (base_link, taken at `pose`) nearer than `max_range`, as map
/// points, into `out`.
pub fn scan_points(pose: &Pose2, scan: &LaserScan, max_range: f64, out: &mut Vec<(f64, f64)>) {
    out.clear();
    let (amin, inc) = (scan.angle_min as f64, scan.angle_increment as f64);
    for (i, &r) in scan.ranges.iter().enumerate() {
        if r.is_finite() && (r as f64) < max_range {
            let a = amin + inc * i as f64 + pose.theta;
            let r = r as f64;
            out.push((pose.x + r * a.cos(), pose.y + r * a.sin()));
        }
    }
}

/// `path` up to `stop_short` (m, along it) before its first blocked pose
/// ([`first_blocked`]); the whole path when nothing blocks it, `None` when fewer than two
/// poses remain.
pub fn free_prefix(cm: &Costmap, mut path: Vec<Pose2>, stop_short: f64) -> Option<Vec<Pose2>> {
    let Some(k) = first_blocked(cm, &path, 0) else {
        return Some(path);
    };
    // Distance along the path of each pose up to the blocked one.
    let mut along = Vec::with_capacity(k + 1);
    let mut s = 0.0;
    along.push(s);
    for w in path[..=k].windows(2) {
        s += (w[1].x - w[0].x).hypot(w[1].y - w[0].y);
        along.push(s);
    }
    let limit = s - stop_short;
    let keep = along.iter().take_while(|&&a| a <= limit).count();
    if keep < 2 {
        return None;
    }
    path.truncate(keep);
    Some(path)
}
