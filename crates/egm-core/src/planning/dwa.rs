//! Dynamic Window Approach local planner (Fox, Burgard & Thrun 1997), after ROS
//! dwa_local_planner: sample (v, ω) inside the window reachable within one control period
//! under the acceleration limits, simulate each sample forward for `sim_time`, drop the ones
//! that hit an obstacle (costmap or raw scan points), score the rest with the path, goal,
//! obstacle and oscillation critics, command the cheapest.

use super::costmap::{Costmap, INSCRIBED_INFLATED_OBSTACLE};
use crate::check;
use crate::error::{EgmError, Result};
use crate::geometry::{normalize_angle, Pose2};
use serde::{Deserialize, Serialize};

/// DWA parameters (dwa_local_planner names; defaults from it unless noted).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DwaConfig {
    /// Forward speed limit, m/s (0.55).
    pub max_vel_x: f64,
    /// Lowest (most negative) linear speed, m/s; 0 forbids driving backwards (0.0).
    pub min_vel_x: f64,
    /// Rotation speed limit, rad/s (1.0).
    pub max_vel_theta: f64,
    /// A sample slower than this (m/s) *and* turning slower than `min_vel_theta` is no
    /// motion and is dropped; this stops DWA creeping toward an obstacle ahead (0.1).
    pub min_vel_trans: f64,
    /// See `min_vel_trans`, rad/s. ROS' `min_rot_vel` is 0.4, which the window cannot reach
    /// from rest at 20 Hz (3.2 rad/s² · 0.05 s = 0.16); 0.1 lets the robot start turning.
    pub min_vel_theta: f64,
    /// Linear acceleration limit, m/s² (2.5).
    pub acc_lim_x: f64,
    /// Angular acceleration limit, rad/s² (3.2).
    pub acc_lim_theta: f64,
    /// Forward simulation horizon, s (1.7).
    pub sim_time: f64,
    /// Distance between simulated points, m (0.025).
    pub sim_granularity: f64,
    /// Angle between simulated points, rad (0.1).
    pub angular_sim_granularity: f64,
    /// Control period the dynamic window spans, s (1 / controller_frequency 20 Hz).
    pub sim_period: f64,
    /// Linear speed samples (dwa_local_planner 3; 8 here for finer braking).
    pub vx_samples: usize,
    /// Angular speed samples (20; 21 here so that ω = 0 is sampled).
    pub vth_samples: usize,
    /// Weight of the distances of the trajectory's end and of its heading point to the
    /// path (32; cost = ½·bias·m each, as ROS' path and alignment critics).
    pub path_distance_bias: f64,
    /// Weight of the distances of the trajectory's end and of its heading point to the
    /// local goal (24; ROS' goal and goal-front critics).
    pub goal_distance_bias: f64,
    /// Weight of the highest costmap cost along the trajectory (0.01); a robot escaping
    /// inscribed space also pays 253 per simulated point spent there.
    pub occdist_scale: f64,
    /// Look-ahead of the heading point, m (0.325); unused within twice this of the goal.
    pub forward_point_distance: f64,
    /// Distance the robot must travel before an in-place turn may reverse, m (0.05).
    pub oscillation_reset_dist: f64,
    /// Rotation after which an in-place turn may reverse, rad (0.2).
    pub oscillation_reset_angle: f64,
    /// Score added to a sample that reverses an in-place turn or the driving direction
    /// too early (ROS rejects those; a high price keeps them as a last resort).
    pub oscillation_penalty: f64,
    /// Goal position tolerance, m (0.1); once inside, the robot only turns (latched).
    pub xy_goal_tolerance: f64,
    /// Goal heading tolerance, rad (0.1).
    pub yaw_goal_tolerance: f64,
    /// Clearance kept from the raw scan points, m (about the costmap's inscribed radius).
    pub robot_radius: f64,
    /// The robot's true radius (plus a margin for the scan's noise), m: no simulated pose
    /// comes nearer to a scan point. A robot already nearer than `robot_radius` (after a
    /// localization jump, beside a corner) may drive out through that margin, and turn in
    /// place, but must end the trajectory outside it.
    pub footprint_radius: f64,
    /// The local goal is the path point this far (m) ahead of the robot along the path.
    pub local_goal_distance: f64,
    /// Rotate in place first when the path point `rotate_lookahead` ahead lies more than
    /// this (rad) off the heading, until it lies within a third of it (nav2's
    /// RotationShimController); `None` = off, as ROS' DWA. Without it a robot that stands
    /// facing away from a new path drives a loop to turn onto it.
    pub rotate_to_path: Option<f64>,
    /// See `rotate_to_path`, m (0.5).
    pub rotate_lookahead: f64,
    /// Cell size (m) of the grid on which the raw scan points are checked (0.01). A pose's
    /// clearance is read from its cell as the distance from the cell's centre to the nearest
    /// point less half the cell's diagonal, so it never exceeds the true distance and falls
    /// short of it by at most that diagonal (1.4 cm here; with the costmap's 5 cm cells, as
    /// before, the reading was up to 3.5 cm off either way).
    pub scan_mask_resolution: f64,
    /// While a scan point (or a remembered near one) lies ahead of the robot's centre within
    /// this distance (m) of the footprint (`footprint_radius`), drive no faster than
    /// `slow_speed` (nav2 collision_monitor's slowdown zone): what the sensors see that near
    /// may be the edge of something reaching into their blind ring, a person among them.
    /// `None` = off.
    pub slow_distance: Option<f64>,
    /// See `slow_distance`, m/s (0.25); the robot brakes to it at `acc_lim_x`.
    pub slow_speed: f64,
}

