//! Odometry motion model of ROS amcl, `odom_model_type: diff` (Thrun et al.,
//! *Probabilistic Robotics*, table 5.6): the odometry step is split into rot1 · trans · rot2,
//! each perturbed by zero-mean Gaussian noise whose variance mixes rotation and translation.

use crate::geometry::{normalize_angle, Pose2};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// The decomposed odometry increment, shared by all particles of one update.
#[derive(Debug, Clone, Copy)]
pub struct OdomStep {
    rot1: f64,
    trans: f64,
    rot2: f64,
    // Noise scales; forward and backward motion are treated alike.
    sd_rot1: f64,
    sd_trans: f64,
    sd_rot2: f64,
}

impl OdomStep {
    /// From the odometry poses before (`old`) and after (`new`) the step, with
    /// amcl's `odom_alpha1..4`: alpha1 rotation from rotation, alpha2 rotation from
    /// translation, alpha3 translation from translation, alpha4 translation from rotation.
    pub fn new(old: &Pose2, new: &Pose2, alpha: [f64; 4]) -> Self {
        let dx = new.x - old.x;
        let dy = new.y - old.y;
        let trans = dx.hypot(dy);
        // Below 1 cm the heading of the step is noise: attribute everything to rot2.
        let rot1 = if trans < 0.01 {
            0.0
        } else {
            normalize_angle(dy.atan2(dx) - old.theta)
        };
        let rot2 = normalize_angle(new.theta - old.theta - rot1);
        let fold = |a: f64| {
            normalize_angle(a)
                .abs()
                .min(normalize_angle(a - std::f64::consts::PI).abs())
        };
        let r1n = fold(rot1);
        let r2n = fold(rot2);
        let [a1, a2, a3, a4] = alpha;
        OdomStep {
            rot1,
            trans,
            rot2,
            sd_rot1: (a1 * r1n * r1n + a2 * trans * trans).sqrt(),
            sd_trans: (a3 * trans * trans + a4 * r1n * r1n + a4 * r2n * r2n).sqrt(),
            sd_rot2: (a1 * r2n * r2n + a2 * trans * trans).sqrt(),
        }
    }

    /// Moves `pose` by one noisy sample of this step.
    #[inline]
    pub fn sample<R: Rng>(&self, pose: &mut Pose2, rng: &mut R) {
        let n = |rng: &mut R| -> f64 { StandardNormal.sample(rng) };
        let rot1 = normalize_angle(self.rot1 - self.sd_rot1 * n(rng));
        let trans = self.trans - self.sd_trans * n(rng);
        let rot2 = normalize_angle(self.rot2 - self.sd_rot2 * n(rng));
        let heading = pose.theta + rot1;
        pose.x += trans * heading.cos();
        pose.y += trans * heading.sin();
        pose.theta = normalize_angle(pose.theta + rot1 + rot2);
    }

    pub fn translation(&self) -> f64 {
        self.trans
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn noise_free_step_reproduces_odometry() {
        let old = Pose2::new(1.0, 2.0, 0.3);
        let new = Pose2::new(1.5, 2.2, 0.9);
        let step = OdomStep::new(&old, &new, [0.0; 4]);
        let mut p = Pose2::new(-3.0, 0.0, 0.3 + 1.0);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        step.sample(&mut p, &mut rng);
        // The same relative motion applied in the particle's frame.
        let expect = Pose2::new(-3.0, 0.0, 1.3).compose(&new.relative_to(&old));
        assert!((p.x - expect.x).abs() < 1e-9 && (p.y - expect.y).abs() < 1e-9);
        assert!((p.theta - expect.theta).abs() < 1e-9);
    }

    #[test]
    fn spread_grows_with_alpha3() {
        let old = Pose2::new(0.0, 0.0, 0.0);
        let new = Pose2::new(1.0, 0.0, 0.0);
        let spread = |a3: f64| {
            let step = OdomStep::new(&old, &new, [0.0, 0.0, a3, 0.0]);
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let xs: Vec<f64> = (0..2000)
                .map(|_| {
                    let mut p = Pose2::IDENTITY;
                    step.sample(&mut p, &mut rng);
                    p.x
                })
                .collect();
            let m = xs.iter().sum::<f64>() / xs.len() as f64;
            (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / xs.len() as f64).sqrt()
        };
        let s = spread(0.04); // sd = 0.2 m for a 1 m step
        assert!((s - 0.2).abs() < 0.02, "sd {s}");
        assert!(spread(0.0) < 1e-12);
    }
}
