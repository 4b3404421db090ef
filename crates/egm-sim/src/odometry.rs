//! Wheel odometry with motion-proportional noise that drifts (ground truth kept apart).
//!
//! The noise follows the odometry model of Thrun et al. (as ROS amcl's `odom_alpha1..4`),
//! written per unit of motion so that the drift does not depend on the physics step:
//! each increment (δtrans forward, δrot) is corrupted as
//!   δrot'   = δrot·(1+scale_rot)     + N(0, alpha1·|δrot| + alpha2·|δtrans|)
//!   δtrans' = δtrans·(1+scale_trans) + N(0, alpha3·|δtrans| + alpha4·|δrot|)
//! (variances in rad² and m² per rad or m travelled). Wheels only see motion along the
//! heading and about the vertical: a sideways push in a collision is not measured.

use egm_core::geometry::normalize_angle;
use egm_core::Pose2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Odometry noise; all zero gives perfect odometry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OdometryConfig {
    /// Rotation noise from rotation (rad² per rad turned).
    pub alpha1: f64,
    /// Rotation noise from translation (rad² per m driven).
    pub alpha2: f64,
    /// Translation noise from translation (m² per m driven).
    pub alpha3: f64,
    /// Translation noise from rotation (m² per rad turned).
    pub alpha4: f64,
    /// Systematic relative error of the measured distance (wheel radius mismatch).
    pub scale_trans: f64,
    /// Systematic relative error of the measured rotation (wheel base mismatch).
    pub scale_rot: f64,
}

impl Default for OdometryConfig {
    fn default() -> Self {
        // About 1–2 % of distance travelled in position over tens of metres, a few degrees per
        // turn: a typical indoor differential-drive base.
        OdometryConfig {
            alpha1: 5e-4,
            alpha2: 2e-5,
            alpha3: 1e-4,
            alpha4: 1e-5,
            scale_trans: 0.005,
            scale_rot: 0.005,
        }
    }
}

impl OdometryConfig {
    /// No noise, no bias.
    pub fn perfect() -> Self {
        OdometryConfig {
            alpha1: 0.0,
            alpha2: 0.0,
            alpha3: 0.0,
            alpha4: 0.0,
            scale_trans: 0.0,
            scale_rot: 0.0,
        }
    }
}

/// Integrates noisy increments of the true motion into the `odom` pose.
pub struct Odometry {
    pub cfg: OdometryConfig,
    pose: Pose2,
    /// Distance driven (true, m) and angle turned (true, rad) so far.
    pub distance: f64,
    pub turned: f64,
    rng: ChaCha8Rng,
}

impl Odometry {
    pub fn new(cfg: OdometryConfig, start: Pose2, rng: ChaCha8Rng) -> Odometry {
        Odometry {
            cfg,
            pose: start,
            distance: 0.0,
            turned: 0.0,
            rng,
        }
    }

    /// Restarts the integration at `pose` (the noise stream goes on).
    pub fn reset(&mut self, pose: Pose2) {
        self.pose = pose;
    }

    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// Adds the true motion from `prev` to `next` (both in `map`).
    pub fn update(&mut self, prev: &Pose2, next: &Pose2) {
        let d = next.relative_to(prev);
        let dtrans = d.x; // the forward part; the sideways part is invisible to the wheels
        let drot = d.theta;
        self.distance += dtrans.abs();
        self.turned += drot.abs();
        let c = &self.cfg;
        let var_rot = (c.alpha1 * drot.abs() + c.alpha2 * dtrans.abs()).max(0.0);
        let var_trans = (c.alpha3 * dtrans.abs() + c.alpha4 * drot.abs()).max(0.0);
        let n1: f64 = self.rng.sample(StandardNormal);
        let n2: f64 = self.rng.sample(StandardNormal);
        let rot = drot * (1.0 + c.scale_rot) + var_rot.sqrt() * n1;
        let trans = dtrans * (1.0 + c.scale_trans) + var_trans.sqrt() * n2;
        // Arc approximated by its chord at the mid heading.
        let inc = Pose2::new(trans * (rot / 2.0).cos(), trans * (rot / 2.0).sin(), rot);
        self.pose = self.pose.compose(&inc);
        self.pose.theta = normalize_angle(self.pose.theta);
    }
}
