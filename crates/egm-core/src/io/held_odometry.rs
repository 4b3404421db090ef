//! Odometry that a log attached to its scans by sample-and-hold. A logger that writes the
//! latest odometry it has beside each scan (ACES does, on 98 % of its scans) gives every
//! scan a pose from up to one odometry period before it: at 0.3 m/s and 8 Hz odometry
//! that is up to 4 cm behind, along the heading, and a scan matcher with an odometry prior
//! is pulled back by it. tf interpolates the odometry at a scan's stamp; this does the
//! same for a CARMEN log whose scans carry held samples, when its stamps allow it.
//!
//! A scan *moves* when the two ODOM lines around its stamp differ; it carries a *held*
//! sample when its odometry is the earlier of the two. Only when nearly every moving scan
//! is held, and both streams' stamps run forward (they are acquisition times, so a point
//! between two of them means something; Intel's arrive in bursts and out of order), does
//! every scan within the ODOM lines' span take the chain interpolated at its stamp. A log
//! whose scans carry their own interpolated odometry (FR079) is left as it is.

use super::carmen::{LaserRecord, OdomRecord};
use crate::geometry::Pose2;
use serde::Serialize;

/// The share of moving scans that must carry held samples before they are interpolated.
const CONSENSUS: f64 = 0.9;
/// At least this many moving scans before the log's habit is judged.
const MIN_MOVING: usize = 20;
/// A scan's odometry equals an ODOM pose within this (m, rad: the lines' print precision).
const SAME: f64 = 1e-5;

/// What the check found (kept in [`super::carmen::CarmenLog::held_odometry`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct HeldOdometry {
    /// Scans between two ODOM lines with different poses.
    pub moving_scans: usize,
    /// Moving scans whose odometry is the ODOM pose before their stamp.
    pub held_scans: usize,
    /// Both streams' stamps run forward (never back) in file order.
    pub stamps_ordered: bool,
    /// Scans whose odometry was replaced by the ODOM chain interpolated at their stamp.
    pub scans_interpolated: usize,
}

impl HeldOdometry {
    /// The scans carry held samples and the stamps allow interpolating between them.
    pub fn should_interpolate(&self) -> bool {
        self.stamps_ordered
            && self.moving_scans >= MIN_MOVING
            && self.held_scans as f64 >= CONSENSUS * self.moving_scans as f64
    }
}

impl std::fmt::Display for HeldOdometry {
    /// One line for a user: what was found and done.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} of {} moving scans carry the odometry sample before their stamp",
            self.held_scans, self.moving_scans
        )?;
        if self.scans_interpolated > 0 {
            write!(
                f,
                "; {} scans took the odometry interpolated at their stamp",
                self.scans_interpolated
            )
        } else if !self.stamps_ordered {
            write!(f, "; stamps run backwards, kept as written")
        } else {
            write!(f, "; kept as written")
        }
    }
}

fn same(a: &Pose2, b: &Pose2) -> bool {
    (a.x - b.x).abs() <= SAME
        && (a.y - b.y).abs() <= SAME
        && crate::geometry::normalize_angle(a.theta - b.theta).abs() <= SAME
}

/// The ODOM lines around a stamp: the last at or before it and the first after it.
fn around(odometry: &[OdomRecord], t: f64) -> Option<(&OdomRecord, &OdomRecord)> {
    let k = odometry.partition_point(|r| r.stamp <= t);
    (k > 0 && k < odometry.len()).then(|| (&odometry[k - 1], &odometry[k]))
}

fn runs_forward(mut stamps: impl Iterator<Item = f64>) -> bool {
    let mut last = f64::NEG_INFINITY;
    stamps.all(|t| {
        let ok = t >= last;
        last = t;
        ok
    })
}

/// Counts the moving scans and the held samples among them.
pub fn check(odometry: &[OdomRecord], lasers: &[LaserRecord]) -> HeldOdometry {
    let mut c = HeldOdometry {
        stamps_ordered: runs_forward(odometry.iter().map(|r| r.stamp))
            && runs_forward(lasers.iter().map(|r| r.scan.stamp)),
        ..HeldOdometry::default()
    };
    if !c.stamps_ordered {
        return c; // `around` needs ordered ODOM stamps
    }
    for rec in lasers {
        if let Some((a, b)) = around(odometry, rec.scan.stamp) {
            if !same(&a.pose, &b.pose) {
                c.moving_scans += 1;
                c.held_scans += usize::from(same(&rec.odom, &a.pose));
            }
        }
    }
    c
}

