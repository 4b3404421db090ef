//! Recovery behaviours of move_base as a small state machine: when the local planner finds
//! no valid trajectory for `no_trajectory_patience`, or the robot makes no progress for
//! `progress_timeout`, run the next behaviour (clear the obstacle layer, rotate in place,
//! back up); progress resets the list; when it runs out the goal is given up.

use super::costmap::{Costmap, LETHAL_OBSTACLE, NO_INFORMATION};
use super::dwa::DwaStatus;
use crate::error::{EgmError, Result};
use crate::geometry::{normalize_angle, Pose2};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecoveryBehavior {
    /// Forget the scan obstacles (a ghost of a person who left, a dirty reading).
    ClearCostmap,
    /// Turn in place by `rotate_angle`, letting the sensors see all around.
    Rotate,
    /// Drive backwards `backup_distance`, if the space behind is free.
    BackUp,
}

/// Recovery parameters (move_base names where they exist).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecoveryConfig {
    /// Behaviours in the order they are tried.
    pub behaviors: Vec<RecoveryBehavior>,
    /// Seconds without a valid trajectory before recovering (move_base `controller_patience`
    /// 15 s; shorter here since the simulated planner runs every period).
    pub no_trajectory_patience: f64,
    /// Seconds without moving `progress_distance` before recovering (move_base
    /// `oscillation_timeout`; 0 there disables it).
    pub progress_timeout: f64,
    /// Distance that counts as progress, m (move_base `oscillation_distance` 0.5).
    pub progress_distance: f64,
    /// Angular speed of the rotate behaviour, rad/s.
    pub rotate_vel: f64,
    /// Angle the rotate behaviour turns, rad (rotate_recovery: a full turn).
    pub rotate_angle: f64,
    /// Backward speed of the back-up behaviour, m/s.
    pub backup_vel: f64,
    /// Distance the back-up behaviour drives, m.
    pub backup_distance: f64,
    /// Clearance checked behind the robot's footprint before each back-up step, m.
    pub backup_check_distance: f64,
    /// The robot's true radius, m: back-up never moves the footprint onto an obstacle cell
    /// (the costmap's `robot_radius` usually carries a margin, and the robot backing out of
    /// inscribed space is already inside that margin).
    pub footprint_radius: f64,
    /// A behaviour that has not finished after this many seconds is abandoned.
    pub behavior_timeout: f64,
}

impl Default for RecoveryConfig {
    fn default() -> Self {
        RecoveryConfig {
            behaviors: vec![
                RecoveryBehavior::ClearCostmap,
                RecoveryBehavior::Rotate,
                RecoveryBehavior::BackUp,
            ],
            no_trajectory_patience: 1.0,
            progress_timeout: 10.0,
            progress_distance: 0.5,
            rotate_vel: 0.6,
            rotate_angle: 2.0 * std::f64::consts::PI,
            backup_vel: 0.1,
            backup_distance: 0.3,
            backup_check_distance: 0.1,
            footprint_radius: 0.3,
            behavior_timeout: 20.0,
        }
    }
}

impl RecoveryConfig {
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("no_trajectory_patience", self.no_trajectory_patience),
            ("progress_timeout", self.progress_timeout),
            ("progress_distance", self.progress_distance),
            ("rotate_vel", self.rotate_vel),
            ("rotate_angle", self.rotate_angle),
            ("backup_vel", self.backup_vel),
            ("backup_distance", self.backup_distance),
            ("backup_check_distance", self.backup_check_distance),
            ("footprint_radius", self.footprint_radius),
            ("behavior_timeout", self.behavior_timeout),
        ] {
            crate::check::positive(name, v)?;
        }
        Ok(())
    }
}

/// What the robot should do this period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum RecoveryOutput {
    /// Not recovering: use the local planner's command.
    Idle,
    /// A behaviour is running: command (v, w) instead of the planner's.
    Command {
        v: f64,
        w: f64,
        behavior: RecoveryBehavior,
    },
    /// The behaviour finished this period: replan, then resume the local planner.
    Finished(RecoveryBehavior),
    /// Every behaviour was tried without progress: abort the goal.
    Exhausted,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    Monitoring,
    Running {
        behavior: RecoveryBehavior,
        start: Pose2,
        since: f64,
        turned: f64,
        last_theta: f64,
    },
}

/// The recovery state machine; call [`Recovery::update`] once per control period.
#[derive(Debug, Clone)]
pub struct Recovery {
    pub config: RecoveryConfig,
    state: State,
    next: usize,
    progress_anchor: Option<(Pose2, f64)>,
    invalid_since: Option<f64>,
    /// Behaviours started so far (for reports and tests).
    pub history: Vec<RecoveryBehavior>,
}

impl Recovery {
    pub fn new(config: RecoveryConfig) -> Result<Self> {
        config.validate()?;
        Ok(Recovery {
            config,
            state: State::Monitoring,
            next: 0,
            progress_anchor: None,
            invalid_since: None,
            history: Vec::new(),
        })
    }

    pub fn is_active(&self) -> bool {
        matches!(self.state, State::Running { .. })
    }

