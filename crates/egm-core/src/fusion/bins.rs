//! Angle bins shared by the cloud projection and the merger: beam `i` sits at
//! `angle_min + i·increment` and collects every bearing nearer to it than to any other beam.
//!
//! Two layouts:
//! * a partial fan `[angle_min, angle_max]`: beams from `angle_min` up to the last one
//!   `≤ angle_max` (so `angle_max` itself is a beam when the span divides evenly); bearings
//!   outside the closed span are rejected (as ROS pointcloud_to_laserscan does), and a bearing
//!   past the last beam but still `≤ angle_max` falls in the last beam (never out of bounds);
//! * a full circle (the span reaches around): `n = round(2π/increment)` beams, the increment
//!   is adjusted to exactly `2π/n` so the spacing stays uniform across the ±π seam, and
//!   bearings wrap.
//!
//! Centring bins on beam angles (instead of ROS's `floor`) removes ROS's half-bin bias: a
//! point straight ahead lands in the beam at 0, not in the one just to its right.

use crate::error::{EgmError, Result};
use std::f64::consts::{PI, TAU};

/// Relative slack for "the span divides evenly" / "the span reaches around".
const SLACK: f64 = 1e-6;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngleBins {
    /// Angle of beam 0 (rad), as given.
    pub angle_min: f64,
    /// Spacing (rad); for a full circle exactly `2π / n`.
    pub increment: f64,
    /// Number of beams.
    pub n: usize,
    /// Bearings wrap around (360° layout).
    pub full_circle: bool,
    // Hot-path copies: `angle_min` wrapped to [-π, π), the span and 1/increment, in f32.
    min_wrapped: f32,
    span_f32: f32,
    inv_inc_f32: f32,
    min_wrapped64: f64,
    span64: f64,
}

impl AngleBins {
    /// The fan `[angle_min, angle_max]` with the given increment (a full circle when the
    /// fan reaches around). `field_prefix` names the config in errors (e.g. "projection").
    pub fn span(
        angle_min: f64,
        angle_max: f64,
        increment: f64,
        field_prefix: &str,
    ) -> Result<Self> {
        if !angle_min.is_finite() {
            return Err(EgmError::invalid(
                format!("{field_prefix}.angle_min"),
                angle_min,
                "must be finite",
            ));
        }
        if !angle_max.is_finite() || angle_max <= angle_min {
            return Err(EgmError::invalid(
                format!("{field_prefix}.angle_max"),
                angle_max,
                format!("must be finite and > angle_min ({angle_min})"),
            ));
        }
        check_increment(increment, field_prefix)?;
        let span = angle_max - angle_min;
        if span > TAU * (1.0 + SLACK) + increment {
            return Err(EgmError::invalid(
                format!("{field_prefix}.angle_max"),
                angle_max,
                format!("angle_max - angle_min = {span} exceeds a full turn (2π)"),
            ));
        }
        let n_part = (span / increment + SLACK).floor() as usize + 1;
        if n_part as f64 * increment >= TAU * (1.0 - SLACK) {
            return Self::full(angle_min, increment, field_prefix);
        }
        Ok(Self::build(angle_min, increment, n_part, false, span))
    }

    /// A 360° layout starting at `angle_min`.
    pub fn full(angle_min: f64, increment: f64, field_prefix: &str) -> Result<Self> {
        if !angle_min.is_finite() {
            return Err(EgmError::invalid(
                format!("{field_prefix}.angle_min"),
                angle_min,
                "must be finite",
            ));
        }
        check_increment(increment, field_prefix)?;
        let n = ((TAU / increment).round() as usize).max(1);
        Ok(Self::build(angle_min, TAU / n as f64, n, true, TAU))
    }

    fn build(angle_min: f64, increment: f64, n: usize, full_circle: bool, span: f64) -> Self {
        let min_wrapped = wrap_minus_pi(angle_min);
        AngleBins {
            angle_min,
            increment,
            n,
            full_circle,
            min_wrapped: min_wrapped as f32,
            span_f32: span as f32,
            inv_inc_f32: (1.0 / increment) as f32,
            min_wrapped64: min_wrapped,
            span64: span,
        }
    }

    /// Angle of beam `i`.
    pub fn angle(&self, i: usize) -> f64 {
        self.angle_min + self.increment * i as f64
    }

