//! The odometry motion model of GMapping: the relative motion (dx, dy, dθ) measured by the
//! wheels, perturbed per axis with noise proportional to the motion.

use crate::error::Result;
use crate::geometry::{normalize_angle, Pose2};
use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct MotionModel {
    /// Translation noise from translation (GMapping `srr`).
    pub srr: f64,
    /// Translation noise from rotation (`srt`).
    pub srt: f64,
    /// Rotation noise from translation (`str`).
    pub str: f64,
    /// Rotation noise from rotation (`stt`).
    pub stt: f64,
}

/// The defaults reproduce the noise that GMapping's code applies with its defaults
/// (srr 0.1, srt 0.2, str 0.1, stt 0.2): its sampler uses `srt` for the rotation noise
/// from translation and `str` for the translation noise from rotation, the reverse of its
/// documentation. Here the names mean what the documentation says, so the values swap.
impl Default for MotionModel {
    fn default() -> Self {
        MotionModel {
            srr: 0.1,
            srt: 0.1,
            str: 0.2,
            stt: 0.2,
        }
    }
}

impl MotionModel {
    pub fn validate(&self) -> Result<()> {
        for (n, v) in [
            ("motion.srr", self.srr),
            ("motion.srt", self.srt),
            ("motion.str", self.str),
            ("motion.stt", self.stt),
        ] {
            crate::check::non_negative(n, v)?;
        }
        Ok(())
    }

    /// The standard deviation (rad) of the heading noise [`MotionModel::sample`] adds to a
    /// motion by `delta`.
    pub fn heading_sigma(&self, delta: &Pose2) -> f64 {
        self.stt * delta.theta.abs() + self.str * delta.x.hypot(delta.y)
    }

    /// Draws a pose after moving by `delta` (in the robot frame) from `pose`.
    pub fn sample(&self, pose: &Pose2, delta: &Pose2, rng: &mut impl Rng) -> Pose2 {
        let mut g = || rng.sample::<f64, _>(StandardNormal);
        let (ax, ay, at) = (delta.x.abs(), delta.y.abs(), delta.theta.abs());
        // Lateral slip is smaller than longitudinal: 0.3 · srr across the motion.
        let sx = self.srr * ax + self.srt * at + 0.3 * self.srr * ay;
        let sy = self.srr * ay + self.srt * at + 0.3 * self.srr * ax;
        let st = self.heading_sigma(delta);
        let noisy = Pose2::new(
            delta.x + sx * g(),
            delta.y + sy * g(),
            normalize_angle(delta.theta + st * g()),
        );
        pose.compose(&noisy)
    }
}