impl Default for DwaConfig {
    fn default() -> Self {
        DwaConfig {
            max_vel_x: 0.55,
            min_vel_x: 0.0,
            max_vel_theta: 1.0,
            min_vel_trans: 0.1,
            min_vel_theta: 0.1,
            acc_lim_x: 2.5,
            acc_lim_theta: 3.2,
            sim_time: 1.7,
            sim_granularity: 0.025,
            angular_sim_granularity: 0.1,
            sim_period: 0.05,
            vx_samples: 8,
            vth_samples: 21,
            path_distance_bias: 32.0,
            goal_distance_bias: 24.0,
            occdist_scale: 0.01,
            forward_point_distance: 0.325,
            oscillation_reset_dist: 0.05,
            oscillation_reset_angle: 0.2,
            oscillation_penalty: 1000.0,
            xy_goal_tolerance: 0.1,
            yaw_goal_tolerance: 0.1,
            robot_radius: 0.3,
            footprint_radius: 0.25,
            local_goal_distance: 2.0,
            rotate_to_path: None,
            rotate_lookahead: 0.5,
            scan_mask_resolution: 0.01,
            slow_distance: None,
            slow_speed: 0.25,
        }
    }
}

impl DwaConfig {
    pub fn validate(&self) -> Result<()> {
        check::positive("max_vel_x", self.max_vel_x)?;
        if !(self.min_vel_x.is_finite() && self.min_vel_x <= self.max_vel_x) {
            return Err(EgmError::invalid(
                "min_vel_x",
                self.min_vel_x,
                "must be finite and <= max_vel_x",
            ));
        }
        check::positive("max_vel_theta", self.max_vel_theta)?;
        check::non_negative("min_vel_trans", self.min_vel_trans)?;
        check::non_negative("min_vel_theta", self.min_vel_theta)?;
        check::positive("acc_lim_x", self.acc_lim_x)?;
        check::positive("acc_lim_theta", self.acc_lim_theta)?;
        check::positive("sim_time", self.sim_time)?;
        check::positive("sim_granularity", self.sim_granularity)?;
        check::positive("angular_sim_granularity", self.angular_sim_granularity)?;
        check::positive("sim_period", self.sim_period)?;
        if self.vx_samples == 0 {
            return Err(EgmError::invalid("vx_samples", 0, "must be >= 1"));
        }
        if self.vth_samples == 0 {
            return Err(EgmError::invalid("vth_samples", 0, "must be >= 1"));
        }
        check::non_negative("path_distance_bias", self.path_distance_bias)?;
        check::non_negative("goal_distance_bias", self.goal_distance_bias)?;
        check::non_negative("occdist_scale", self.occdist_scale)?;
        check::non_negative("forward_point_distance", self.forward_point_distance)?;
        check::non_negative("oscillation_reset_dist", self.oscillation_reset_dist)?;
        check::non_negative("oscillation_reset_angle", self.oscillation_reset_angle)?;
        check::non_negative("oscillation_penalty", self.oscillation_penalty)?;
        check::positive("xy_goal_tolerance", self.xy_goal_tolerance)?;
        check::positive("yaw_goal_tolerance", self.yaw_goal_tolerance)?;
        check::positive("robot_radius", self.robot_radius)?;
        check::positive("footprint_radius", self.footprint_radius)?;
        if self.footprint_radius > self.robot_radius {
            return Err(EgmError::invalid(
                "footprint_radius",
                self.footprint_radius,
                format!("must be <= robot_radius ({})", self.robot_radius),
            ));
        }
        check::positive("local_goal_distance", self.local_goal_distance)?;
        if let Some(a) = self.rotate_to_path {
            if !(a.is_finite() && a > 0.0 && a < std::f64::consts::PI) {
                return Err(EgmError::invalid(
                    "rotate_to_path",
                    a,
                    "must be in (0, pi) rad, or null (off)",
                ));
            }
        }
        check::positive("rotate_lookahead", self.rotate_lookahead)?;
        check::positive("scan_mask_resolution", self.scan_mask_resolution)?;
        if self.scan_mask_resolution > 0.1 {
            return Err(EgmError::invalid(
                "scan_mask_resolution",
                self.scan_mask_resolution,
                "must be <= 0.1 m (the clearance is read to within its cell's diagonal)",
            ));
        }
        if let Some(d) = self.slow_distance {
            check::non_negative("slow_distance", d)?;
        }
        check::positive("slow_speed", self.slow_speed)?;
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum DwaStatus {
    /// A valid trajectory was found and is being followed.
    Moving,
    /// Inside both goal tolerances: the command is zero.
    GoalReached,
    /// Every sample collides: the command is zero (brake), recovery should follow.
    NoValidTrajectory,
}

/// The controller's answer for one period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DwaCommand {
    /// Linear velocity, m/s.
    pub v: f64,
    /// Angular velocity, rad/s.
    pub w: f64,
    pub status: DwaStatus,
    /// Score of the chosen sample (lower is better; NaN when none).
    pub score: f64,
    /// Samples simulated / found valid.
    pub samples: usize,
    pub valid: usize,
}

/// Raw scan points on a small grid around the robot: each cell holds a lower bound of the
/// distance from any position in it to the nearest point (the distance from its centre less
/// half its diagonal), within the robot radius, so checking a simulated pose is one lookup.
#[derive(Debug, Clone, Default)]
struct ScanMask {
    x0: f64,
    y0: f64,
    res: f64,
    n: usize,
    cells: Vec<f32>,
    any: bool,
}

impl ScanMask {
    fn build(&mut self, center: &Pose2, reach: f64, res: f64, radius: f64, points: &[(f64, f64)]) {
        self.res = res;
        self.n = ((2.0 * reach) / res).ceil() as usize + 1;
        self.x0 = center.x - reach;
        self.y0 = center.y - reach;
        self.cells.clear();
        self.cells.resize(self.n * self.n, f32::INFINITY);
        self.any = false;
        // A cell counts when any position in it may lie within `radius` of a point.
        let half_diag = res * std::f64::consts::FRAC_1_SQRT_2;
        let rc = ((radius + half_diag) / res).ceil() as i64;
        let reach_r = radius + half_diag;
        let r2 = reach_r * reach_r;
        let n = self.n as i64;
        for &(px, py) in points {
            if !(px.is_finite() && py.is_finite()) {
                continue;
            }
            if (px - center.x).abs() > reach + reach_r || (py - center.y).abs() > reach + reach_r {
                continue;
            }
            let cj = ((py - self.y0) / res).floor() as i64;
            for dj in -rc..=rc {
                let j = cj + dj;
                if j < 0 || j >= n {
                    continue;
                }
                let cy = self.y0 + (j as f64 + 0.5) * res - py;
                if cy * cy > r2 {
                    continue;
                }
                // Only the columns whose centres can lie within the radius on this row.
                let half = (r2 - cy * cy).sqrt();
                let i0 = (((px - half - self.x0) / res) - 0.5).floor().max(0.0) as i64;
                let i1 = (((px + half - self.x0) / res) - 0.5)
                    .ceil()
                    .min((n - 1) as f64) as i64;
                for i in i0..=i1 {
                    // The cell centre within the radius of the point.
                    let cx = self.x0 + (i as f64 + 0.5) * res - px;
                    let d2 = cx * cx + cy * cy;
                    if d2 <= r2 {
                        let cell = &mut self.cells[(j * n + i) as usize];
                        *cell = cell.min((d2.sqrt() - half_diag).max(0.0) as f32);
                        self.any = true;
                    }
                }
            }
        }
    }

