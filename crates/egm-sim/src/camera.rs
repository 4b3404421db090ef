//! RGB-D camera model: a pinhole depth camera whose pixels are 3D rays cast against the
//! parts' extruded height bands, the walls and the floor (z = 0).
//!
//! Points are given in the camera frame with REP 103 *body* axes — x forward (along the
//! optical axis), y left, z up — not the optical frame (z forward, x right, y down). The
//! mount (`base_link` → camera) is a `Pose3`; a camera tilted down has a positive pitch.
//!
//! A 3D ray from the camera at height z0 is parametrised by its horizontal distance s:
//! z(s) = z0 + m·s. Its 2D shadow enters a footprint at s_in and leaves at s_out; it hits the
//! part's side if z(s_in) lies in the band, else the top cap (descending ray above the band)
//! or the bottom cap (ascending ray below it) if it reaches that height before s_out.

use crate::footprint::Geom;
use crate::polar_index::PolarIndex;
use egm_core::geometry::{normalize_angle, Pose3};
use egm_core::{EgmError, Pose2, Result};
use nalgebra::Vector3;
use rand::RngCore;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// An RGB-D camera (defaults: an Xtion-like depth camera at 160×120).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CameraConfig {
    pub name: String,
    /// Mounting in `base_link` (REP 103 body axes; pitch > 0 looks down).
    pub mount: Pose3,
    pub width: usize,
    pub height: usize,
    /// Intrinsics in pixels; pixel (u, v) looks along (1, -(u-cx)/fx, -(v-cy)/fy).
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Frames per second.
    pub rate: f64,
    /// Valid depth range along the optical axis (m).
    pub min_depth: f64,
    pub max_depth: f64,
    /// Depth noise σ = depth_noise_k · d² (m, d in m).
    pub depth_noise_k: f64,
    /// Probability that a pixel with a return is invalid anyway.
    pub invalid_prob: f64,
    /// true: keep all width·height points (row-major, NaN where invalid or no return);
    /// false: drop them and return only valid points.
    pub organized: bool,
}

impl Default for CameraConfig {
    fn default() -> Self {
        let (w, h) = (160usize, 120usize);
        // 58° × 45° field of view.
        let fx = (w as f64 / 2.0) / 29f64.to_radians().tan();
        let fy = (h as f64 / 2.0) / 22.5f64.to_radians().tan();
        CameraConfig {
            name: "camera".into(),
            mount: Pose3::default(),
            width: w,
            height: h,
            fx,
            fy,
            cx: (w as f64 - 1.0) / 2.0,
            cy: (h as f64 - 1.0) / 2.0,
            rate: 10.0,
            min_depth: 0.3,
            max_depth: 6.0,
            depth_noise_k: 0.0025,
            invalid_prob: 0.01,
            organized: false,
        }
    }
}

impl CameraConfig {
    pub fn validate(&self) -> Result<()> {
        let f = |field: &str| format!("camera {:?}.{field}", self.name);
        if !self.mount.is_finite() {
            return Err(EgmError::invalid(
                f("mount"),
                format!("{:?}", self.mount),
                "must be finite",
            ));
        }
        if self.width == 0 || self.height == 0 {
            return Err(EgmError::invalid(
                f("width x height"),
                format!("{}x{}", self.width, self.height),
                "must be > 0",
            ));
        }
        for (n, v) in [("fx", self.fx), ("fy", self.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(EgmError::invalid(f(n), v, "must be finite and > 0"));
            }
        }
        if !(self.cx.is_finite() && self.cy.is_finite()) {
            return Err(EgmError::invalid(
                f("cx/cy"),
                format!("{}/{}", self.cx, self.cy),
                "must be finite",
            ));
        }
        if !(self.rate.is_finite() && self.rate > 0.0) {
            return Err(EgmError::invalid(f("rate"), self.rate, "must be > 0"));
        }
        if !(self.min_depth >= 0.0 && self.max_depth > self.min_depth && self.max_depth.is_finite())
        {
            return Err(EgmError::invalid(
                f("max_depth"),
                self.max_depth,
                "need 0 <= min_depth < max_depth < inf",
            ));
        }
        if self.depth_noise_k.is_nan() || self.depth_noise_k < 0.0 {
            return Err(EgmError::invalid(
                f("depth_noise_k"),
                self.depth_noise_k,
                "must be >= 0",
            ));
        }
        if !(0.0..=1.0).contains(&self.invalid_prob) {
            return Err(EgmError::invalid(
                f("invalid_prob"),
                self.invalid_prob,
                "must be in [0, 1]",
            ));
        }
        Ok(())
    }
}

