//! Plausibility of the inputs of the filter: odometry that jumps further than a robot can
//! move between two scans (a corrupt field, an odometry reset), stamps that run backwards
//! or repeat, and beams the map's size bound left out. A jump is never mapped: it is
//! refused (an error naming the scan) or the scan is skipped and counted.

use crate::error::{EgmError, Result};
use crate::geometry::Pose2;
use crate::scan::LaserScan;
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

/// What [`OdometryGate::admit`] decided about one scan's odometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Admission {
    /// The first reading: there is nothing to move from.
    First,
    /// Within the bounds: the robot moved from `prev`, the last accepted reading.
    Moved { prev: Pose2 },
    /// Two consecutive readings agreed with each other after a jump (an odometry reset):
    /// the odometry goes on in a new frame, with no motion over the jump. `prev` is the
    /// last accepted reading, in the old frame.
    Reanchored { prev: Pose2 },
    /// Beyond the bounds: the scan is neither matched nor mapped and keeps the pose of
    /// `kept`, the last accepted reading.
    Skipped { kept: Pose2 },
}

/// The odometry plausibility check both back ends (the filter and the graph) put in front
/// of their update: it keeps the last accepted reading, tells a glitch (skipped) from a
/// reset (re-anchored) and notes stamps and jumps in the [`InputReport`].
#[derive(Debug, Clone, Default)]
pub struct OdometryGate {
    bounds: OdometryBounds,
    /// The last accepted reading and its scan's stamp.
    accepted: Option<(Pose2, f64)>,
    /// The stamp of the last scan fed.
    last_stamp: Option<f64>,
    /// The reading right after an implausible jump, to tell a reset from a glitch.
    after_jump: Option<(Pose2, f64)>,
    report: InputReport,
}

impl OdometryGate {
    pub fn new(bounds: OdometryBounds) -> Self {
        OdometryGate {
            bounds,
            ..Default::default()
        }
    }

    /// What both back ends do with each input: checks the scan, the odometry pose and the
    /// laser mount (a typed error naming what is wrong), then [`Self::admit`]s the odometry.
    pub fn admit_scan(
        &mut self,
        index: usize,
        odom: Pose2,
        scan: &LaserScan,
        mount: &Pose2,
    ) -> Result<Admission> {
        scan.validate()?;
        for (field, pose) in [("odometry pose", &odom), ("laser mount", mount)] {
            if !pose.is_finite() {
                return Err(EgmError::invalid(
                    field,
                    format!("{pose:?}"),
                    "must be finite",
                ));
            }
        }
        self.admit(index, odom, scan.stamp)
    }

    /// Decides on the odometry `odom` of scan `index` (stamped `stamp`). Errors only with
    /// [`OnImplausible::Error`], naming the scan.
    pub fn admit(&mut self, index: usize, odom: Pose2, stamp: f64) -> Result<Admission> {
        self.report.note_stamp(index, self.last_stamp, stamp);
        self.last_stamp = Some(stamp);
        let Some((prev, prev_stamp)) = self.accepted else {
            self.accepted = Some((odom, stamp));
            return Ok(Admission::First);
        };
        let b = self.bounds;
        let Some(j) = b.check(&prev, prev_stamp, &odom, stamp) else {
            self.after_jump = None;
            self.accepted = Some((odom, stamp));
            return Ok(Admission::Moved { prev });
        };
        if b.on_violation == OnImplausible::Error {
            return Err(b.error(index, stamp, &j));
        }
        let reset = self
            .after_jump
            .is_some_and(|(p, t)| b.check(&p, t, &odom, stamp).is_none());
        self.report.note_jump(SkippedScan {
            scan_index: index,
            stamp,
            jump_m: j.distance,
            turn_rad: j.turn,
            action: if reset { "reanchored" } else { "skipped" },
        });
        if reset {
            self.after_jump = None;
            self.accepted = Some((odom, stamp));
            Ok(Admission::Reanchored { prev })
        } else {
            self.after_jump = Some((odom, stamp));
            Ok(Admission::Skipped { kept: prev })
        }
    }

    /// The last accepted reading.
    pub fn last(&self) -> Option<Pose2> {
        self.accepted.map(|(p, _)| p)
    }

    pub fn report(&self) -> &InputReport {
        &self.report
    }

    /// For what the back end itself counts (beams outside the map's bound).
    pub fn report_mut(&mut self) -> &mut InputReport {
        &mut self.report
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

    #[test]
    fn the_gate_skips_a_glitch_and_reanchors_on_a_reset() {
        let mut g = OdometryGate::new(OdometryBounds::default());
        let at = |x: f64| Pose2::new(x, 0.0, 0.0);
        assert_eq!(
            g.admit(0, at(0.0), 0.0).expect("admitted"),
            Admission::First
        );
        assert_eq!(
            g.admit(1, at(0.1), 0.1).expect("admitted"),
            Admission::Moved { prev: at(0.0) }
        );
        // One corrupt reading, then back on track: skipped, the track goes on.
        assert_eq!(
            g.admit(2, at(500.0), 0.2).expect("admitted"),
            Admission::Skipped { kept: at(0.1) }
        );
        assert_eq!(
            g.admit(3, at(0.2), 0.3).expect("admitted"),
            Admission::Moved { prev: at(0.1) }
        );
        // A reset: the jump, then a reading that agrees with it.
        assert_eq!(
            g.admit(4, at(900.0), 0.4).expect("admitted"),
            Admission::Skipped { kept: at(0.2) }
        );
        assert_eq!(
            g.admit(5, at(900.05), 0.5).expect("admitted"),
            Admission::Reanchored { prev: at(0.2) }
        );
        assert_eq!(g.last(), Some(at(900.05)));
        let r = g.report();
        assert_eq!((r.scans, r.odometry_jumps_total), (6, 3));
        let actions: Vec<_> = r.odometry_jumps.iter().map(|s| s.action).collect();
        assert_eq!(actions, ["skipped", "skipped", "reanchored"]);
        // With on_violation = error the jump names its scan.
        let mut strict = OdometryGate::new(OdometryBounds {
            on_violation: OnImplausible::Error,
            ..Default::default()
        });
        strict.admit(0, at(0.0), 0.0).expect("admitted");
        let e = strict
            .admit(1, at(50.0), 0.1)
            .expect_err("a jump beyond the bound")
            .to_string();
        assert!(e.contains("scan 1"), "{e}");
    }
}
