//! The NaN/inf policy filter, and the [`Replacement`] values other filters write.
//!
//! NaN/±inf cannot be written in JSON, so replacements are named: `"keep"`, `"no_return"`
//! (+inf), `"too_close"` (-inf), `"invalid"` (NaN), `"range_min"`, `"range_max"`, or
//! `{"value": 3.5}`.

use super::ScanFilter;
use crate::scan::LaserScan;
use serde::{Deserialize, Serialize};

/// What a reading becomes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Replacement {
    /// Leave the reading as it is.
    #[default]
    Keep,
    /// +inf: no return within range (REP 117).
    NoReturn,
    /// -inf: something closer than range_min (REP 117).
    TooClose,
    /// NaN: invalid reading, no information (REP 117).
    Invalid,
    /// The scan's range_min.
    RangeMin,
    /// The scan's range_max (ROS drivers that report "max" for no return).
    RangeMax,
    /// A fixed value (m).
    Value(f32),
}

impl Replacement {
    #[inline]
    pub fn apply(self, r: f32, scan_min: f32, scan_max: f32) -> f32 {
        match self {
            Replacement::Keep => r,
            Replacement::NoReturn => f32::INFINITY,
            Replacement::TooClose => f32::NEG_INFINITY,
            Replacement::Invalid => f32::NAN,
            Replacement::RangeMin => scan_min,
            Replacement::RangeMax => scan_max,
            Replacement::Value(v) => v,
        }
    }
}

/// Rewrites the three special values; finite readings pass untouched. The default keeps
/// everything (a no-op); e.g. `nan: "no_return"` makes a driver's NaN-for-no-echo REP 117.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NonFiniteConfig {
    /// What NaN (invalid) readings become.
    pub nan: Replacement,
    /// What +inf (no return) readings become.
    pub pos_inf: Replacement,
    /// What -inf (too close) readings become.
    pub neg_inf: Replacement,
}

impl ScanFilter for NonFiniteConfig {
    fn name(&self) -> &'static str {
        "non_finite"
    }
    fn apply(&mut self, scan: &mut LaserScan) {
        let (lo, hi) = (scan.range_min, scan.range_max);
        for r in &mut scan.ranges {
            *r = if r.is_nan() {
                self.nan.apply(*r, lo, hi)
            } else if *r == f32::INFINITY {
                self.pos_inf.apply(*r, lo, hi)
            } else if *r == f32::NEG_INFINITY {
                self.neg_inf.apply(*r, lo, hi)
            } else {
                *r
            };
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may panic
mod tests {
    use super::super::scan_of;
    use super::*;

    #[test]
    fn rewrites_only_specials() {
        let mut s = scan_of(&[1.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY]);
        let mut f = NonFiniteConfig {
            nan: Replacement::NoReturn,
            pos_inf: Replacement::RangeMax,
            neg_inf: Replacement::Value(0.0),
        };
        f.apply(&mut s);
        assert_eq!(s.ranges, vec![1.0, f32::INFINITY, 20.0, 0.0]);
    }

    #[test]
    fn replacement_json_names() {
        let c: NonFiniteConfig =
            serde_json::from_str(r#"{"nan": "invalid", "pos_inf": {"value": 7.5}}"#).unwrap();
        assert_eq!(c.nan, Replacement::Invalid);
        assert_eq!(c.pos_inf, Replacement::Value(7.5));
        assert_eq!(c.neg_inf, Replacement::Keep);
    }
}
