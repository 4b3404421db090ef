//! The paper's moving average (eq. 7) over time: each beam's hit becomes the mean of that
//! beam's hits in the last `window` scans that lie on the same surface (within the jump
//! threshold of the newest reading), so a person stepping into a beam shows at once
//! instead of fading in. History holds raw readings. It is reset when the beam layout
//! changes, when stamps go backwards, or after a gap longer than `max_gap`.
//! Meant for a slow or stopped robot: while turning, a beam sweeps across surfaces and the
//! jump test is then the only protection.
//!
//! NaN/±inf: a non-hit reading is passed through unchanged (and stored, so it never
//! contributes to later means); stored non-hits are skipped.

use super::{check_jump, same_surface, ScanFilter};
use crate::error::{EgmError, Result};
use crate::scan::LaserScan;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TemporalAverageConfig {
    /// Scans averaged per beam (M), ≥ 1, including the newest.
    pub window: usize,
    /// Absolute depth step (m) beyond which an older reading is another surface.
    pub jump_threshold: f32,
    /// Relative depth step (fraction of the newest range); the larger applies.
    pub jump_relative: f32,
    /// A gap (s) between scans longer than this clears the history.
    pub max_gap: f64,
}

impl Default for TemporalAverageConfig {
    fn default() -> Self {
        TemporalAverageConfig {
            window: 3,
            jump_threshold: 0.05,
            jump_relative: 0.02,
            max_gap: 1.0,
        }
    }
}

#[derive(Debug, Clone)]
pub struct TemporalMovingAverage {
    cfg: TemporalAverageConfig,
    /// Ring of `window` scans × beams, row `slot` = one scan.
    history: Vec<f32>,
    beams: usize,
    layout: (f32, f32),
    next: usize,
    filled: usize,
    last_stamp: f64,
}

impl TemporalMovingAverage {
    pub fn new(cfg: TemporalAverageConfig) -> Result<Self> {
        if cfg.window == 0 {
            return Err(EgmError::invalid(
                "temporal_average.window",
                0,
                "must be ≥ 1",
            ));
        }
        check_jump(cfg.jump_threshold, cfg.jump_relative, "temporal_average")?;
        if !(cfg.max_gap.is_finite() && cfg.max_gap > 0.0) {
            return Err(EgmError::invalid(
                "temporal_average.max_gap",
                cfg.max_gap,
                "must be finite and > 0",
            ));
        }
        Ok(TemporalMovingAverage {
            cfg,
            history: Vec::new(),
            beams: 0,
            layout: (0.0, 0.0),
            next: 0,
            filled: 0,
            last_stamp: f64::NEG_INFINITY,
        })
    }
}

impl ScanFilter for TemporalMovingAverage {
    fn name(&self) -> &'static str {
        "temporal_average"
    }

    fn reset(&mut self) {
        self.filled = 0;
        self.next = 0;
        self.last_stamp = f64::NEG_INFINITY;
    }

    fn apply(&mut self, scan: &mut LaserScan) {
        let n = scan.ranges.len();
        let layout = (scan.angle_min, scan.angle_increment);
        let gap = scan.stamp - self.last_stamp;
        if n != self.beams || layout != self.layout || !(gap >= 0.0 && gap <= self.cfg.max_gap) {
            self.reset();
            self.beams = n;
            self.layout = layout;
            // Allocates only when the layout changes.
            self.history.resize(self.cfg.window * n, f32::NAN);
        }
        self.last_stamp = scan.stamp;
        let m = self.cfg.window;
        let row = self.next;
        self.history[row * n..(row + 1) * n].copy_from_slice(&scan.ranges);
        self.next = (self.next + 1) % m;
        self.filled = (self.filled + 1).min(m);
        let (lo, hi) = (scan.range_min, scan.range_max);
        let is_hit = |r: f32| r.is_finite() && r >= lo && r < hi;
        for (i, out) in scan.ranges.iter_mut().enumerate() {
            let c = *out;
            if !is_hit(c) {
                continue;
            }
            let (mut sum, mut cnt) = (0.0f32, 0u32);
            for s in 0..self.filled {
                // Rows 0..filled are the valid ones (the ring fills from 0).
                let r = self.history[s * n + i];
                if is_hit(r) && same_surface(c, r, self.cfg.jump_threshold, self.cfg.jump_relative)
                {
                    sum += r;
                    cnt += 1;
                }
            }
            *out = sum / cnt as f32; // cnt ≥ 1: the newest reading itself
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may panic
mod tests {
    use super::super::scan_of;
    use super::*;

    fn at(t: f64, r: &[f32]) -> LaserScan {
        let mut s = scan_of(r);
        s.stamp = t;
        s
    }

    #[test]
    fn averages_last_m_scans_per_beam() {
        let mut f = TemporalMovingAverage::new(TemporalAverageConfig {
            jump_threshold: 0.1,
            ..TemporalAverageConfig::default()
        })
        .unwrap();
        let seq = [2.0f32, 2.03, 1.97, 2.06];
        let mut outs = vec![];
        for (k, r) in seq.iter().enumerate() {
            let mut s = at(k as f64 * 0.1, &[*r]);
            f.apply(&mut s);
            outs.push(s.ranges[0]);
        }
        assert!((outs[0] - 2.0).abs() < 1e-6);
        assert!((outs[2] - 2.0).abs() < 1e-6, "{outs:?}");
        // Window 3: the 4th output averages 2.03, 1.97, 2.06.
        assert!((outs[3] - 2.02).abs() < 1e-5, "{outs:?}");
    }

    #[test]
    fn a_new_obstacle_appears_at_once() {
        let mut f = TemporalMovingAverage::new(TemporalAverageConfig::default()).unwrap();
        for k in 0..3 {
            f.apply(&mut at(k as f64 * 0.1, &[4.0]));
        }
        let mut s = at(0.3, &[1.0]); // a person steps in
        f.apply(&mut s);
        assert_eq!(s.ranges[0], 1.0);
    }

    #[test]
    fn resets_on_gap_layout_and_specials_pass() {
        let mut f = TemporalMovingAverage::new(TemporalAverageConfig::default()).unwrap();
        f.apply(&mut at(0.0, &[2.0, f32::INFINITY]));
        let mut s = at(0.1, &[2.04, f32::NAN]);
        f.apply(&mut s);
        assert!((s.ranges[0] - 2.02).abs() < 1e-6);
        assert!(s.ranges[1].is_nan());
        let mut s = at(5.0, &[2.0, 1.0]); // long gap: history cleared
        f.apply(&mut s);
        assert_eq!(s.ranges, vec![2.0, 1.0]);
        let mut s = at(5.1, &[2.04]); // new layout
        f.apply(&mut s);
        assert_eq!(s.ranges, vec![2.04]);
    }
}
