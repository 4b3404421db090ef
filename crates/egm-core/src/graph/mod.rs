//! Graph SLAM back end (`--preset graph`): local scan-to-submap matching for every scan,
//! submaps and nodes in a pose graph, loop closures by branch-and-bound correlative scan
//! matching (Hess et al., ICRA 2016), robust kernels with a consistency check, and sparse
//! pose adjustment on `nalgebra-sparse`'s Cholesky. One file per algorithm.

mod backend;
mod config;
mod correlative;
mod local_match;
mod optimizer;
mod ordering;
mod pose_graph;
mod robust;
mod submap;

pub use backend::{GraphSlam, GraphStats};
pub use config::{
    CorrelativeConfig, GraphConfig, LocalMatchConfig, LoopClosureConfig, MotionFilterConfig,
    OptimizerConfig, RefinementPrior, SubmapConfig,
};
pub use correlative::{angular_step, correlative_match, CorrelativeMatch};
pub use local_match::{match_scan, score_at, LocalMatch};
pub use optimizer::{optimize, optimize_consistent, OptimizeReport};
pub use ordering::minimum_degree;
pub use pose_graph::{Edge, EdgeKind, PoseGraph};
pub use robust::RobustKernel;
pub use submap::Submap;
