//! A CARMEN log's odometry checked against its own velocities. Each `ODOM` line records
//! the integrated pose and the signed translational velocity `tv`. Some logs integrate the
//! speed without its sign: while the robot reverses (`tv < 0`) the pose still moves
//! forward, so every reversal is written as forward travel (FR079 does this in all 322 of
//! its reversing intervals; its scans confirm the velocity). A scan matcher cannot undo
//! that: the error is twice the travel, far beyond any local search window, and it is
//! written into the map.
//!
//! The check compares the direction of each pose increment (in the robot's frame) with
//! the sign of the velocity over it. Only when the log shows the pattern unambiguously —
//! forward intervals agree with `tv`, reversing ones contradict it — are the reversing
//! increments turned back and the poses of the laser records rebuilt from the corrected
//! chain. A log with correct odometry, or without velocities (`tv` always 0), is left as
//! it is.

use super::carmen::{LaserRecord, OdomRecord};
use crate::geometry::Pose2;
use serde::Serialize;

/// Below this speed (m/s) the velocity's sign says little about an increment.
const MIN_SPEED: f64 = 0.05;
/// Increments shorter than this (m) have no reliable direction.
const MIN_STEP: f64 = 1e-3;
/// The share of intervals that must follow the pattern (agree forward, contradict
/// backward) before the log is repaired.
const CONSENSUS: f64 = 0.9;
/// At least this many reversing intervals before a pattern is called one.
const MIN_REVERSING: usize = 10;

/// What the check found (kept in [`super::carmen::CarmenLog::odometry_check`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct OdometryCheck {
    /// Intervals between ODOM lines with |tv| ≥ 0.05 m/s and a measurable increment.
    pub forward_intervals: usize,
    /// Forward intervals (tv > 0) whose pose moved backwards.
    pub forward_contradicting: usize,
    pub reversing_intervals: usize,
    /// Reversing intervals (tv < 0) whose pose moved forwards.
    pub reversing_contradicting: usize,
    /// Whether the reversing increments were turned back (the pose had integrated the
    /// unsigned speed).
    pub repaired: bool,
    /// Laser records whose odometry was rebuilt.
    pub scans_rebuilt: usize,
}

/// Counts how the pose increments agree with the velocity's sign.
pub fn check(odometry: &[OdomRecord]) -> OdometryCheck {
    let mut c = OdometryCheck::default();
    for w in odometry.windows(2) {
        let (d, tv) = (w[1].pose.relative_to(&w[0].pose), 0.5 * (w[0].tv + w[1].tv));
        if tv.abs() < MIN_SPEED || d.x.abs() < MIN_STEP {
            continue;
        }
        if tv > 0.0 {
            c.forward_intervals += 1;
            c.forward_contradicting += usize::from(d.x < 0.0);
        } else {
            c.reversing_intervals += 1;
            c.reversing_contradicting += usize::from(d.x > 0.0);
        }
    }
    c
}

impl std::fmt::Display for OdometryCheck {
    /// One line for a user: what was found and done.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.repaired {
            write!(
                f,
                "the log's odometry wrote reversals as forward travel ({} of {} intervals with \
                 negative velocity moved forward); reversals were turned back for {} scans",
                self.reversing_contradicting, self.reversing_intervals, self.scans_rebuilt
            )
        } else {
            write!(
                f,
                "odometry agrees with its velocities ({} forward, {} reversing intervals checked)",
                self.forward_intervals, self.reversing_intervals
            )
        }
    }
}

impl OdometryCheck {
    /// The log integrated the unsigned speed: reversing contradicts, forward agrees.
    pub fn is_unsigned(&self) -> bool {
        let share = |n: usize, of: usize| n as f64 >= CONSENSUS * of as f64;
        self.reversing_intervals >= MIN_REVERSING
            && share(self.reversing_contradicting, self.reversing_intervals)
            && share(
                self.forward_intervals - self.forward_contradicting,
                self.forward_intervals,
            )
    }
}

