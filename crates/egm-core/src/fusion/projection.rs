//! Point cloud → LaserScan (PC2LS, paper §3.1 eqs. 5–6), with the parameters of ROS
//! pointcloud_to_laserscan so a user's launch-file values carry over.
//!
//! Each point (sensor frame, REP 103 axes) is moved into `base_link` with the sensor's 3D
//! mounting, kept when `min_height ≤ z ≤ max_height` (the band the robot can collide with:
//! floor out, table tops in) and `range_min ≤ √(x²+y²) ≤ range_max`, and binned by bearing;
//! each bin keeps its nearest point. Points with any NaN/±inf coordinate are dropped.
//! Empty bins read `+inf` (REP 117 "no return"), or `range_max + inf_epsilon` with
//! `use_inf = false`; bins that no valid point fell in at any height (outside the
//! sensor's field of view) read NaN unless `unseen_nan = false`. The output scan is in `base_link`: its ranges are measured from the
//! `base_link` origin. Differences from ROS (on purpose): bins are centred on beam angles
//! (see [`super::bins`]), a point exactly at `angle_max` is kept in the last bin instead of
//! indexing one past the end, and a full-circle span wraps at ±π.

use super::bins::{fast_atan2, AngleBins};
use crate::error::{EgmError, Result};
use crate::geometry::Pose3;
use crate::scan::LaserScan;
use serde::{Deserialize, Serialize};

/// Projection parameters; names and meaning as in ROS pointcloud_to_laserscan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ProjectionConfig {
    /// Lowest kept point, in `base_link` z (m). Above the floor so the floor never shows.
    pub min_height: f64,
    /// Highest kept point, in `base_link` z (m): the robot's height plus a margin.
    pub max_height: f64,
    /// First beam angle in `base_link` (rad).
    pub angle_min: f64,
    /// Last kept bearing (rad); `angle_max - angle_min ≥ 2π - increment` means a full circle.
    pub angle_max: f64,
    /// Beam spacing (rad), > 0.
    pub angle_increment: f64,
    /// Points nearer than this (horizontal distance from `base_link`, m) are dropped.
    pub range_min: f64,
    /// Points farther than this (m) are dropped.
    pub range_max: f64,
    /// Empty bins read +inf (true) or `range_max + inf_epsilon` (false).
    pub use_inf: bool,
    /// Added to `range_max` for empty bins when `use_inf` is false (m).
    pub inf_epsilon: f64,
    /// Bins that no valid point fell in at all, at any height (bearings outside the
    /// camera's field of view), read NaN ("no information", REP 117) instead of the empty
    /// value, so a 90° camera does not claim free space behind the robot. `false` gives
    /// ROS's behaviour (every bin without a kept point is empty).
    pub unseen_nan: bool,
}

impl Default for ProjectionConfig {
    fn default() -> Self {
        ProjectionConfig {
            min_height: 0.05,
            max_height: 1.8,
            angle_min: -std::f64::consts::PI,
            angle_max: std::f64::consts::PI,
            angle_increment: std::f64::consts::PI / 360.0,
            range_min: 0.05,
            range_max: 10.0,
            use_inf: true,
            inf_epsilon: 1.0,
            unseen_nan: true,
        }
    }
}

impl ProjectionConfig {
    /// Checks every field; errors name the field and the value.
    pub fn validate(&self) -> Result<AngleBins> {
        if self.min_height.is_nan() {
            return Err(EgmError::invalid(
                "projection.min_height",
                self.min_height,
                "is NaN",
            ));
        }
        if self.max_height.is_nan() || self.max_height < self.min_height {
            return Err(EgmError::invalid(
                "projection.max_height",
                self.max_height,
                format!("must be ≥ min_height ({})", self.min_height),
            ));
        }
        if !(self.range_min.is_finite() && self.range_min >= 0.0) {
            return Err(EgmError::invalid(
                "projection.range_min",
                self.range_min,
                "must be finite and ≥ 0",
            ));
        }
        if self.range_max.is_nan() || self.range_max <= self.range_min {
            return Err(EgmError::invalid(
                "projection.range_max",
                self.range_max,
                format!("must be > range_min ({})", self.range_min),
            ));
        }
        if !(self.inf_epsilon.is_finite() && self.inf_epsilon >= 0.0) {
            return Err(EgmError::invalid(
                "projection.inf_epsilon",
                self.inf_epsilon,
                "must be finite and ≥ 0",
            ));
        }
        AngleBins::span(
            self.angle_min,
            self.angle_max,
            self.angle_increment,
            "projection",
        )
    }
}

const UNSEEN: f32 = f32::INFINITY;
const SEEN: f32 = f32::MAX;

