//! 2D LiDAR model: beams in a horizontal plane at the mount height; a beam hits walls and the
//! parts whose height band contains that height.
//!
//! Output follows REP 117: +inf = no return within `range_max`, -inf = closer than
//! `range_min`, NaN = a dropout (an invalid reading the sensor flags).

use crate::footprint::Geom;
use crate::polar_index::PolarIndex;
use egm_core::geometry::Pose3;
use egm_core::{EgmError, LaserScan, Pose2, Result};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// A 2D LiDAR (defaults: a SICK TiM571-like scanner as on Tiago's base).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LidarConfig {
    pub name: String,
    /// Mounting in `base_link`; only x, y, z (height of the scan plane) and yaw are used.
    pub mount: Pose3,
    /// Field of view (rad), centred on the mount's x axis.
    pub fov: f64,
    /// Number of beams (the first at -fov/2, the last at +fov/2).
    pub beams: usize,
    /// Scans per second.
    pub rate: f64,
    pub range_min: f64,
    pub range_max: f64,
    /// Gaussian range noise σ (m).
    pub noise_sigma: f64,
    /// Probability that a beam drops out (reported as NaN).
    pub dropout_prob: f64,
}

impl Default for LidarConfig {
    fn default() -> Self {
        LidarConfig {
            name: "lidar".into(),
            mount: Pose3::default(),
            fov: 270f64.to_radians(),
            beams: 811,
            rate: 15.0,
            range_min: 0.05,
            range_max: 25.0,
            noise_sigma: 0.015,
            dropout_prob: 0.002,
        }
    }
}

impl LidarConfig {
    pub fn validate(&self) -> Result<()> {
        let f = |field: &str| format!("lidar {:?}.{field}", self.name);
        if !self.mount.is_finite() {
            return Err(EgmError::invalid(
                f("mount"),
                format!("{:?}", self.mount),
                "must be finite",
            ));
        }
        if !(self.fov > 0.0 && self.fov <= 2.0 * std::f64::consts::PI) {
            return Err(EgmError::invalid(f("fov"), self.fov, "must be in (0, 2π]"));
        }
        if self.beams < 2 {
            return Err(EgmError::invalid(
                f("beams"),
                self.beams,
                "needs at least 2 beams",
            ));
        }
        if !(self.rate.is_finite() && self.rate > 0.0) {
            return Err(EgmError::invalid(f("rate"), self.rate, "must be > 0"));
        }
        if !(self.range_min >= 0.0 && self.range_max > self.range_min && self.range_max.is_finite())
        {
            return Err(EgmError::invalid(
                f("range_max"),
                self.range_max,
                "need 0 <= range_min < range_max < inf",
            ));
        }
        if self.noise_sigma.is_nan() || self.noise_sigma < 0.0 {
            return Err(EgmError::invalid(
                f("noise_sigma"),
                self.noise_sigma,
                "must be >= 0",
            ));
        }
        if !(0.0..=1.0).contains(&self.dropout_prob) {
            return Err(EgmError::invalid(
                f("dropout_prob"),
                self.dropout_prob,
                "must be in [0, 1]",
            ));
        }
        Ok(())
    }
}

/// One scan with where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct LidarReading {
    pub sensor: String,
    pub mount: Pose3,
    /// The scan in the sensor frame; `scan.stamp` is the capture time.
    pub scan: LaserScan,
    /// Robot poses at capture: ground truth and wheel odometry.
    pub true_pose: Pose2,
    pub odom_pose: Pose2,
}

/// A LiDAR with its buffers and noise stream.
pub struct Lidar {
    pub cfg: LidarConfig,
    cos_sin: Vec<(f64, f64)>,
    index: PolarIndex,
    rng: ChaCha8Rng,
    pub next_due: f64,
}

impl Lidar {
    pub fn new(cfg: LidarConfig, rng: ChaCha8Rng) -> Result<Lidar> {
        cfg.validate()?;
        let inc = cfg.fov / (cfg.beams - 1) as f64;
        let amin = -cfg.fov / 2.0;
        let cos_sin = (0..cfg.beams)
            .map(|i| {
                let a = amin + inc * i as f64;
                (a.cos(), a.sin())
            })
            .collect();
        let index = PolarIndex::new(amin - 1e-6, -amin + 1e-6, (cfg.beams / 2).max(1));
        Ok(Lidar {
            cfg,
            cos_sin,
            index,
            rng,
            next_due: 0.0,
        })
    }

    /// Scans the world from robot pose `robot` at time `stamp`.
    pub fn capture(&mut self, geoms: &[Geom], robot: &Pose2, stamp: f64) -> LaserScan {
        let m = &self.cfg.mount;
        let (ox, oy) = robot.transform_point(m.x, m.y);
        let yaw = robot.theta + m.yaw;
        let z = m.z;
        let rmax = self.cfg.range_max;
        self.index
            .build(ox, oy, yaw, geoms, rmax, |g| g.z_min <= z && z <= g.z_max);
        let (sy, cy) = yaw.sin_cos();
        let inc = self.cfg.fov / (self.cfg.beams - 1) as f64;
        let amin = -self.cfg.fov / 2.0;
        let mut ranges = Vec::with_capacity(self.cfg.beams);
        for (i, &(ca, sa)) in self.cos_sin.iter().enumerate() {
            let ux = cy * ca - sy * sa;
            let uy = sy * ca + cy * sa;
            let mut best = rmax;
            for &(near, gi) in self.index.bin(amin + inc * i as f64) {
                if near >= best {
                    break;
                }
                if let Some((s_in, s_out)) = geoms[gi as usize].ray_interval(ox, oy, ux, uy) {
                    if s_out >= 0.0 {
                        best = best.min(s_in.max(0.0));
                    }
                }
            }
            let r = if best >= rmax {
                f32::INFINITY
            } else if self.cfg.dropout_prob > 0.0 && self.rng.gen::<f64>() < self.cfg.dropout_prob {
                f32::NAN
            } else {
                let n: f64 = self.rng.sample(StandardNormal);
                let r = best + self.cfg.noise_sigma * n;
                if r < self.cfg.range_min {
                    f32::NEG_INFINITY
                } else if r >= rmax {
                    f32::INFINITY
                } else {
                    r as f32
                }
            };
            ranges.push(r);
        }
        LaserScan {
            stamp,
            angle_min: amin as f32,
            angle_increment: inc as f32,
            range_min: self.cfg.range_min as f32,
            range_max: self.cfg.range_max as f32,
            ranges,
        }
    }
}