    /// Distance to the nearest scan point, m (infinite beyond the robot radius).
    #[inline]
    fn clearance(&self, x: f64, y: f64) -> f64 {
        if !self.any {
            return f64::INFINITY;
        }
        let i = ((x - self.x0) / self.res).floor();
        let j = ((y - self.y0) / self.res).floor();
        if i < 0.0 || j < 0.0 || i >= self.n as f64 || j >= self.n as f64 {
            return f64::INFINITY;
        }
        self.cells[j as usize * self.n + i as usize] as f64
    }
}

/// The local planner with its state (goal latch, oscillation flags) and buffers.
#[derive(Debug, Clone)]
pub struct Dwa {
    pub config: DwaConfig,
    mask: ScanMask,
    traj: Vec<Pose2>,
    best: Vec<Pose2>,
    latched_goal: Option<Pose2>,
    // Oscillation: sign of the last in-place turn / of the last linear velocity, and
    // where those were set.
    turn_sign: f64,
    drive_sign: f64,
    osc_anchor: Pose2,
    /// Turning in place onto the path (`rotate_to_path`).
    rotating: bool,
}

impl Dwa {
    pub fn new(config: DwaConfig) -> Result<Self> {
        config.validate()?;
        Ok(Dwa {
            config,
            mask: ScanMask::default(),
            traj: Vec::new(),
            best: Vec::new(),
            latched_goal: None,
            turn_sign: 0.0,
            drive_sign: 0.0,
            osc_anchor: Pose2::IDENTITY,
            rotating: false,
        })
    }