    /// The beam a bearing (any angle in [-π, π], e.g. from atan2) falls in, or `None`
    /// when outside a partial fan. f32 for the per-point hot path (see [`BinLanes`]).
    #[inline]
    pub fn index_f32(&self, bearing: f32) -> Option<usize> {
        let k = self.lanes().index_or(bearing, -1);
        (k >= 0).then_some(k as usize)
    }

    /// The few constants of the branch-free f32 binning, for loops that inline it.
    #[inline]
    pub(crate) fn lanes(&self) -> BinLanes {
        BinLanes {
            min_wrapped: self.min_wrapped,
            inv_inc: self.inv_inc_f32,
            n: self.n as i32,
            wrap: self.full_circle,
            span_limit: if self.full_circle {
                f32::INFINITY
            } else {
                self.span_f32
            },
        }
    }

    /// [`Self::index_f32`] in f64 (for the merger, where beams are few and exactness counts).
    #[inline]
    pub fn index(&self, bearing: f64) -> Option<usize> {
        let mut t = wrap_minus_pi(bearing) - self.min_wrapped64;
        if t < 0.0 {
            t += TAU;
        }
        let k = (t / self.increment + 0.5) as usize;
        if self.full_circle {
            Some(k % self.n)
        } else if t <= self.span64 * (1.0 + 1e-12) {
            Some(k.min(self.n - 1))
        } else {
            None
        }
    }
}

/// Branch-free binning constants (see [`AngleBins::lanes`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct BinLanes {
    min_wrapped: f32,
    inv_inc: f32,
    n: i32,
    wrap: bool,
    span_limit: f32,
}

impl BinLanes {
    /// The beam of `bearing`, or `outside` when outside a partial fan or not finite;
    /// selects only (i32 lanes), so LLVM vectorises the loop it sits in.
    #[inline(always)]
    pub(crate) fn index_or(&self, bearing: f32, outside: i32) -> i32 {
        let t = bearing - self.min_wrapped;
        let t = if t < 0.0 {
            t + std::f32::consts::TAU
        } else {
            t
        };
        // Round to nearest through the float's bits (t·inv ∈ [0, 2²²) here): adding 2²³
        // puts the integer in the mantissa. A plain `as i32` is saturating in Rust and
        // LLVM scalarises it in the point loop. NaN gives garbage here and is sent
        // `outside` below.
        let k = (t * self.inv_inc + 8_388_608.0).to_bits() as i32 - 0x4B00_0000;
        let k = if self.wrap && k >= self.n {
            k - self.n
        } else {
            k
        };
        let k = k.min(self.n - 1);
        if t <= self.span_limit {
            k
        } else {
            outside
        }
    }
}

fn check_increment(increment: f64, field_prefix: &str) -> Result<()> {
    if !(increment.is_finite() && increment > 0.0) {
        return Err(EgmError::invalid(
            format!("{field_prefix}.angle_increment"),
            increment,
            "must be finite and > 0",
        ));
    }
    if increment > TAU {
        return Err(EgmError::invalid(
            format!("{field_prefix}.angle_increment"),
            increment,
            "must be ≤ 2π",
        ));
    }
    Ok(())
}

/// Wrap to [-π, π).
fn wrap_minus_pi(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w >= PI {
        w - TAU
    } else {
        w
    }
}