    /// Starts over for a new goal.
    pub fn reset(&mut self) {
        self.state = State::Monitoring;
        self.next = 0;
        self.progress_anchor = None;
        self.invalid_since = None;
    }

    /// `t` (s) is the time now, `pose` the robot in `map`, `status` the local planner's
    /// verdict of this period. The costmap is cleared by the ClearCostmap behaviour and read
    /// by BackUp.
    pub fn update(
        &mut self,
        t: f64,
        pose: &Pose2,
        status: DwaStatus,
        cm: &mut Costmap,
    ) -> Result<RecoveryOutput> {
        if !(t.is_finite() && pose.is_finite()) {
            return Err(EgmError::invalid(
                "recovery input",
                format!("t {t}, pose {pose:?}"),
                "must be finite",
            ));
        }
        // Progress anywhere (also while recovering) forgives the past.
        let (anchor, anchor_t) = *self.progress_anchor.get_or_insert((*pose, t));
        if (pose.x - anchor.x).hypot(pose.y - anchor.y) >= self.config.progress_distance {
            self.progress_anchor = Some((*pose, t));
            self.next = 0;
        }
        match self.state {
            State::Monitoring => {
                if status == DwaStatus::GoalReached {
                    self.reset();
                    return Ok(RecoveryOutput::Idle);
                }
                if status == DwaStatus::NoValidTrajectory {
                    self.invalid_since.get_or_insert(t);
                } else {
                    self.invalid_since = None;
                }
                let stuck = self
                    .invalid_since
                    .is_some_and(|s| t - s >= self.config.no_trajectory_patience);
                let stalled = t - anchor_t >= self.config.progress_timeout;
                if !(stuck || stalled) {
                    return Ok(RecoveryOutput::Idle);
                }
                let Some(&behavior) = self.config.behaviors.get(self.next) else {
                    return Ok(RecoveryOutput::Exhausted);
                };
                self.next += 1;
                self.history.push(behavior);
                self.state = State::Running {
                    behavior,
                    start: *pose,
                    since: t,
                    turned: 0.0,
                    last_theta: pose.theta,
                };
                self.run(t, pose, cm)
            }
            State::Running { .. } => self.run(t, pose, cm),
        }
    }

    fn finish(&mut self, t: f64, pose: &Pose2, b: RecoveryBehavior) -> RecoveryOutput {
        self.state = State::Monitoring;
        // Give the planner a fresh chance before judging again.
        self.invalid_since = None;
        self.progress_anchor = Some((*pose, t));
        RecoveryOutput::Finished(b)
    }

    fn run(&mut self, t: f64, pose: &Pose2, cm: &mut Costmap) -> Result<RecoveryOutput> {
        let State::Running {
            behavior,
            start,
            since,
            mut turned,
            last_theta,
        } = self.state
        else {
            return Ok(RecoveryOutput::Idle);
        };
        let cfg = &self.config;
        if t - since > cfg.behavior_timeout {
            return Ok(self.finish(t, pose, behavior));
        }
        match behavior {
            RecoveryBehavior::ClearCostmap => {
                cm.clear_obstacles();
                Ok(self.finish(t, pose, behavior))
            }
            RecoveryBehavior::Rotate => {
                turned += normalize_angle(pose.theta - last_theta).abs();
                if turned >= cfg.rotate_angle {
                    return Ok(self.finish(t, pose, behavior));
                }
                let w = cfg.rotate_vel;
                self.state = State::Running {
                    behavior,
                    start,
                    since,
                    turned,
                    last_theta: pose.theta,
                };
                Ok(RecoveryOutput::Command {
                    v: 0.0,
                    w,
                    behavior,
                })
            }
            RecoveryBehavior::BackUp => {
                let moved = (pose.x - start.x).hypot(pose.y - start.y);
                let free_behind =
                    rear_is_clear(cm, pose, cfg.footprint_radius, cfg.backup_check_distance);
                if moved >= cfg.backup_distance || !free_behind {
                    return Ok(self.finish(t, pose, behavior));
                }
                Ok(RecoveryOutput::Command {
                    v: -cfg.backup_vel,
                    w: 0.0,
                    behavior,
                })
            }
        }
    }
}

/// True when the footprint (a disc of `radius`) can move `distance` straight back: no
/// obstacle, unknown or off-map cell lies in the rear half of the annulus between `radius`
/// and `radius + distance` (the area the disc sweeps into).
fn rear_is_clear(cm: &Costmap, pose: &Pose2, radius: f64, distance: f64) -> bool {
    let step = cm.resolution / 2.0;
    let rings = (distance / step).ceil().max(1.0) as usize;
    (1..=rings).all(|i| {
        let r = radius + distance * i as f64 / rings as f64;
        let n = ((std::f64::consts::PI * r) / step).ceil().max(2.0) as usize;
        (0..=n).all(|j| {
            // From the left side (+90°) round the back to the right side (270°).
            let a = std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * j as f64 / n as f64;
            let (x, y) = pose.transform_point(r * a.cos(), r * a.sin());
            cm.cost_at(x, y)
                .is_some_and(|c| c != LETHAL_OBSTACLE && c != NO_INFORMATION)
        })
    })
}