    /// The simulated trajectory of the last chosen command (map frame).
    pub fn last_trajectory(&self) -> &[Pose2] {
        &self.best
    }

    /// Forgets the goal latch and the oscillation flags (e.g. for a new goal).
    /// Replaces the configuration between steps (ROS' dynamic reconfigure), keeping the
    /// goal latch and oscillation memory; a bad config is an error and changes nothing.
    pub fn reconfigure(&mut self, config: DwaConfig) -> Result<()> {
        config.validate()?;
        self.config = config;
        Ok(())
    }

    pub fn reset(&mut self) {
        self.latched_goal = None;
        self.turn_sign = 0.0;
        self.drive_sign = 0.0;
        self.rotating = false;
    }

    /// One control step. `pose` is `base_link` in `map`, `(v, w)` the current velocity,
    /// `path` the global plan (its last pose is the goal), `scan_points` obstacle points in
    /// `map` seen now (may be empty; the costmap alone is then used).
    pub fn step(
        &mut self,
        cm: &Costmap,
        pose: &Pose2,
        velocity: (f64, f64),
        path: &[Pose2],
        scan_points: &[(f64, f64)],
    ) -> Result<DwaCommand> {
        if !pose.is_finite() {
            return Err(EgmError::invalid(
                "pose",
                format!("{pose:?}"),
                "must be finite",
            ));
        }
        let (v0, w0) = velocity;
        if !(v0.is_finite() && w0.is_finite()) {
            return Err(EgmError::invalid(
                "velocity",
                format!("({v0}, {w0})"),
                "must be finite",
            ));
        }
        let Some(goal) = path.last().copied() else {
            return Err(EgmError::invalid(
                "path",
                "[]",
                "needs at least one pose (the goal)",
            ));
        };
        if let Some(bad) = path.iter().find(|p| !p.is_finite()) {
            return Err(EgmError::invalid(
                "path",
                format!("{bad:?}"),
                "poses must be finite",
            ));
        }
        let c = self.config.clone();
        self.update_oscillation_flags(pose);

        // Goal handling: latch on the position, then turn in place to the goal heading.
        if self.latched_goal.is_some_and(|g| g != goal) {
            self.latched_goal = None;
        }
        let d_goal = (goal.x - pose.x).hypot(goal.y - pose.y);
        if d_goal <= c.xy_goal_tolerance {
            self.latched_goal = Some(goal);
        }
        if self.latched_goal.is_some() {
            let err = normalize_angle(goal.theta - pose.theta);
            let v = brake(v0, c.acc_lim_x * c.sim_period);
            if err.abs() <= c.yaw_goal_tolerance && v == 0.0 {
                self.best.clear();
                return Ok(DwaCommand {
                    v: 0.0,
                    w: 0.0,
                    status: DwaStatus::GoalReached,
                    score: 0.0,
                    samples: 0,
                    valid: 0,
                });
            }
            let target = if err.abs() <= c.yaw_goal_tolerance {
                0.0
            } else {
                stopping_turn_rate(&c, err)
            };
            let dw = c.acc_lim_theta * c.sim_period;
            let w = target.clamp(w0 - dw, w0 + dw);
            self.best.clear();
            return Ok(DwaCommand {
                v,
                w,
                status: DwaStatus::Moving,
                score: 0.0,
                samples: 1,
                valid: 1,
            });
        }

        // The local part of the path: from the closest pose to `local_goal_distance` ahead.
        let closest = path
            .iter()
            .enumerate()
            .min_by(|a, b| {
                let da = (a.1.x - pose.x).powi(2) + (a.1.y - pose.y).powi(2);
                let db = (b.1.x - pose.x).powi(2) + (b.1.y - pose.y).powi(2);
                da.total_cmp(&db)
            })
            .map(|(i, _)| i)
            .unwrap_or(0);
        let mut lg = closest;
        let mut along = 0.0;
        while lg + 1 < path.len() && along < c.local_goal_distance {
            along += (path[lg + 1].x - path[lg].x).hypot(path[lg + 1].y - path[lg].y);
            lg += 1;
        }
        let local = &path[closest..=lg];
        let local_goal = path[lg];

        let reach = c.max_vel_x.max(-c.min_vel_x) * c.sim_time + c.robot_radius + 0.05;
        self.mask.build(
            pose,
            reach,
            c.scan_mask_resolution,
            c.robot_radius,
            scan_points,
        );

        if let Some(cmd) = self.rotate_onto_path(cm, pose, velocity, &path[closest..]) {
            return Ok(cmd);
        }

        // The dynamic window.
        let dv = c.acc_lim_x * c.sim_period;
        let dw = c.acc_lim_theta * c.sim_period;
        let mut v_hi = (v0 + dv).min(c.max_vel_x).max(c.min_vel_x);
        let v_lo = (v0 - dv).max(c.min_vel_x).min(v_hi);
        if c.slow_distance
            .is_some_and(|d| near_ahead(pose, scan_points, c.footprint_radius + d))
        {
            v_hi = v_hi.min(c.slow_speed.max(v_lo));
        }
        let w_hi = (w0 + dw).min(c.max_vel_theta).max(-c.max_vel_theta);
        let w_lo = (w0 - dw).max(-c.max_vel_theta).min(w_hi);

        // The heading point only makes sense while the goal is farther than it; close to
        // the goal it would reward standing still facing it (ROS turns it off there too).
        let fpd = if d_goal > 2.0 * c.forward_point_distance {
            c.forward_point_distance
        } else {
            0.0
        };
        let mut best: Option<(f64, f64, f64)> = None;
        let (mut samples, mut valid) = (0, 0);
        let lerp = |lo: f64, hi: f64, i: usize, n: usize| {
            if n == 1 {
                hi
            } else {
                lo + (hi - lo) * i as f64 / (n - 1) as f64
            }
        };
        let extra_zero_w = w_lo < 0.0 && w_hi > 0.0;
        for i in 0..c.vx_samples {
            let v = lerp(v_lo, v_hi, i, c.vx_samples);
            for j in 0..c.vth_samples + extra_zero_w as usize {
                let w = if j == c.vth_samples {
                    0.0
                } else {
                    lerp(w_lo, w_hi, j, c.vth_samples)
                };
                if (v.abs() < 1e-6 && w.abs() < 1e-6)
                    || (v.abs() < c.min_vel_trans && w.abs() < c.min_vel_theta)
                {
                    continue; // standing still (or creeping) is the fallback, not a trajectory
                }
                samples += 1;
                let Some(max_cost) = self.simulate(cm, pose, v, w) else {
                    continue;
                };
                valid += 1;
                let end = *self.traj.last().unwrap_or(pose);
                let (fx, fy) = (end.x + fpd * end.theta.cos(), end.y + fpd * end.theta.sin());
                let to_path = |x: f64, y: f64| {
                    local
                        .iter()
                        .map(|p| (p.x - x).powi(2) + (p.y - y).powi(2))
                        .fold(f64::INFINITY, f64::min)
                        .sqrt()
                };
                // Path: the end and the heading point near the path (ROS path + alignment
                // critics); goal: both near the local goal (ROS goal + goal-front critics).
                let path_dist = to_path(end.x, end.y) + to_path(fx, fy);
                let goal_dist = (local_goal.x - end.x).hypot(local_goal.y - end.y)
                    + (local_goal.x - fx).hypot(local_goal.y - fy);
                let mut score = 0.5 * c.path_distance_bias * path_dist
                    + 0.5 * c.goal_distance_bias * goal_dist
                    + c.occdist_scale * max_cost;
                if self.oscillates(v, w) {
                    score += c.oscillation_penalty;
                }
                if best.is_none_or(|b| score < b.2) {
                    best = Some((v, w, score));
                    std::mem::swap(&mut self.best, &mut self.traj);
                }
            }
        }
        match best {
            None => {
                self.best.clear();
                Ok(DwaCommand {
                    v: 0.0,
                    w: 0.0,
                    status: DwaStatus::NoValidTrajectory,
                    score: f64::NAN,
                    samples,
                    valid,
                })
            }
            Some((v, w, score)) => {
                self.note_command(pose, v, w);
                Ok(DwaCommand {
                    v,
                    w,
                    status: DwaStatus::Moving,
                    score,
                    samples,
                    valid,
                })
            }
        }
    }