/// A coordinate type a cloud may come in (numpy gives f32 or f64).
pub trait CloudScalar: Copy + Send + Sync {
    fn to_f32(self) -> f32;
}
impl CloudScalar for f32 {
    #[inline]
    fn to_f32(self) -> f32 {
        self
    }
}
impl CloudScalar for f64 {
    #[inline]
    fn to_f32(self) -> f32 {
        self as f32
    }
}

/// What one projection saw, for diagnostics and the merger's garbage check.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProjectionStats {
    /// Points given.
    pub points: usize,
    /// Points with a NaN/inf coordinate (dropped).
    pub invalid: usize,
    /// Points that passed the height band and range limits and landed in a bin.
    pub kept: usize,
}

/// A projector for one mounted sensor: validated config, precomputed mount transform, and
/// a kept bin buffer, so projecting allocates nothing once the output scan has its size.
#[derive(Debug, Clone)]
pub struct CloudProjector {
    config: ProjectionConfig,
    bins: AngleBins,
    /// Row-major rotation (sensor → base_link) and translation, in f32 for the point loop.
    rot: [f32; 9],
    trans: [f32; 3],
    /// Nearest squared range per bin; `UNSEEN` = no point at all, `SEEN` = points but none
    /// kept (one array, updated with `min`, keeps the loop branch-light).
    best_r2: Vec<f32>,
}

impl CloudProjector {
    pub fn new(config: ProjectionConfig, mount: Pose3) -> Result<Self> {
        let bins = config.validate()?;
        check_mount(&mount, "mount")?;
        let iso = mount.to_isometry();
        let m = iso.rotation.to_rotation_matrix();
        let m = m.matrix();
        let mut rot = [0.0f32; 9];
        for r in 0..3 {
            for c in 0..3 {
                rot[r * 3 + c] = m[(r, c)] as f32;
            }
        }
        let t = iso.translation.vector;
        Ok(CloudProjector {
            config,
            bins,
            rot,
            trans: [t.x as f32, t.y as f32, t.z as f32],
            best_r2: vec![UNSEEN; bins.n + 1],
        })
    }

    pub fn config(&self) -> &ProjectionConfig {
        &self.config
    }

    /// The output layout (beam count, actual increment).
    pub fn bins(&self) -> &AngleBins {
        &self.bins
    }

    /// Projects `points` (sensor frame) into `out` (reusing its buffer), stamped `stamp`.
    pub fn project_into<T: CloudScalar>(
        &mut self,
        points: &[[T; 3]],
        stamp: f64,
        out: &mut LaserScan,
    ) -> ProjectionStats {
        let cfg = &self.config;
        let (zmin, zmax) = (cfg.min_height as f32, cfg.max_height as f32);
        let rmin2 = (cfg.range_min * cfg.range_min) as f32;
        let rmax2 = (cfg.range_max * cfg.range_max) as f32;
        let r = self.rot;
        let t = self.trans;
        let bins = self.bins;
        let best = &mut self.best_r2[..];
        best.fill(UNSEEN);
        let trash = bins.n as i32; // extra last bin for dropped points: no branch per point
        let lanes = bins.lanes();
        let mut invalid = 0usize;
        let mut kept = 0usize;
        // Per chunk: branch-free arithmetic that LLVM vectorises (bin index and value per
        // point, interleaved loads of the xyz triples), then the scatter-min, which cannot be.
        const CHUNK: usize = 256;
        let mut ks = [0i32; CHUNK];
        let mut vs = [0f32; CHUNK];
        for chunk in points.chunks(CHUNK) {
            let len = chunk.len();
            let mut bad = 0u32;
            for (i, p) in chunk.iter().enumerate() {
                let (px, py, pz) = (p[0].to_f32(), p[1].to_f32(), p[2].to_f32());
                // Any NaN/inf makes the sum non-finite: one test instead of three.
                let finite = (px + py + pz).is_finite();
                let z = r[6] * px + r[7] * py + r[8] * pz + t[2];
                let x = r[0] * px + r[1] * py + r[2] * pz + t[0];
                let y = r[3] * px + r[4] * py + r[5] * pz + t[1];
                let r2 = x * x + y * y;
                let k = lanes.index_or(fast_atan2(y, x), trash);
                // Too near (the robot itself) or invalid: dropped, not even "seen".
                let valid = finite & (r2 >= rmin2);
                let in_band = (z >= zmin) & (z <= zmax) & (r2 <= rmax2);
                bad += (!finite) as u32;
                // Out of the band: "looked this way, nothing there" (SEEN).
                vs[i] = if in_band { r2 } else { SEEN };
                ks[i] = if valid { k } else { trash };
            }
            invalid += bad as usize;
            for (&k, &v) in ks[..len].iter().zip(&vs[..len]) {
                kept += ((v != SEEN) & (k != trash)) as usize;
                let b = &mut best[k as usize];
                *b = b.min(v);
            }
        }
        let empty = if cfg.use_inf {
            f32::INFINITY
        } else {
            (cfg.range_max + cfg.inf_epsilon) as f32
        };
        let unseen = if cfg.unseen_nan { f32::NAN } else { empty };
        out.stamp = stamp;
        out.angle_min = bins.angle_min as f32;
        out.angle_increment = bins.increment as f32;
        out.range_min = cfg.range_min as f32;
        out.range_max = cfg.range_max as f32;
        out.ranges.clear();
        out.ranges.extend(best[..bins.n].iter().map(|&b| {
            if b == UNSEEN {
                unseen
            } else if b == SEEN {
                empty
            } else {
                b.sqrt()
            }
        }));
        ProjectionStats {
            points: points.len(),
            invalid,
            kept,
        }
    }

