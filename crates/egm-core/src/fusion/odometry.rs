//! Where the robot was at a given time, for motion compensation in the merger: an input
//! stamped `t_i` is moved to the output time `t` with `odom(t)⁻¹ ⊕ odom(t_i)`.
//! Any `Fn(f64) -> Option<Pose2>` is an odometry source; [`OdometryBuffer`] interpolates
//! a list of `(stamp, pose)` samples; [`NoMotion`] says the robot stood still.

use crate::error::{EgmError, Result};
use crate::geometry::Pose2;
use std::collections::VecDeque;

/// A pose of `base_link` in `odom` at time `t`, or `None` when unknown.
pub trait Odometry {
    fn pose_at(&self, t: f64) -> Option<Pose2>;
}

impl<F: Fn(f64) -> Option<Pose2>> Odometry for F {
    fn pose_at(&self, t: f64) -> Option<Pose2> {
        self(t)
    }
}

/// The robot does not move (no compensation).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoMotion;

impl Odometry for NoMotion {
    fn pose_at(&self, _t: f64) -> Option<Pose2> {
        Some(Pose2::IDENTITY)
    }
}

/// The motion from time `from` to time `to` as seen from the robot at `to`
/// (`odom(to)⁻¹ ⊕ odom(from)`): maps points in `base_link@from` to `base_link@to`.
pub fn delta_between(odom: &dyn Odometry, from: f64, to: f64) -> Option<Pose2> {
    let a = odom.pose_at(from)?;
    let b = odom.pose_at(to)?;
    Some(a.relative_to(&b))
}

/// A bounded, time-ordered list of odometry samples with linear interpolation (the angle
/// along the shorter way) and a short linear extrapolation past either end.
#[derive(Debug, Clone)]
pub struct OdometryBuffer {
    samples: VecDeque<(f64, Pose2)>,
    capacity: usize,
    /// How far (s) past the first/last sample a query may be extrapolated.
    pub max_extrapolation: f64,
}

impl OdometryBuffer {
    pub fn new(capacity: usize, max_extrapolation: f64) -> Result<Self> {
        if capacity < 2 {
            return Err(EgmError::invalid(
                "odometry.capacity",
                capacity,
                "must be ≥ 2",
            ));
        }
        if !(max_extrapolation.is_finite() && max_extrapolation >= 0.0) {
            return Err(EgmError::invalid(
                "odometry.max_extrapolation",
                max_extrapolation,
                "must be finite and ≥ 0",
            ));
        }
        Ok(OdometryBuffer {
            samples: VecDeque::with_capacity(capacity),
            capacity,
            max_extrapolation,
        })
    }

    /// Appends a sample; stamps must increase strictly and poses be finite.
    pub fn push(&mut self, t: f64, pose: Pose2) -> Result<()> {
        if !t.is_finite() {
            return Err(EgmError::invalid("odometry.stamp", t, "must be finite"));
        }
        if !pose.is_finite() {
            return Err(EgmError::invalid(
                "odometry.pose",
                format!("({}, {}, {})", pose.x, pose.y, pose.theta),
                "must be finite",
            ));
        }
        if let Some(&(last, _)) = self.samples.back() {
            if t <= last {
                return Err(EgmError::invalid(
                    "odometry.stamp",
                    t,
                    format!("must be after the previous sample ({last})"),
                ));
            }
        }
        if self.samples.len() == self.capacity {
            self.samples.pop_front();
        }
        self.samples.push_back((t, pose));
        Ok(())
    }

    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    pub fn clear(&mut self) {
        self.samples.clear();
    }
}

impl Odometry for OdometryBuffer {
    fn pose_at(&self, t: f64) -> Option<Pose2> {
        let n = self.samples.len();
        if n == 0 || !t.is_finite() {
            return None;
        }
        let (t0, p0) = self.samples[0];
        let tn = self.samples[n - 1].0;
        if n == 1 {
            return ((t - t0).abs() <= self.max_extrapolation).then_some(p0);
        }
        if t < t0 - self.max_extrapolation || t > tn + self.max_extrapolation {
            return None;
        }
        // The segment holding t (or the end segment for extrapolation).
        let j = self
            .samples
            .partition_point(|&(ts, _)| ts <= t)
            .clamp(1, n - 1);
        let (ta, pa) = self.samples[j - 1];
        let (tb, pb) = self.samples[j];
        Some(pa.interpolate(&pb, (t - ta) / (tb - ta)))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may panic
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_extrapolates_a_little() {
        let mut b = OdometryBuffer::new(10, 0.2).unwrap();
        b.push(0.0, Pose2::new(0.0, 0.0, 3.0)).unwrap();
        b.push(1.0, Pose2::new(1.0, 0.0, -3.0)).unwrap();
        let p = b.pose_at(0.5).unwrap();
        assert!((p.x - 0.5).abs() < 1e-12);
        // Across ±π the short way: halfway between 3.0 and -3.0 is ±π.
        assert!((p.theta.abs() - std::f64::consts::PI).abs() < 1e-9);
        assert!((b.pose_at(1.1).unwrap().x - 1.1).abs() < 1e-12);
        assert!(b.pose_at(1.3).is_none());
        assert!(b.push(0.5, Pose2::IDENTITY).is_err());
        assert!(b.push(2.0, Pose2::new(f64::NAN, 0.0, 0.0)).is_err());
    }

    #[test]
    fn delta_moves_points_to_the_later_frame() {
        // The robot drives 1 m forward between t=0 and t=1: a wall 3 m ahead at t=0 is
        // 2 m ahead at t=1.
        let odom = |t: f64| Some(Pose2::new(t, 0.0, 0.0));
        let d = delta_between(&odom, 0.0, 1.0).unwrap();
        let (x, _) = d.transform_point(3.0, 0.0);
        assert!((x - 2.0).abs() < 1e-12);
    }

    #[test]
    fn capacity_drops_oldest() {
        let mut b = OdometryBuffer::new(2, 0.0).unwrap();
        for k in 0..5 {
            b.push(k as f64, Pose2::new(k as f64, 0.0, 0.0)).unwrap();
        }
        assert_eq!(b.len(), 2);
        assert!(b.pose_at(1.0).is_none());
        assert!((b.pose_at(3.5).unwrap().x - 3.5).abs() < 1e-12);
    }
}