/// [`check`], and when [`HeldOdometry::should_interpolate`], every scan within the ODOM
/// lines' span takes the chain interpolated at its stamp.
pub fn check_and_interpolate(odometry: &[OdomRecord], lasers: &mut [LaserRecord]) -> HeldOdometry {
    let mut c = check(odometry, lasers);
    if !c.should_interpolate() {
        return c;
    }
    for rec in lasers.iter_mut() {
        if let Some(pose) = OdomRecord::chain_at(odometry, rec.scan.stamp) {
            rec.odom = pose;
            c.scans_interpolated += 1;
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ODOM at 8 Hz of a robot driving along x at 0.4 m/s (pose x = 0.4 t).
    fn odometry() -> Vec<OdomRecord> {
        (0..80)
            .map(|k| {
                let t = k as f64 / 8.0;
                OdomRecord {
                    stamp: t,
                    pose: Pose2::new(0.4 * t, 0.0, 0.0),
                    tv: 0.4,
                    rv: 0.0,
                }
            })
            .collect()
    }

    /// Scans at 5 Hz, offset from the ODOM lines, each with the pose `attach` gives it.
    fn scans(attach: impl Fn(f64) -> Pose2) -> Vec<LaserRecord> {
        (0..45)
            .map(|k| 0.03 + k as f64 / 5.0)
            .map(|t| LaserRecord::one_beam(t, attach(t)))
            .collect()
    }

    fn held(odom: &[OdomRecord]) -> impl Fn(f64) -> Pose2 + '_ {
        move |t| odom[odom.partition_point(|r| r.stamp <= t) - 1].pose
    }

    #[test]
    fn held_samples_take_the_odometry_at_their_stamp() {
        let odom = odometry();
        let mut lasers = scans(held(&odom));
        let before: f64 = lasers
            .iter()
            .map(|r| 0.4 * r.scan.stamp - r.odom.x)
            .sum::<f64>();
        assert!(
            before / lasers.len() as f64 > 0.02,
            "held samples lag by ~2.5 cm"
        );
        let c = check_and_interpolate(&odom, &mut lasers);
        assert!(c.should_interpolate(), "{c:?}");
        assert_eq!((c.moving_scans, c.held_scans), (45, 45));
        assert_eq!(c.scans_interpolated, 45);
        for r in &lasers {
            assert!((r.odom.x - 0.4 * r.scan.stamp).abs() < 1e-9, "{:?}", r.odom);
        }
    }

    #[test]
    fn interpolated_odometry_and_disordered_stamps_are_kept_as_written() {
        let odom = odometry();
        // the scans already carry the odometry at their stamp (FR079's kind of log)
        let mut lasers = scans(|t| Pose2::new(0.4 * t + 1e-3, 0.0, 0.0));
        let kept: Vec<Pose2> = lasers.iter().map(|r| r.odom).collect();
        let c = check_and_interpolate(&odom, &mut lasers);
        assert_eq!(
            (c.moving_scans, c.held_scans, c.scans_interpolated),
            (45, 0, 0)
        );
        assert!(lasers.iter().zip(&kept).all(|(r, k)| r.odom == *k));

        // held samples, but one scan stamped before its predecessor (Intel's bursts)
        let mut lasers = scans(held(&odom));
        lasers.swap(10, 11);
        let kept: Vec<Pose2> = lasers.iter().map(|r| r.odom).collect();
        let c = check_and_interpolate(&odom, &mut lasers);
        assert!(!c.stamps_ordered && c.scans_interpolated == 0, "{c:?}");
        assert!(lasers.iter().zip(&kept).all(|(r, k)| r.odom == *k));
        assert!(c.to_string().contains("backwards"), "{c}");
    }

    #[test]
    fn a_robot_standing_still_says_nothing_about_the_habit() {
        let mut odom = odometry();
        for r in odom.iter_mut() {
            r.pose = Pose2::new(1.0, 2.0, 0.3);
        }
        let mut lasers = scans(held(&odom));
        let c = check_and_interpolate(&odom, &mut lasers);
        assert_eq!((c.moving_scans, c.scans_interpolated), (0, 0));
    }
}
