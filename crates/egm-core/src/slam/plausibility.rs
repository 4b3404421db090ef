//! Plausibility of the inputs of the filter: odometry that jumps further than a robot can
//! move between two scans (a corrupt field, an odometry reset), stamps that run backwards
//! or repeat, and beams the map's size bound left out. A jump is never mapped: it is
//! refused (an error naming the scan) or the scan is skipped and counted.

use crate::error::{EgmError, Result};
use crate::geometry::Pose2;
use serde::{Deserialize, Serialize};

/// What the filter does with a scan whose odometry jumped beyond [`OdometryBounds`].
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum OnImplausible {
    /// Skip the scan (its pose stays the last accepted one) and count it.
    Skip,
    /// Stop with an error naming the scan.
    Error,
}

/// The most the odometry may move between two consecutive scans: `max_jump +
/// max_speed · |Δt|` in translation and `max_turn_jump + max_turn_rate · |Δt|` in rotation
/// (Δt from the scans' stamps; 0 when they repeat). The defaults are beyond any indoor
/// robot (5 m/s, 10 rad/s) but far below a corrupt value.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct OdometryBounds {
    /// m/s.
    pub max_speed: f64,
    /// m, allowed on top of the speed bound (stamp jitter, sparse scans).
    pub max_jump: f64,
    /// rad/s.
    pub max_turn_rate: f64,
    /// rad, allowed on top of the turn-rate bound.
    pub max_turn_jump: f64,
    pub on_violation: OnImplausible,
}

impl Default for OdometryBounds {
    fn default() -> Self {
        OdometryBounds {
            max_speed: 5.0,
            max_jump: 1.0,
            max_turn_rate: 10.0,
            max_turn_jump: 1.0,
            on_violation: OnImplausible::Skip,
        }
    }
}

/// One odometry reading beyond the bounds.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Jump {
    pub distance: f64,
    pub turn: f64,
    pub max_distance: f64,
    pub max_turn: f64,
    pub dt: f64,
}

impl OdometryBounds {
    pub fn validate(&self) -> Result<()> {
        for (n, v) in [
            ("odometry_bounds.max_speed", self.max_speed),
            ("odometry_bounds.max_jump", self.max_jump),
            ("odometry_bounds.max_turn_rate", self.max_turn_rate),
            ("odometry_bounds.max_turn_jump", self.max_turn_jump),
        ] {
            crate::check::positive(n, v)?;
        }
        Ok(())
    }

    /// The jump from `prev` (at `prev_stamp`) to `odom` (at `stamp`) if it exceeds the bounds.
    pub fn check(&self, prev: &Pose2, prev_stamp: f64, odom: &Pose2, stamp: f64) -> Option<Jump> {
        let dt = (stamp - prev_stamp).abs();
        let dt = if dt.is_finite() { dt } else { 0.0 };
        let d = odom.relative_to(prev);
        let (distance, turn) = (d.translation_norm(), d.theta.abs());
        let max_distance = self.max_jump + self.max_speed * dt;
        let max_turn = self.max_turn_jump + self.max_turn_rate * dt;
        // NaN-safe: a non-finite jump is never within bounds.
        let within = distance <= max_distance && turn <= max_turn;
        (!within).then_some(Jump {
            distance,
            turn,
            max_distance,
            max_turn,
            dt,
        })
    }

    /// The error of [`OnImplausible::Error`] for scan `index`.
    pub fn error(&self, index: usize, stamp: f64, j: &Jump) -> EgmError {
        EgmError::invalid(
            format!("odometry at scan {index} (stamp {stamp})"),
            format!(
                "a jump of {:.3} m / {:.3} rad in {:.3} s",
                j.distance, j.turn, j.dt
            ),
            format!(
                "beyond the plausible {:.3} m / {:.3} rad (config odometry_bounds: max_speed, \
                 max_jump, max_turn_rate, max_turn_jump; on_violation \"skip\" skips such scans)",
                j.max_distance, j.max_turn
            ),
        )
    }
}

/// A scan that was not mapped because its odometry jumped.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SkippedScan {
    pub scan_index: usize,
    pub stamp: f64,
    pub jump_m: f64,
    pub turn_rad: f64,
    /// "skipped", or "reanchored" when two consecutive readings agreed with each other
    /// after a jump (an odometry reset): the filter then continues from the new frame
    /// with zero motion over the jump.
    pub action: &'static str,
}

/// What the filter noticed about its inputs (written to run.json).
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct InputReport {
    pub scans: usize,
    /// Scans whose stamp is earlier than the previous scan's (processed in the order given).
    pub stamps_backwards: usize,
    /// Scans whose stamp equals the previous scan's.
    pub stamps_repeated: usize,
    pub first_backwards_scan: Option<usize>,
    pub first_repeated_scan: Option<usize>,
    /// Scans skipped (or re-anchored) for an implausible odometry jump, the first 100.
    pub odometry_jumps: Vec<SkippedScan>,
    pub odometry_jumps_total: usize,
    /// Beams not mapped because they fell outside the map's memory bound
    /// (`memory_limit_mib`).
    pub beams_outside_map_bound: u64,
}

impl InputReport {
    pub const MAX_LISTED: usize = 100;

    pub fn note_stamp(&mut self, index: usize, prev: Option<f64>, stamp: f64) {
        self.scans += 1;
        let Some(p) = prev else { return };
        if stamp < p {
            self.stamps_backwards += 1;
            self.first_backwards_scan.get_or_insert(index);
        } else if stamp == p {
            self.stamps_repeated += 1;
            self.first_repeated_scan.get_or_insert(index);
        }
    }

    pub fn note_jump(&mut self, s: SkippedScan) {
        self.odometry_jumps_total += 1;
        if self.odometry_jumps.len() < Self::MAX_LISTED {
            self.odometry_jumps.push(s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_jump_beyond_speed_and_slack_is_reported() {
        let b = OdometryBounds::default();
        let a = Pose2::new(0.0, 0.0, 0.0);
        assert!(b.check(&a, 0.0, &Pose2::new(0.3, 0.0, 0.1), 0.1).is_none());
        // 1 s at 5 m/s + 1 m of slack: 5.9 m passes, 6.1 m does not.
        assert!(b.check(&a, 0.0, &Pose2::new(5.9, 0.0, 0.0), 1.0).is_none());
        let j = b
            .check(&a, 0.0, &Pose2::new(6.1, 0.0, 0.0), 1.0)
            .expect("jump");
        assert!((j.max_distance - 6.0).abs() < 1e-12 && (j.distance - 6.1).abs() < 1e-12);
        // Repeated or backwards stamps leave only the slack.
        assert!(b.check(&a, 5.0, &Pose2::new(1.5, 0.0, 0.0), 5.0).is_some());
        assert!(b.check(&a, 5.0, &Pose2::new(0.0, 0.0, 2.0), 4.99).is_some());
        assert!(b
            .check(&a, 0.0, &Pose2::new(f64::MAX, 0.0, 0.0), 1.0)
            .is_some());
    }

    #[test]
    fn bounds_must_be_positive_and_finite() {
        let mut b = OdometryBounds::default();
        assert!(b.validate().is_ok());
        b.max_speed = 0.0;
        assert!(b.validate().is_err());
        b.max_speed = f64::NAN;
        assert!(b.validate().is_err());
    }
}
