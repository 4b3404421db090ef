//! What the merger reports about each sensor, so a user sees which one is dead and why.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Why an input was refused. The sensor stays out until a good input arrives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum GarbageReason {
    /// Every range (or every point) was NaN.
    AllNan,
    /// A cloud with no points at all.
    EmptyCloud,
    /// Beam (laser) or point (cloud) count differs from the declared or first one.
    Size { expected: usize, got: usize },
    /// Stamped later than the merge time (`reference`) by more than the tolerance.
    FutureStamp { stamp: f64, reference: f64 },
    /// A header field is non-finite or out of its domain.
    BadHeader { message: String },
}

impl fmt::Display for GarbageReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GarbageReason::AllNan => write!(f, "all readings NaN"),
            GarbageReason::EmptyCloud => write!(f, "empty point cloud"),
            GarbageReason::Size { expected, got } => {
                write!(f, "wrong size: expected {expected}, got {got}")
            }
            GarbageReason::FutureStamp { stamp, reference } => write!(
                f,
                "stamp {stamp} is {:.3} s in the future of {reference}",
                stamp - reference
            ),
            GarbageReason::BadHeader { message } => write!(f, "bad header: {message}"),
        }
    }
}

/// A sensor's state at the last merge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum SensorState {
    /// Nothing received yet.
    NoData,
    /// Fresh, good data: used in the merge.
    Ok,
    /// The newest good data is older than the sensor's timeout.
    Stale { age: f64 },
    /// The last input was refused.
    Garbage { reason: GarbageReason },
}

impl SensorState {
    pub fn is_ok(&self) -> bool {
        matches!(self, SensorState::Ok)
    }
}

impl fmt::Display for SensorState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SensorState::NoData => write!(f, "no data"),
            SensorState::Ok => write!(f, "ok"),
            SensorState::Stale { age } => write!(f, "stale ({age:.3} s old)"),
            SensorState::Garbage { reason } => write!(f, "garbage: {reason}"),
        }
    }
}

/// What happened to one input handed to the merger.
#[derive(Debug, Clone, PartialEq)]
pub enum InputVerdict {
    /// Stored (after its filter chain); used by the next merge if still fresh then.
    Accepted,
    /// Refused; the sensor is out until good data comes.
    Garbage(GarbageReason),
    /// Older than the data already held from this sensor; ignored.
    OutOfOrder,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorStatus {
    pub id: String,
    pub state: SensorState,
    /// Stamp of the newest good input, if any.
    pub last_stamp: Option<f64>,
    /// Inputs received / refused as garbage since start.
    pub messages: u64,
    pub rejected: u64,
    /// Contributed to the last merged scan.
    pub used: bool,
    /// Its motion to the output time was known (odometry covered both stamps).
    pub compensated: bool,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MergeStatus {
    /// The time given to the last merge.
    pub now: f64,
    /// The merged scan's stamp (newest used input, or `now` when none was usable).
    pub stamp: f64,
    /// Number of sensors in the merged scan.
    pub used: usize,
    pub sensors: Vec<SensorStatus>,
}

impl MergeStatus {
    pub fn get(&self, id: &str) -> Option<&SensorStatus> {
        self.sensors.iter().find(|s| s.id == id)
    }

    /// Ids of the sensors left out of the last merge.
    pub fn failed(&self) -> Vec<&str> {
        self.sensors
            .iter()
            .filter(|s| !s.state.is_ok())
            .map(|s| s.id.as_str())
            .collect()
    }
}