/// Checks `odometry` and, when it integrated the unsigned speed, turns its reversing
/// increments back and gives every laser record the corrected chain's pose at its stamp
/// (interpolated between ODOM lines). ODOM stamps must increase for the rebuild;
/// otherwise the log is only checked.
pub fn check_and_repair(odometry: &mut [OdomRecord], lasers: &mut [LaserRecord]) -> OdometryCheck {
    let mut c = check(odometry);
    let increasing = odometry.windows(2).all(|w| w[1].stamp > w[0].stamp);
    if !c.is_unsigned() || !increasing {
        return c;
    }
    let original: Vec<Pose2> = odometry.iter().map(|r| r.pose).collect();
    for k in 1..odometry.len() {
        let mut d = original[k].relative_to(&original[k - 1]);
        if 0.5 * (odometry[k - 1].tv + odometry[k].tv) < 0.0 && d.x > 0.0 {
            d.x = -d.x;
            d.y = -d.y;
        }
        odometry[k].pose = odometry[k - 1].pose.compose(&d);
    }
    // A record's own odometry is a sample of the faulty chain, often from an earlier
    // ODOM line (FR079's lag up to 0.2 s): its offset from the chain at its stamp is not
    // a pose to keep. Each scan takes the corrected chain at its stamp instead (clamped to
    // the chain's ends).
    let (first, last) = (odometry[0].pose, odometry[odometry.len() - 1].pose);
    let at = |t: f64| -> Pose2 {
        OdomRecord::chain_at(odometry, t).unwrap_or(if t < odometry[0].stamp {
            first
        } else {
            last
        })
    };
    for rec in lasers.iter_mut() {
        rec.odom = at(rec.scan.stamp);
    }
    c.scans_rebuilt = lasers.len();
    c.repaired = true;
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A robot driving along x at 0.5 m/s for 2 s, reversing for 2 s, forward again:
    /// ODOM at 10 Hz, each interval travelled at the mean of its two velocities;
    /// `unsigned` integrates the speed without its sign. Returns the records and the truth.
    fn drive(unsigned: bool) -> (Vec<OdomRecord>, Vec<f64>) {
        let tv = |k: usize| if (20..40).contains(&k) { -0.5 } else { 0.5 };
        let (mut x, mut t, mut out, mut truth) = (0.0, 0.0, Vec::new(), Vec::new());
        for k in 0..60 {
            if k > 0 {
                let v: f64 = 0.5 * (tv(k - 1) + tv(k));
                x += 0.1 * if unsigned { v.abs() } else { v };
                t += 0.1 * v;
            }
            truth.push(t);
            out.push(OdomRecord {
                stamp: 0.1 * k as f64,
                pose: Pose2::new(x, 0.0, 0.0),
                tv: tv(k),
                rv: 0.0,
            });
        }
        (out, truth)
    }

    #[test]
    fn unsigned_reversals_are_turned_back_and_the_scans_follow() {
        let (mut odom, truth) = drive(true);
        // Scans between ODOM lines, each carrying the faulty chain's last pose before it
        // (a lagged sample, as FR079's FLASER lines do).
        let mut lasers: Vec<LaserRecord> = (0..58)
            .map(|k| LaserRecord::one_beam(0.1 * k as f64 + 0.05, odom[k].pose))
            .collect();
        let c = check_and_repair(&mut odom, &mut lasers);
        assert!(c.repaired, "{c:?}");
        assert_eq!((c.reversing_intervals, c.reversing_contradicting), (19, 19));
        assert_eq!(c.scans_rebuilt, 58);
        for (r, t) in odom.iter().zip(&truth) {
            assert!((r.pose.x - t).abs() < 1e-9, "{} vs {t}", r.pose.x);
        }
        // Every scan takes the corrected chain at its stamp, halfway between two lines.
        for (k, rec) in lasers.iter().enumerate() {
            let want = 0.5 * (truth[k] + truth[k + 1]);
            assert!(
                (rec.odom.x - want).abs() < 1e-9,
                "scan {k}: {:?} vs {want}",
                rec.odom
            );
        }
    }

    #[test]
    fn correct_odometry_and_logs_without_velocities_are_left_alone() {
        let (mut odom, _) = drive(false);
        let before: Vec<Pose2> = odom.iter().map(|r| r.pose).collect();
        let mut lasers = vec![LaserRecord::one_beam(0.55, Pose2::new(0.3, 0.0, 0.0))];
        let c = check_and_repair(&mut odom, &mut lasers);
        assert!(!c.repaired);
        assert_eq!((c.reversing_intervals, c.reversing_contradicting), (19, 0));
        assert!(odom.iter().zip(&before).all(|(r, b)| r.pose == *b));
        assert_eq!(lasers[0].odom, Pose2::new(0.3, 0.0, 0.0));
        // tv = 0 throughout (as Intel and ACES): nothing to compare.
        let (mut odom, _) = drive(true);
        for r in odom.iter_mut() {
            r.tv = 0.0;
        }
        let c = check_and_repair(&mut odom, &mut lasers);
        assert_eq!(
            (c.forward_intervals, c.reversing_intervals, c.repaired),
            (0, 0, false)
        );
    }

    #[test]
    fn a_flipped_velocity_convention_is_not_a_repair() {
        // Every interval contradicts its velocity: the sign convention is reversed, the
        // poses are consistent; nothing is changed.
        let (mut odom, _) = drive(false);
        for r in odom.iter_mut() {
            r.tv = -r.tv;
        }
        let c = check_and_repair(&mut odom, &mut []);
        assert!(!c.repaired, "{c:?}");
    }
}
