//! The LaserScan of ROS (sensor_msgs/LaserScan), with REP 117 semantics:
//! `+inf` = no return within range, `-inf` = closer than `range_min`, NaN = invalid reading.

use crate::error::{EgmError, Result};
use serde::{Deserialize, Serialize};

/// A reading that is a real return for a sensor with these limits.
#[inline]
pub fn is_return(r: f32, range_min: f32, range_max: f32) -> bool {
    r.is_finite() && r >= range_min && r < range_max
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaserScan {
    /// Acquisition time (s).
    pub stamp: f64,
    /// Angle of the first beam (rad), in the scan's frame.
    pub angle_min: f32,
    /// Angle between consecutive beams (rad), > 0.
    pub angle_increment: f32,
    pub range_min: f32,
    pub range_max: f32,
    /// One range per beam (m).
    pub ranges: Vec<f32>,
}

impl LaserScan {
    /// Angle of the last beam.
    pub fn angle_max(&self) -> f32 {
        self.angle_min + self.angle_increment * (self.ranges.len().saturating_sub(1)) as f32
    }

    pub fn angle(&self, i: usize) -> f32 {
        self.angle_min + self.angle_increment * i as f32
    }

    pub fn len(&self) -> usize {
        self.ranges.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ranges.is_empty()
    }

    /// A reading that is a real return: finite and inside [range_min, range_max).
    #[inline]
    pub fn is_hit(&self, r: f32) -> bool {
        is_return(r, self.range_min, self.range_max)
    }

    /// Checks the header fields; ranges may hold any float (see REP 117 above).
    pub fn validate(&self) -> Result<()> {
        if !self.angle_min.is_finite() {
            return Err(EgmError::invalid(
                "angle_min",
                self.angle_min,
                "must be finite",
            ));
        }
        if !(self.angle_increment.is_finite() && self.angle_increment > 0.0) {
            return Err(EgmError::invalid(
                "angle_increment",
                self.angle_increment,
                "must be finite and > 0",
            ));
        }
        if !(self.range_min.is_finite() && self.range_min >= 0.0) {
            return Err(EgmError::invalid(
                "range_min",
                self.range_min,
                "must be finite and >= 0",
            ));
        }
        if !(self.range_max > self.range_min) {
            return Err(EgmError::invalid(
                "range_max",
                self.range_max,
                format!("must be > range_min ({})", self.range_min),
            ));
        }
        if self.ranges.is_empty() {
            return Err(EgmError::invalid(
                "ranges",
                "[]",
                "a scan needs at least one beam",
            ));
        }
        Ok(())
    }
}
