//! Speckle / outlier removal: a hit with fewer than `min_neighbours` hits on the same
//! surface (within the jump threshold) among the `half_window` beams on each side is an
//! isolated return (dust, a mixed pixel at a depth edge) and is replaced, by default with
//! NaN ("invalid": it is not evidence of free space either).
//!
//! NaN/±inf: non-hits are never changed and never count as neighbours.

use super::non_finite::Replacement;
use super::{check_jump, hit_windows, same_surface, ScanFilter};
use crate::error::{EgmError, Result};
use crate::scan::{is_return, LaserScan};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpeckleConfig {
    /// Beams looked at on each side, ≥ 1.
    pub half_window: usize,
    /// Neighbours needed to stay, 1..=2·half_window.
    pub min_neighbours: usize,
    /// Absolute depth difference (m) for a neighbour to count.
    pub jump_threshold: f32,
    /// Relative depth difference (fraction of the range); the larger applies.
    pub jump_relative: f32,
    /// What an isolated return becomes.
    pub replacement: Replacement,
}

impl Default for SpeckleConfig {
    fn default() -> Self {
        SpeckleConfig {
            half_window: 1,
            min_neighbours: 1,
            jump_threshold: 0.1,
            jump_relative: 0.03,
            replacement: Replacement::Invalid,
        }
    }
}

#[derive(Debug, Clone)]
pub struct SpeckleFilter {
    cfg: SpeckleConfig,
    input: Vec<f32>,
}

impl SpeckleFilter {
    pub fn new(cfg: SpeckleConfig) -> Result<Self> {
        if cfg.half_window == 0 {
            return Err(EgmError::invalid("speckle.half_window", 0, "must be ≥ 1"));
        }
        if !(1..=2 * cfg.half_window).contains(&cfg.min_neighbours) {
            return Err(EgmError::invalid(
                "speckle.min_neighbours",
                cfg.min_neighbours,
                format!("must be in 1..={}", 2 * cfg.half_window),
            ));
        }
        check_jump(cfg.jump_threshold, cfg.jump_relative, "speckle")?;
        Ok(SpeckleFilter {
            cfg,
            input: Vec::new(),
        })
    }
}

impl ScanFilter for SpeckleFilter {
    fn name(&self) -> &'static str {
        "speckle"
    }
    fn apply(&mut self, scan: &mut LaserScan) {
        let (lo, hi) = (scan.range_min, scan.range_max);
        let (jump, rel) = (self.cfg.jump_threshold, self.cfg.jump_relative);
        for (i, c, from, window) in hit_windows(scan, &mut self.input, self.cfg.half_window) {
            let neighbours = window
                .iter()
                .enumerate()
                .filter(|&(j, &r)| {
                    from + j != i && is_return(r, lo, hi) && same_surface(c, r, jump, rel)
                })
                .count();
            if neighbours < self.cfg.min_neighbours {
                scan.ranges[i] = self.cfg.replacement.apply(c, lo, hi);
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may panic
mod tests {
    use super::super::scan_of;
    use super::*;

    #[test]
    fn isolated_return_removed_surfaces_kept() {
        let mut s = scan_of(&[f32::INFINITY, 1.5, f32::INFINITY, 3.0, 3.02, 3.01, 0.7, 3.0]);
        SpeckleFilter::new(SpeckleConfig::default())
            .unwrap()
            .apply(&mut s);
        assert!(s.ranges[1].is_nan(), "{:?}", s.ranges);
        assert!(s.ranges[6].is_nan());
        assert_eq!(&s.ranges[3..6], &[3.0, 3.02, 3.01]);
        assert_eq!(s.ranges[0], f32::INFINITY);
        assert!(SpeckleFilter::new(SpeckleConfig {
            min_neighbours: 3,
            ..SpeckleConfig::default()
        })
        .is_err());
    }
}