    /// `rotate_to_path`: brake and turn toward the path point `rotate_lookahead` ahead on
    /// `path` (from the closest pose on), while it lies off the heading; `None` hands over
    /// to the sampling (aligned, off, or the turn is not free).
    fn rotate_onto_path(
        &mut self,
        cm: &Costmap,
        pose: &Pose2,
        (v0, w0): (f64, f64),
        path: &[Pose2],
    ) -> Option<DwaCommand> {
        let c = self.config.clone();
        let threshold = c.rotate_to_path?;
        let mut along = 0.0;
        let mut target = None;
        for w in path.windows(2) {
            along += (w[1].x - w[0].x).hypot(w[1].y - w[0].y);
            if along >= c.rotate_lookahead {
                target = Some(w[1]);
                break;
            }
        }
        // Too near the goal to tell a heading: the goal latch takes over there.
        let Some(t) = target else {
            self.rotating = false;
            return None;
        };
        let err = normalize_angle((t.y - pose.y).atan2(t.x - pose.x) - pose.theta);
        self.rotating = if self.rotating {
            err.abs() > threshold / 3.0
        } else {
            err.abs() > threshold
        };
        if !self.rotating {
            return None;
        }
        let v = brake(v0, c.acc_lim_x * c.sim_period);
        let dw = c.acc_lim_theta * c.sim_period;
        let w = stopping_turn_rate(&c, err).clamp(w0 - dw, w0 + dw);
        // The braking distance and the turn must be free (a disc turning in place is,
        // unless a scan point lies within its footprint).
        let max_cost = self.simulate(cm, pose, v, w)?;
        std::mem::swap(&mut self.best, &mut self.traj);
        self.note_command(pose, v, w);
        Some(DwaCommand {
            v,
            w,
            status: DwaStatus::Moving,
            score: c.occdist_scale * max_cost,
            samples: 1,
            valid: 1,
        })
    }

