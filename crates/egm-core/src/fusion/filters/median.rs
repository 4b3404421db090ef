//! Median along the beams: each hit becomes the median of the hits within `half_window`
//! beams (an even count takes the lower middle). The result is always a real reading, so
//! a median never invents a range between two surfaces; it removes single-beam spikes and
//! can move a depth edge by at most `half_window` beams.
//!
//! NaN/±inf: non-hits are never changed and never counted.

use super::{hit_windows, ScanFilter};
use crate::error::{EgmError, Result};
use crate::scan::{is_return, LaserScan};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MedianConfig {
    /// Neighbours on each side (window = 2·half_window + 1), 1..=32.
    pub half_window: usize,
}

impl Default for MedianConfig {
    fn default() -> Self {
        MedianConfig { half_window: 1 }
    }
}

#[derive(Debug, Clone)]
pub struct MedianFilter {
    cfg: MedianConfig,
    input: Vec<f32>,
    window: Vec<f32>,
}

impl MedianFilter {
    pub fn new(cfg: MedianConfig) -> Result<Self> {
        if !(1..=32).contains(&cfg.half_window) {
            return Err(EgmError::invalid(
                "median.half_window",
                cfg.half_window,
                "must be in 1..=32",
            ));
        }
        Ok(MedianFilter {
            cfg,
            input: Vec::new(),
            window: Vec::with_capacity(2 * cfg.half_window + 1),
        })
    }
}

impl ScanFilter for MedianFilter {
    fn name(&self) -> &'static str {
        "median"
    }
    fn apply(&mut self, scan: &mut LaserScan) {
        let (lo, hi) = (scan.range_min, scan.range_max);
        for (i, _, _, window) in hit_windows(scan, &mut self.input, self.cfg.half_window) {
            self.window.clear();
            self.window
                .extend(window.iter().copied().filter(|&r| is_return(r, lo, hi)));
            let mid = (self.window.len() - 1) / 2;
            let (_, m, _) = self.window.select_nth_unstable_by(mid, f32::total_cmp);
            scan.ranges[i] = *m;
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may panic
mod tests {
    use super::super::scan_of;
    use super::*;

    #[test]
    fn removes_a_spike_keeps_an_edge() {
        let mut s = scan_of(&[2.0, 2.0, 0.5, 2.0, 2.0, 4.0, 4.0, 4.0]);
        MedianFilter::new(MedianConfig::default())
            .unwrap()
            .apply(&mut s);
        assert_eq!(s.ranges, vec![2.0, 2.0, 2.0, 2.0, 2.0, 4.0, 4.0, 4.0]);
    }

    #[test]
    fn specials_untouched() {
        let mut s = scan_of(&[f32::NAN, 2.0, f32::INFINITY, 3.0]);
        MedianFilter::new(MedianConfig::default())
            .unwrap()
            .apply(&mut s);
        assert!(s.ranges[0].is_nan());
        assert_eq!(s.ranges[1], 2.0); // lower middle of {2, 3}… only {2} is in its window
        assert_eq!(s.ranges[2], f32::INFINITY);
        assert_eq!(s.ranges[3], 3.0);
    }
}