/// atan2 for the per-point loop: an odd minimax polynomial on [0, 1] plus octant folding.
/// Max error ≈ 1e-5 rad (tested below), about 1/1000 of a 0.5° bin, so only points within
/// 1e-5 rad of a bin border can change bin. Returns 0 for (0, 0).
#[inline]
pub fn fast_atan2(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, PI};
    let ax = x.abs();
    let ay = y.abs();
    let mx = ax.max(ay);
    // mx = 0 only for (0, 0); the select keeps the function branch-free.
    let a = if mx > 0.0 { ax.min(ay) / mx } else { 0.0 };
    let s = a * a;
    let mut r = a
        * (0.999_977_26
            + s * (-0.332_623_47
                + s * (0.193_543_46
                    + s * (-0.116_432_87 + s * (0.052_653_32 + s * -0.011_721_2)))));
    if ay > ax {
        r = FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 {
        -r
    } else {
        r
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may panic
mod branchless_tests {
    use super::*;

    #[test]
    fn f32_index_matches_f64_index() {
        for b in [
            AngleBins::span(-PI, PI, PI / 360.0, "p").unwrap(),
            AngleBins::span(-1.0, 1.0, 0.01, "p").unwrap(),
            AngleBins::span(2.5, 4.0, 0.02, "p").unwrap(),
        ] {
            for i in 0..100_000 {
                let a = (-PI + TAU * i as f64 / 100_000.0) as f32;
                let t = (a as f64 - b.angle_min).rem_euclid(TAU);
                let frac = (t / b.increment).rem_euclid(1.0);
                // Bin borders and fan ends: f32 and f64 may round either way there.
                let near_end = (t - b.span64).abs() < 1e-4 || TAU - t < 1e-4 || t < 1e-4;
                if (frac - 0.5).abs() < 1e-3 || (!b.full_circle && near_end) {
                    continue;
                }
                assert_eq!(b.index_f32(a), b.index(a as f64), "bearing {a}");
            }
            assert_eq!(b.lanes().index_or(f32::NAN, 7777), 7777);
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may panic
mod tests {
    use super::*;

    #[test]
    fn fast_atan2_is_accurate_everywhere() {
        let mut worst = 0.0f64;
        for i in 0..20_000 {
            let a = -PI + TAU * i as f64 / 20_000.0;
            for r in [0.01f64, 1.0, 37.0] {
                let (y, x) = ((a.sin() * r) as f32, (a.cos() * r) as f32);
                let err = (fast_atan2(y, x) as f64 - (y as f64).atan2(x as f64)).abs();
                worst = worst.max(err.min(TAU - err));
            }
        }
        assert!(worst < 2e-5, "worst error {worst}");
        assert_eq!(fast_atan2(0.0, 0.0), 0.0);
    }

    #[test]
    fn ros_default_full_circle() {
        let b = AngleBins::span(-PI, PI, PI / 180.0, "p").unwrap();
        assert!(b.full_circle);
        assert_eq!(b.n, 360);
        // +π and -π are the same beam (0), just below +π wraps to beam 0 too.
        assert_eq!(b.index(PI), Some(0));
        assert_eq!(b.index(-PI), Some(0));
        assert_eq!(b.index_f32(std::f32::consts::PI - 1e-4), Some(0));
        assert_eq!(b.index(0.0), Some(180));
        assert_eq!(b.index_f32(0.0), Some(180));
    }

    #[test]
    fn partial_fan_includes_angle_max() {
        let b = AngleBins::span(-1.0, 1.0, 0.1, "p").unwrap();
        assert!(!b.full_circle);
        assert_eq!(b.n, 21);
        assert_eq!(b.index(1.0), Some(20));
        assert_eq!(b.index_f32(1.0), Some(20));
        assert_eq!(b.index(-1.0), Some(0));
        assert_eq!(b.index(1.0001), None);
        assert_eq!(b.index(-1.0001), None);
        assert_eq!(b.index_f32(1.01), None);
        // Uneven span: bearings past the last beam but ≤ angle_max go to the last beam.
        let u = AngleBins::span(0.0, 0.25, 0.1, "p").unwrap();
        assert_eq!(u.n, 3);
        assert_eq!(u.index(0.25), Some(2));
        assert_eq!(u.index_f32(0.25), Some(2));
    }

    #[test]
    fn fan_across_the_seam() {
        let b = AngleBins::span(3.0, 3.5, 0.05, "p").unwrap();
        assert_eq!(b.n, 11);
        assert_eq!(b.index(3.25 - TAU), Some(5));
        assert_eq!(b.index_f32((3.25 - TAU) as f32), Some(5));
        assert_eq!(b.index(0.0), None);
    }

    #[test]
    fn rejects_bad_layouts() {
        assert!(AngleBins::span(1.0, 1.0, 0.1, "p").is_err());
        assert!(AngleBins::span(1.0, 0.0, 0.1, "p").is_err());
        assert!(AngleBins::span(0.0, 1.0, 0.0, "p").is_err());
        assert!(AngleBins::span(0.0, 1.0, f64::NAN, "p").is_err());
        assert!(AngleBins::span(f64::NAN, 1.0, 0.1, "p").is_err());
        assert!(AngleBins::span(0.0, 20.0, 0.1, "p").is_err());
        assert!(AngleBins::full(0.0, -0.1, "m").is_err());
        let e = AngleBins::span(0.0, 1.0, 0.0, "projection")
            .unwrap_err()
            .to_string();
        assert!(e.contains("projection.angle_increment"), "{e}");
    }

    #[test]
    fn full_circle_adjusts_increment() {
        let b = AngleBins::full(-PI, 0.0087, "m").unwrap();
        assert_eq!(b.n, (TAU / 0.0087).round() as usize);
        assert!((b.increment * b.n as f64 - TAU).abs() < 1e-12);
    }
}
