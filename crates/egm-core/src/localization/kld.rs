//! KLD-sampling (Fox, 2003): how many particles are enough so that, with probability
//! `1 − δ`, the KL divergence between the sample-based and the true posterior stays below
//! `kld_err`, given that the samples so far fell into `k` histogram bins.

use crate::geometry::Pose2;
use std::collections::HashSet;

/// Bin of a pose in the (x, y, θ) histogram.
pub type Bin = (i32, i32, i32);

#[inline]
pub fn bin_of(p: &Pose2, size: [f64; 3]) -> Bin {
    (
        (p.x / size[0]).floor() as i32,
        (p.y / size[1]).floor() as i32,
        (p.theta / size[2]).floor() as i32,
    )
}

/// Wilson–Hilferty approximation of the χ² quantile, as in ROS amcl's `pf_resample_limit`:
/// `n = (k−1)/(2ε) · (1 − 2/(9(k−1)) + √(2/(9(k−1)))·z)³`, clamped to `[min, max]`.
/// `z` is used as given (ROS passes `kld_z` = 0.99 straight in). A single occupied bin
/// carries no uncertainty, so `k ≤ 1` asks for `min` (ROS asks for `max` there, which
/// makes a collapsed cloud grow back to the maximum).
pub fn kld_limit(k: usize, err: f64, z: f64, min: usize, max: usize) -> usize {
    if k <= 1 {
        return min;
    }
    let km1 = (k - 1) as f64;
    let b = 2.0 / (9.0 * km1);
    let x = 1.0 - b + b.sqrt() * z;
    let n = (km1 / (2.0 * err) * x * x * x).ceil();
    if !n.is_finite() {
        return max;
    }
    (n as usize).clamp(min, max)
}

/// The occupied bins while a new particle set is drawn.
#[derive(Debug, Default, Clone)]
pub struct BinCounter {
    bins: HashSet<Bin>,
}

impl BinCounter {
    pub fn clear(&mut self) {
        self.bins.clear();
    }

    /// Adds a sample; returns the number of occupied bins.
    pub fn insert(&mut self, p: &Pose2, size: [f64; 3]) -> usize {
        self.bins.insert(bin_of(p, size));
        self.bins.len()
    }

    pub fn len(&self) -> usize {
        self.bins.len()
    }

    pub fn is_empty(&self) -> bool {
        self.bins.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limit_grows_with_bins_and_is_clamped() {
        let a = kld_limit(10, 0.01, 0.99, 100, 5000);
        let b = kld_limit(100, 0.01, 0.99, 100, 5000);
        assert!(b > a, "{a} {b}");
        assert_eq!(kld_limit(1, 0.01, 0.99, 100, 5000), 100);
        assert_eq!(kld_limit(100_000, 0.01, 0.99, 100, 5000), 5000);
        // Looser error bound, fewer particles.
        assert!(kld_limit(100, 0.05, 0.99, 1, 100_000) < kld_limit(100, 0.01, 0.99, 1, 100_000));
    }
}
