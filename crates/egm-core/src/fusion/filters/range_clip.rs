//! Range clip: finite readings outside `[lower, upper)` are replaced (by default with the
//! REP 117 codes: -inf below, +inf above). NaN and ±inf pass untouched.

use super::non_finite::Replacement;
use super::ScanFilter;
use crate::error::{EgmError, Result};
use crate::scan::LaserScan;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RangeClipConfig {
    /// Readings below this (m) are replaced; `None` = the scan's own `range_min`.
    pub lower: Option<f32>,
    /// Readings at or above this (m) are replaced; `None` = the scan's own `range_max`.
    pub upper: Option<f32>,
    /// What a too-near reading becomes (default -inf, "too close").
    pub below: Replacement,
    /// What a too-far reading becomes (default +inf, "no return").
    pub above: Replacement,
}

impl Default for RangeClipConfig {
    fn default() -> Self {
        RangeClipConfig {
            lower: None,
            upper: None,
            below: Replacement::TooClose,
            above: Replacement::NoReturn,
        }
    }
}

impl RangeClipConfig {
    pub fn validated(&self) -> Result<Self> {
        if let Some(l) = self.lower {
            if !(l.is_finite() && l >= 0.0) {
                return Err(EgmError::invalid(
                    "range_clip.lower",
                    l,
                    "must be finite and ≥ 0",
                ));
            }
        }
        if let Some(u) = self.upper {
            if u.is_nan() || u <= self.lower.unwrap_or(0.0) {
                return Err(EgmError::invalid(
                    "range_clip.upper",
                    u,
                    format!("must be > lower ({})", self.lower.unwrap_or(0.0)),
                ));
            }
        }
        Ok(*self)
    }
}

impl ScanFilter for RangeClipConfig {
    fn name(&self) -> &'static str {
        "range_clip"
    }
    fn apply(&mut self, scan: &mut LaserScan) {
        let lo = self.lower.unwrap_or(scan.range_min);
        let hi = self.upper.unwrap_or(scan.range_max);
        let (smin, smax) = (scan.range_min, scan.range_max);
        for r in &mut scan.ranges {
            if r.is_finite() {
                if *r < lo {
                    *r = self.below.apply(*r, smin, smax);
                } else if *r >= hi {
                    *r = self.above.apply(*r, smin, smax);
                }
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
    fn clips_to_rep117_codes() {
        let mut s = scan_of(&[0.05, 1.0, 25.0, f32::NAN, 20.0]);
        RangeClipConfig::default().apply(&mut s);
        assert_eq!(s.ranges[0], f32::NEG_INFINITY);
        assert_eq!(s.ranges[1], 1.0);
        assert_eq!(s.ranges[2], f32::INFINITY);
        assert!(s.ranges[3].is_nan());
        assert_eq!(s.ranges[4], f32::INFINITY);
    }

    #[test]
    fn explicit_limits_and_validation() {
        let mut f = RangeClipConfig {
            lower: Some(0.5),
            upper: Some(2.0),
            below: Replacement::Invalid,
            ..RangeClipConfig::default()
        };
        let mut s = scan_of(&[0.4, 1.0, 3.0]);
        f.apply(&mut s);
        assert!(s.ranges[0].is_nan() && s.ranges[1] == 1.0 && s.ranges[2].is_infinite());
        f.upper = Some(0.2);
        assert!(f.validated().is_err());
    }
}
