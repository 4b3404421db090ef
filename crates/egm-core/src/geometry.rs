//! Planar rigid transforms (SE(2)) with the ⊕/⊖ algebra of the SLAM literature.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Wrap an angle to (-π, π].
#[inline]
pub fn normalize_angle(a: f64) -> f64 {
    let mut a = a % (2.0 * PI);
    if a > PI {
        a -= 2.0 * PI;
    } else if a <= -PI {
        a += 2.0 * PI;
    }
    a
}

/// A pose (x, y, θ) of a frame in its parent frame: metres and radians.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

impl Pose2 {
    pub const IDENTITY: Pose2 = Pose2 {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
    };

    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Pose2 { x, y, theta }
    }

    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }

    /// `self ⊕ other`: `other` expressed in `self`'s frame, moved to the parent frame.
    #[inline]
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2 {
            x: self.x + c * other.x - s * other.y,
            y: self.y + s * other.x + c * other.y,
            theta: normalize_angle(self.theta + other.theta),
        }
    }

    #[inline]
    pub fn inverse(&self) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2 {
            x: -c * self.x - s * self.y,
            y: s * self.x - c * self.y,
            theta: normalize_angle(-self.theta),
        }
    }

    /// `self ⊖ base` = `base⁻¹ ⊕ self`: this pose seen from `base`.
    #[inline]
    pub fn relative_to(&self, base: &Pose2) -> Pose2 {
        base.inverse().compose(self)
    }

    /// A point given in this frame, expressed in the parent frame.
    #[inline]
    pub fn transform_point(&self, px: f64, py: f64) -> (f64, f64) {
        let (s, c) = self.theta.sin_cos();
        (self.x + c * px - s * py, self.y + s * px + c * py)
    }

    pub fn translation_norm(&self) -> f64 {
        self.x.hypot(self.y)
    }

    /// The pose a fraction `t` of the way from `self` to `other`: position linearly,
    /// heading along the shorter turn (t = 0: `self`, t = 1: `other`, wrapped).
    pub fn interpolate(&self, other: &Pose2, t: f64) -> Pose2 {
        Pose2::new(
            self.x + t * (other.x - self.x),
            self.y + t * (other.y - self.y),
            normalize_angle(self.theta + t * normalize_angle(other.theta - self.theta)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compose_inverse_is_identity() {
        let p = Pose2::new(1.0, -2.0, 0.7);
        let q = p.compose(&p.inverse());
        assert!(q.x.abs() < 1e-12 && q.y.abs() < 1e-12 && q.theta.abs() < 1e-12);
    }

    #[test]
    fn interpolate_takes_the_shorter_turn() {
        let a = Pose2::new(0.0, 2.0, 3.0);
        let b = Pose2::new(4.0, -2.0, -3.0); // 0.28 rad from `a` across ±π
        assert_eq!(a.interpolate(&b, 0.0), a);
        let end = a.interpolate(&b, 1.0);
        assert!((end.x - 4.0).abs() < 1e-12 && (end.theta + 3.0).abs() < 1e-12);
        let mid = a.interpolate(&b, 0.5);
        assert!((mid.x - 2.0).abs() < 1e-12 && mid.y.abs() < 1e-12);
        assert!((mid.theta.abs() - std::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn relative_to_undoes_compose() {
        let a = Pose2::new(3.0, 1.0, 2.5);
        let d = Pose2::new(0.4, -0.1, 0.3);
        let b = a.compose(&d);
        let r = b.relative_to(&a);
        assert!((r.x - d.x).abs() < 1e-12 && (r.y - d.y).abs() < 1e-12);
        assert!((r.theta - d.theta).abs() < 1e-12);
    }

    #[test]
    fn normalize_wraps() {
        assert!((normalize_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((normalize_angle(-PI) - PI).abs() < 1e-12);
        assert!(normalize_angle(0.5) == 0.5);
    }
}

/// A sensor mounting in 3D: position (m) and roll/pitch/yaw (rad, applied yaw·pitch·roll)
/// of the sensor frame in `base_link`. Sensor frames follow REP 103 body axes
/// (x forward, y left, z up), so a camera tilted down has a positive pitch.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
}

impl Pose3 {
    pub fn is_finite(&self) -> bool {
        [self.x, self.y, self.z, self.roll, self.pitch, self.yaw]
            .iter()
            .all(|v| v.is_finite())
    }

    pub fn to_isometry(&self) -> nalgebra::Isometry3<f64> {
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(self.x, self.y, self.z),
            nalgebra::UnitQuaternion::from_euler_angles(self.roll, self.pitch, self.yaw),
        )
    }

    /// The planar part (x, y, yaw), for sensors mounted level.
    pub fn to_pose2(&self) -> Pose2 {
        Pose2::new(self.x, self.y, self.yaw)
    }
}