    /// Simulates (v, w) from `pose` into `self.traj`; `None` on collision or leaving the
    /// map, else the score of the obstacle critic (highest cost met, plus the price of the
    /// points spent escaping).
    ///
    /// A robot whose (estimated) centre already lies in inscribed space, or nearer than
    /// `robot_radius` to a scan point, may drive out: points stay allowed while the
    /// trajectory has not yet left that margin, as long as they are not lethal and keep
    /// `footprint_radius` from the scan points and from the centres of lethal costmap cells
    /// (a robot already nearer to one gets no nearer); the trajectory must end outside (turning in
    /// place may stay). Without this a small localization error next to a wall freezes the
    /// robot.
    fn simulate(&mut self, cm: &Costmap, pose: &Pose2, v: f64, w: f64) -> Option<f64> {
        let c = &self.config;
        let steps = ((v.abs() * c.sim_time / c.sim_granularity)
            .max(w.abs() * c.sim_time / c.angular_sim_granularity))
        .ceil()
        .max(1.0) as usize;
        let dt = c.sim_time / steps as f64;
        self.traj.clear();
        let mut p = *pose;
        let mut max_cost = 0u8;
        let mut escaping = cm.cost_at(pose.x, pose.y) == Some(INSCRIBED_INFLATED_OBSTACLE)
            || self.mask.clearance(pose.x, pose.y) < c.robot_radius;
        let mut escape_points = 0usize;
        // Only an escape reads it (a trajectory that starts outside never re-enters one), so
        // the other samples do not pay for the search.
        let keep = if escaping {
            cm.nearest_lethal(pose.x, pose.y, c.footprint_radius)
                .map_or(c.footprint_radius, |d| d - 1e-6)
        } else {
            c.footprint_radius
        };
        for _ in 0..steps {
            // Exact unicycle arc over dt.
            if w.abs() > 1e-9 {
                let th1 = p.theta + w * dt;
                p.x += v / w * (th1.sin() - p.theta.sin());
                p.y -= v / w * (th1.cos() - p.theta.cos());
                p.theta = normalize_angle(th1);
            } else {
                p.x += v * dt * p.theta.cos();
                p.y += v * dt * p.theta.sin();
            }
            let cost = cm.cost_at(p.x, p.y)?;
            let clearance = self.mask.clearance(p.x, p.y);
            if cost > INSCRIBED_INFLATED_OBSTACLE || clearance < c.footprint_radius {
                return None; // lethal or unknown, or touching a scan point
            }
            if cost == INSCRIBED_INFLATED_OBSTACLE || clearance < c.robot_radius {
                // Escaping, the robot keeps `footprint_radius` from the centres of the
                // costmap's lethal cells (or, already nearer, gets no nearer): a low base
                // only the costmap holds must not be driven onto on the way out.
                if !escaping || cm.nearest_lethal(p.x, p.y, keep).is_some_and(|d| d < keep) {
                    return None;
                }
                escape_points += 1;
            } else {
                escaping = false;
                max_cost = max_cost.max(cost);
            }
            self.traj.push(p);
        }
        if escaping && v.abs() > 1e-9 {
            return None; // drove without getting out
        }
        Some(max_cost as f64 + INSCRIBED_INFLATED_OBSTACLE as f64 * escape_points as f64)
    }