/// One depth frame as a point cloud in the camera frame.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraReading {
    pub sensor: String,
    pub mount: Pose3,
    pub stamp: f64,
    /// n×3 row-major (x, y, z) in the camera frame (REP 103 body axes).
    pub points: Vec<f32>,
    pub width: usize,
    pub height: usize,
    /// Whether `points` holds all width·height pixels (NaN rows for invalid ones).
    pub organized: bool,
    pub true_pose: Pose2,
    pub odom_pose: Pose2,
}

impl CameraReading {
    pub fn len(&self) -> usize {
        self.points.len() / 3
    }
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// Per-pixel constants in `base_link`, computed once from the mount and intrinsics.
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_table_is_standard_normal() {
        let t = normal_table();
        let n = t.len() as f64;
        let mean = t.iter().map(|&v| v as f64).sum::<f64>() / n;
        let var = t.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
        assert!(
            mean.abs() < 1e-6 && (var - 1.0).abs() < 1e-3,
            "{mean} {var}"
        );
        assert!((inv_normal_cdf(0.975) - 1.959_964).abs() < 1e-5);
        assert!((inv_normal_cdf(0.001) + 3.090_232).abs() < 1e-5);
    }
}

#[derive(Clone, Copy)]
struct PixelRay {
    /// Unit horizontal direction in `base_link`.
    ux: f64,
    uy: f64,
    /// Height gained per metre of horizontal travel.
    slope: f64,
    /// depth = s · inv_h.
    inv_h: f64,
    /// Bearing relative to the camera's horizontal heading.
    rel: f64,
    /// Camera-frame direction (1, a, b).
    a: f32,
    b: f32,
}

/// Quantiles of N(0, 1) at (i + ½)/2¹⁶: one table lookup per pixel draws the depth noise
/// (inverse-CDF sampling on a 65536-level grid), much cheaper than a ziggurat call.
/// Built once, shared by all cameras.
fn normal_table() -> &'static [f32] {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        (0..1usize << 16)
            .map(|i| inv_normal_cdf((i as f64 + 0.5) / 65536.0) as f32)
            .collect()
    })
}

/// Φ⁻¹(p) by Acklam's rational approximation (relative error < 1.2e-9).
fn inv_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

pub struct Camera {
    pub cfg: CameraConfig,
    normal: &'static [f32],
    pix: Vec<PixelRay>,
    heading: f64,
    max_s: f64,
    index: PolarIndex,
    rng: ChaCha8Rng,
    pub next_due: f64,
}

