//! The paper's moving average (eq. 7) along the beams of one scan: each hit becomes the
//! mean of the hits within `half_window` beams of it **on the same surface**, i.e. within
//! the jump threshold of the centre reading. Across a depth edge (a chair in front of a
//! wall) the other side is simply left out, so no phantom points appear between them, and
//! every output stays within the threshold of its own input.
//!
//! NaN/±inf: non-hits are never changed and never used as neighbours.

use super::{check_jump, hit_windows, same_surface, ScanFilter};
use crate::error::{EgmError, Result};
use crate::scan::{is_return, LaserScan};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpatialAverageConfig {
    /// Neighbours on each side (window = 2·half_window + 1 beams), ≥ 1.
    pub half_window: usize,
    /// Absolute depth step (m) beyond which a neighbour is another surface.
    pub jump_threshold: f32,
    /// Relative depth step (fraction of the centre range); the larger of the two applies.
    pub jump_relative: f32,
}

impl Default for SpatialAverageConfig {
    fn default() -> Self {
        SpatialAverageConfig {
            half_window: 2,
            jump_threshold: 0.05,
            jump_relative: 0.02,
        }
    }
}

#[derive(Debug, Clone)]
pub struct SpatialMovingAverage {
    cfg: SpatialAverageConfig,
    /// The unfiltered ranges (kept buffer: averaging must read inputs, not outputs).
    input: Vec<f32>,
}

impl SpatialMovingAverage {
    pub fn new(cfg: SpatialAverageConfig) -> Result<Self> {
        if cfg.half_window == 0 {
            return Err(EgmError::invalid(
                "spatial_average.half_window",
                0,
                "must be ≥ 1",
            ));
        }
        check_jump(cfg.jump_threshold, cfg.jump_relative, "spatial_average")?;
        Ok(SpatialMovingAverage {
            cfg,
            input: Vec::new(),
        })
    }
}

impl ScanFilter for SpatialMovingAverage {
    fn name(&self) -> &'static str {
        "spatial_average"
    }
    fn apply(&mut self, scan: &mut LaserScan) {
        let (lo, hi) = (scan.range_min, scan.range_max);
        let (jump, rel) = (self.cfg.jump_threshold, self.cfg.jump_relative);
        for (i, c, _, window) in hit_windows(scan, &mut self.input, self.cfg.half_window) {
            let (mut sum, mut cnt) = (0.0f32, 0u32);
            for &r in window {
                if is_return(r, lo, hi) && same_surface(c, r, jump, rel) {
                    sum += r;
                    cnt += 1;
                }
            }
            scan.ranges[i] = sum / cnt as f32; // cnt ≥ 1: the centre itself
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may panic
mod tests {
    use super::super::scan_of;
    use super::*;

    #[test]
    fn smooths_noise_on_one_surface() {
        let mut s = scan_of(&[2.0, 2.02, 1.98, 2.0, 2.02]);
        SpatialMovingAverage::new(SpatialAverageConfig::default())
            .unwrap()
            .apply(&mut s);
        assert!((s.ranges[2] - 2.004).abs() < 1e-4, "{:?}", s.ranges);
    }

    #[test]
    fn no_phantom_points_across_a_depth_edge() {
        // A chair at 1 m in front of a wall at 3 m.
        let raw = [1.0, 1.0, 1.0, 1.0, 3.0, 3.0, 3.0, 3.0];
        let mut s = scan_of(&raw);
        SpatialMovingAverage::new(SpatialAverageConfig::default())
            .unwrap()
            .apply(&mut s);
        assert_eq!(s.ranges, raw.to_vec());
    }

    #[test]
    fn specials_untouched_and_ignored() {
        let mut s = scan_of(&[2.0, f32::NAN, 2.1, f32::INFINITY, 2.05, f32::NEG_INFINITY]);
        let mut f = SpatialMovingAverage::new(SpatialAverageConfig {
            half_window: 1,
            jump_threshold: 0.2,
            jump_relative: 0.0,
        })
        .unwrap();
        f.apply(&mut s);
        assert!(s.ranges[1].is_nan());
        assert_eq!(s.ranges[3], f32::INFINITY);
        assert_eq!(s.ranges[5], f32::NEG_INFINITY);
        assert_eq!(s.ranges[0], 2.0);
        assert_eq!(s.ranges[2], 2.1);
    }
}