    /// [`Self::project_into`] for a flat `x0 y0 z0 x1 …` buffer (numpy's (n, 3) layout).
    pub fn project_flat_into<T: CloudScalar>(
        &mut self,
        flat: &[T],
        stamp: f64,
        out: &mut LaserScan,
    ) -> Result<ProjectionStats> {
        let (points, rest) = flat.as_chunks::<3>();
        if !rest.is_empty() {
            return Err(EgmError::ShapeMismatch {
                what: "point cloud buffer length (a multiple of 3 for x, y, z)".into(),
                expected: flat.len() - rest.len(),
                got: flat.len(),
            });
        }
        Ok(self.project_into(points, stamp, out))
    }

    /// Projects into a new scan (allocates; use [`Self::project_into`] in loops).
    pub fn project<T: CloudScalar>(&mut self, points: &[[T; 3]], stamp: f64) -> LaserScan {
        let mut out = empty_scan();
        self.project_into(points, stamp, &mut out);
        out
    }
}

/// One-shot projection: validates, projects, returns the scan in `base_link`.
pub fn project_cloud<T: CloudScalar>(
    points: &[[T; 3]],
    mount: Pose3,
    config: ProjectionConfig,
    stamp: f64,
) -> Result<LaserScan> {
    Ok(CloudProjector::new(config, mount)?.project(points, stamp))
}

pub(crate) fn empty_scan() -> LaserScan {
    LaserScan {
        stamp: 0.0,
        angle_min: 0.0,
        angle_increment: 1.0,
        range_min: 0.0,
        range_max: 1.0,
        ranges: Vec::new(),
    }
}

