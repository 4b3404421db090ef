//! Scan matching against a particle's [`SlamGrid`](crate::grid::SlamGrid): the proposal of
//! the RBPF. One trait, one file per matcher.

mod branch_bound;
mod hill_climb;
mod icp;
mod prepared;
mod score;

pub use branch_bound::{angular_step, search, MaxGridStack, SearchResult, SearchWindow};
pub use hill_climb::HillClimbMatcher;
pub use icp::IcpMatcher;
pub use prepared::{voxel_filter, PreparedScan};
pub use score::{evaluate, Evaluation, ScoreConfig};

use crate::geometry::Pose2;
use crate::grid::SlamGrid;
use serde::{Deserialize, Serialize};

/// The result of refining a pose guess.
#[derive(Debug, Clone, Copy)]
pub struct MatchResult {
    pub pose: Pose2,
    /// Match quality (sum over beams of a Gaussian of the endpoint-to-map distance).
    pub score: f64,
    /// Log-likelihood of the scan at `pose` (what weights the particle).
    pub log_likelihood: f64,
    /// Score evaluations spent.
    pub evaluations: u32,
}

pub trait ScanMatcher: Send + Sync {
    /// Refines `guess` (the robot pose in `map`) so that `scan` fits `grid`.
    fn refine(&self, grid: &SlamGrid, scan: &PreparedScan, guess: Pose2) -> MatchResult;
}

/// Which matcher the filter uses, with its settings.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum MatcherConfig {
    /// GMapping-style hill climbing on the map likelihood, halving steps.
    HillClimb(HillClimbMatcher),
    /// Point-to-line ICP against the particle's map hit points.
    Icp(IcpMatcher),
}

impl Default for MatcherConfig {
    fn default() -> Self {
        MatcherConfig::HillClimb(HillClimbMatcher::default())
    }
}

impl MatcherConfig {
    pub fn matcher(&self) -> &dyn ScanMatcher {
        match self {
            MatcherConfig::HillClimb(m) => m,
            MatcherConfig::Icp(m) => m,
        }
    }
}