impl Camera {
    pub fn new(cfg: CameraConfig, rng: ChaCha8Rng) -> Result<Camera> {
        cfg.validate()?;
        let iso = cfg.mount.to_isometry();
        let fwd = iso.rotation * Vector3::x();
        let heading = if fwd.x.hypot(fwd.y) > 1e-6 {
            fwd.y.atan2(fwd.x)
        } else {
            cfg.mount.yaw
        };
        let mut pix = Vec::with_capacity(cfg.width * cfg.height);
        let (mut lo, mut hi, mut max_h) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        for v in 0..cfg.height {
            for u in 0..cfg.width {
                let a = -(u as f64 - cfg.cx) / cfg.fx;
                let b = -(v as f64 - cfg.cy) / cfg.fy;
                let d = iso.rotation * Vector3::new(1.0, a, b);
                // A ray straight up or down has no bearing: nudge it so it still works.
                let h = d.x.hypot(d.y).max(1e-9);
                let (ux, uy) = if d.x.hypot(d.y) > 1e-9 {
                    (d.x / h, d.y / h)
                } else {
                    (heading.cos(), heading.sin())
                };
                let rel = normalize_angle(uy.atan2(ux) - heading);
                lo = lo.min(rel);
                hi = hi.max(rel);
                max_h = max_h.max(h);
                pix.push(PixelRay {
                    ux,
                    uy,
                    slope: d.z / h,
                    inv_h: 1.0 / h,
                    rel,
                    a: a as f32,
                    b: b as f32,
                });
            }
        }
        let index = PolarIndex::new(lo - 1e-6, hi + 1e-6, 2 * cfg.width);
        Ok(Camera {
            normal: normal_table(),
            max_s: cfg.max_depth * max_h,
            cfg,
            pix,
            heading,
            index,
            rng,
            next_due: 0.0,
        })
    }

    /// Renders one depth frame from robot pose `robot`; returns the flat n×3 points.
    pub fn capture(&mut self, geoms: &[Geom], robot: &Pose2) -> Vec<f32> {
        let m = &self.cfg.mount;
        let (ox, oy) = robot.transform_point(m.x, m.y);
        let z0 = m.z;
        let yaw = robot.theta + self.heading;
        self.index.build(ox, oy, yaw, geoms, self.max_s, |_| true);
        let (st, ct) = robot.theta.sin_cos();
        let organized = self.cfg.organized;
        let (dmin, dmax) = (self.cfg.min_depth, self.cfg.max_depth);
        let k = self.cfg.depth_noise_k;
        // Invalid-pixel draw as an integer compare: cheaper than a float per pixel.
        let p_inv = self.cfg.invalid_prob;
        let inv_threshold = (p_inv * u32::MAX as f64) as u32;
        let mut out = Vec::with_capacity(self.pix.len() * 3);
        for p in &self.pix {
            let ux = ct * p.ux - st * p.uy;
            let uy = st * p.ux + ct * p.uy;
            let s_max = dmax / p.inv_h;
            let mut best = s_max;
            let mut hit = false;
            if p.slope < 0.0 {
                let s_floor = -z0 / p.slope;
                if s_floor < best {
                    best = s_floor;
                    hit = true;
                }
            }
            for &(near, gi) in self.index.bin(p.rel) {
                if near >= best {
                    break;
                }
                let g = &geoms[gi as usize];
                let Some((s_in, s_out)) = g.ray_interval(ox, oy, ux, uy) else {
                    continue;
                };
                if s_out < 0.0 {
                    continue;
                }
                let se = s_in.max(0.0);
                if se >= best {
                    continue;
                }
                let z = z0 + p.slope * se;
                let s_hit = if z >= g.z_min && z <= g.z_max {
                    se
                } else if z > g.z_max && p.slope < 0.0 {
                    (g.z_max - z0) / p.slope
                } else if z < g.z_min && p.slope > 0.0 {
                    (g.z_min - z0) / p.slope
                } else {
                    continue;
                };
                if s_hit <= s_out && s_hit < best {
                    best = s_hit;
                    hit = true;
                }
            }
            let mut depth = best * p.inv_h;
            let mut valid = hit && depth >= dmin;
            if valid && (p_inv > 0.0 || k > 0.0) {
                // One draw per pixel: low 32 bits decide invalidity, high 16 pick the noise.
                let bits = self.rng.next_u64();
                if p_inv > 0.0 && (bits as u32) < inv_threshold {
                    valid = false;
                } else if k > 0.0 {
                    let n = self.normal[(bits >> 48) as usize] as f64;
                    depth += k * depth * depth * n;
                    valid = depth >= dmin && depth <= dmax;
                }
            }
            if valid {
                let d = depth as f32;
                out.extend_from_slice(&[d, d * p.a, d * p.b]);
            } else if organized {
                out.extend_from_slice(&[f32::NAN; 3]);
            }
        }
        out
    }
}