/// A mounting pose must be finite in all six fields; the error names the first bad one.
pub(crate) fn check_mount(m: &Pose3, what: &str) -> Result<()> {
    let fields = [
        ("x", m.x),
        ("y", m.y),
        ("z", m.z),
        ("roll", m.roll),
        ("pitch", m.pitch),
        ("yaw", m.yaw),
    ];
    for (name, v) in fields {
        if !v.is_finite() {
            return Err(EgmError::invalid(
                format!("{what}.{name}"),
                v,
                "must be finite",
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may panic
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn level(z: f64) -> Pose3 {
        Pose3 {
            z,
            ..Pose3::default()
        }
    }

    #[test]
    fn nearest_point_wins_and_empty_is_inf() {
        let cfg = ProjectionConfig {
            angle_increment: PI / 180.0,
            unseen_nan: false,
            ..ProjectionConfig::default()
        };
        let pts = [[2.0f32, 0.0, 0.5], [1.5, 0.0, 0.5], [3.0, 0.0, 0.5]];
        let s = project_cloud(&pts, level(0.0), cfg, 1.5).unwrap();
        assert_eq!(s.ranges.len(), 360);
        assert_eq!(s.stamp, 1.5);
        let i0 = 180; // bearing 0
        assert!((s.ranges[i0] - 1.5).abs() < 1e-6);
        assert!(s
            .ranges
            .iter()
            .enumerate()
            .all(|(i, r)| i == i0 || r.is_infinite()));
    }

    #[test]
    fn height_band_is_in_base_link() {
        // Camera 0.5 m up: a point 0.4 m below the sensor is at z = 0.1 in base_link (kept),
        // one 0.49 m below is at 0.01 (floor, dropped).
        let cfg = ProjectionConfig::default();
        let mut p = CloudProjector::new(cfg, level(0.5)).unwrap();
        let s = p.project(&[[1.0f32, 0.0, -0.4]], 0.0);
        assert!(s.ranges.iter().any(|r| r.is_finite()));
        let s = p.project(&[[1.0f32, 0.0, -0.49]], 0.0);
        assert!(s.ranges.iter().all(|r| !r.is_finite()));
        // The floor point's bin was seen (empty = +inf); all others unseen (NaN).
        assert_eq!(s.ranges[360], f32::INFINITY);
        assert_eq!(s.ranges.iter().filter(|r| r.is_nan()).count(), 719);
    }

    #[test]
    fn tilt_and_offset_are_applied() {
        // Camera at x = 0.2, z = 1.0, pitched down 30°: a point on its optical axis at
        // distance d is at height 1 - d sin30 and forward 0.2 + d cos30.
        let mount = Pose3 {
            x: 0.2,
            z: 1.0,
            pitch: PI / 6.0,
            ..Pose3::default()
        };
        let d = 1.2f64;
        let s = project_cloud(
            &[[d as f32, 0.0, 0.0]],
            mount,
            ProjectionConfig::default(),
            0.0,
        )
        .unwrap();
        let want = 0.2 + d * (PI / 6.0).cos();
        let got = s.ranges.iter().cloned().find(|r| r.is_finite()).unwrap();
        assert!((got as f64 - want).abs() < 1e-5, "{got} vs {want}");
    }

    #[test]
    fn nan_points_dropped_and_counted() {
        let mut p = CloudProjector::new(ProjectionConfig::default(), level(0.0)).unwrap();
        let mut out = empty_scan();
        let st = p.project_into(
            &[
                [f32::NAN, 0.0, 0.5],
                [1.0, f32::INFINITY, 0.5],
                [1.0, 0.0, 0.5],
            ],
            0.0,
            &mut out,
        );
        assert_eq!(
            st,
            ProjectionStats {
                points: 3,
                invalid: 2,
                kept: 1
            }
        );
    }

    #[test]
    fn use_inf_false_gives_range_max_plus_epsilon() {
        let cfg = ProjectionConfig {
            use_inf: false,
            range_max: 4.0,
            inf_epsilon: 0.5,
            unseen_nan: false,
            ..ProjectionConfig::default()
        };
        let s = project_cloud::<f32>(&[], level(0.0), cfg, 0.0).unwrap();
        assert!(s.ranges.iter().all(|&r| r == 4.5));
        assert!(s.ranges.iter().all(|&r| !s.is_hit(r)));
    }

    #[test]
    fn range_limits_are_closed() {
        let cfg = ProjectionConfig {
            range_min: 1.0,
            range_max: 2.0,
            ..ProjectionConfig::default()
        };
        let pts = [[0.99f32, 0.0, 0.5], [2.01, 0.1, 0.5], [1.0, -0.5, 0.5]];
        let s = project_cloud(&pts, level(0.0), cfg, 0.0).unwrap();
        let hits: Vec<f32> = s.ranges.iter().cloned().filter(|r| r.is_finite()).collect();
        assert_eq!(hits.len(), 1);
        assert!((hits[0] - 1.25f32.sqrt()).abs() < 1e-6);
    }

    #[test]
    fn flat_buffer_must_hold_triples() {
        let mut p = CloudProjector::new(ProjectionConfig::default(), level(0.0)).unwrap();
        let mut out = empty_scan();
        let e = p
            .project_flat_into(&[1.0f64, 2.0, 3.0, 4.0], 0.0, &mut out)
            .unwrap_err();
        assert!(matches!(e, EgmError::ShapeMismatch { got: 4, .. }));
        assert!(p
            .project_flat_into(&[1.0f64, 0.0, 0.5], 0.0, &mut out)
            .is_ok());
    }

    #[test]
    fn bad_configs_name_the_field() {
        let m = level(0.0);
        let bad = |cfg: ProjectionConfig, field: &str| {
            let e = CloudProjector::new(cfg, m).unwrap_err().to_string();
            assert!(e.contains(field), "{e} should name {field}");
        };
        let d = ProjectionConfig::default();
        bad(
            ProjectionConfig {
                angle_min: 1.0,
                angle_max: 1.0,
                ..d
            },
            "angle_max",
        );
        bad(
            ProjectionConfig {
                angle_increment: 0.0,
                ..d
            },
            "angle_increment",
        );
        bad(
            ProjectionConfig {
                min_height: 1.0,
                max_height: 0.5,
                ..d
            },
            "max_height",
        );
        bad(
            ProjectionConfig {
                range_max: 0.01,
                ..d
            },
            "range_max",
        );
        bad(
            ProjectionConfig {
                range_min: f64::NAN,
                ..d
            },
            "range_min",
        );
        let e = CloudProjector::new(
            d,
            Pose3 {
                pitch: f64::INFINITY,
                ..m
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("mount.pitch"));
    }
}