    fn oscillates(&self, v: f64, w: f64) -> bool {
        let turning_in_place = v.abs() < 0.05 && w.abs() > 1e-6;
        (turning_in_place && self.turn_sign != 0.0 && w.signum() != self.turn_sign)
            || (v.abs() > 1e-6 && self.drive_sign != 0.0 && v.signum() != self.drive_sign)
    }

    fn note_command(&mut self, pose: &Pose2, v: f64, w: f64) {
        let was = (self.turn_sign, self.drive_sign);
        if v.abs() < 0.05 && w.abs() > 1e-6 {
            self.turn_sign = w.signum();
        }
        if v.abs() > 1e-6 {
            self.drive_sign = v.signum();
        }
        if was != (self.turn_sign, self.drive_sign) {
            self.osc_anchor = *pose;
        }
    }

    fn update_oscillation_flags(&mut self, pose: &Pose2) {
        let moved = (pose.x - self.osc_anchor.x).hypot(pose.y - self.osc_anchor.y);
        let turned = normalize_angle(pose.theta - self.osc_anchor.theta).abs();
        if moved > self.config.oscillation_reset_dist
            || turned > self.config.oscillation_reset_angle
        {
            self.turn_sign = 0.0;
            self.drive_sign = 0.0;
            self.osc_anchor = *pose;
        }
    }
}

/// Whether a point lies within `dist` of `pose`'s centre in the half-plane ahead of it.
fn near_ahead(pose: &Pose2, points: &[(f64, f64)], dist: f64) -> bool {
    let (s, c) = pose.theta.sin_cos();
    points.iter().any(|&(x, y)| {
        let (dx, dy) = (x - pose.x, y - pose.y);
        dx * c + dy * s >= 0.0 && dx * dx + dy * dy < dist * dist
    })
}

/// The turn rate toward a heading `err` (rad) away from which the robot can still stop on
/// that heading.
fn stopping_turn_rate(c: &DwaConfig, err: f64) -> f64 {
    (2.0 * c.acc_lim_theta * err.abs())
        .sqrt()
        .min(c.max_vel_theta)
        * err.signum()
}

/// A speed after braking at most `dv` toward zero.
fn brake(v: f64, dv: f64) -> f64 {
    if v.abs() <= dv {
        0.0
    } else {
        v - dv * v.signum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mask's reading never exceeds the true distance to the nearest point (within the
    /// radius), and falls short of it by at most the cell's diagonal.
    #[test]
    fn scan_mask_reads_a_lower_bound_within_one_cell_diagonal() {
        let center = Pose2::new(1.0, -2.0, 0.3);
        let points: Vec<(f64, f64)> = (0..40)
            .map(|k| {
                let a = k as f64 * 0.61;
                let r = 0.2 + 0.9 * ((k * 7 % 11) as f64 / 11.0);
                (center.x + r * a.cos(), center.y + r * a.sin())
            })
            .collect();
        for res in [0.01, 0.02, 0.05] {
            let mut mask = ScanMask::default();
            let radius = 0.31;
            mask.build(&center, 1.2, res, radius, &points);
            let diag = res * std::f64::consts::SQRT_2;
            let mut checked = 0;
            for i in 0..200 {
                for j in 0..200 {
                    let x = center.x - 1.0 + i as f64 * 0.01 + 0.0037;
                    let y = center.y - 1.0 + j as f64 * 0.01 + 0.0061;
                    let truth = points
                        .iter()
                        .map(|p| (p.0 - x).hypot(p.1 - y))
                        .fold(f64::INFINITY, f64::min);
                    let read = mask.clearance(x, y);
                    if read.is_finite() {
                        assert!(
                            read <= truth + 1e-6,
                            "res {res}: read {read} > true {truth}"
                        );
                    }
                    if truth < radius {
                        checked += 1;
                        assert!(
                            read >= truth - diag - 1e-6,
                            "res {res}: read {read} < true {truth} - {diag}"
                        );
                    }
                }
            }
            assert!(checked > 1000);
        }
    }
}
