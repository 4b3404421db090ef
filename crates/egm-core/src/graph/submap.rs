//! A submap: a small probability grid built from a run of consecutive nodes, in its own
//! frame (the local pose of its first node, rotation kept at zero so the grid is axis
//! aligned with the local frame).

use super::config::SubmapConfig;
use crate::geometry::Pose2;
use crate::grid::ProbabilityGrid;

/// A submap: its grid, its origin in the local frame and how many nodes built it.
#[derive(Clone)]
pub struct Submap {
    /// Pose of the submap frame in the local (odometry-corrected) frame; θ = 0.
    pub origin: Pose2,
    pub grid: ProbabilityGrid,
    pub insertions: usize,
    pub finished: bool,
}

impl Submap {
    pub fn new(origin: Pose2, resolution: f64, cfg: &SubmapConfig) -> Self {
        Submap {
            origin: Pose2::new(origin.x, origin.y, 0.0),
            grid: ProbabilityGrid::new(resolution, cfg.cell_model()),
            insertions: 0,
            finished: false,
        }
    }

    /// Inserts a scan taken at `pose` (local frame): `origin` and `ends` in base_link.
    pub fn insert(&mut self, pose: &Pose2, origin: (f64, f64), ends: &[(f64, f64)], hit: &[bool]) {
        let in_submap = pose.relative_to(&self.origin);
        let o = in_submap.transform_point(origin.0, origin.1);
        let world: Vec<(f64, f64)> = ends
            .iter()
            .map(|p| in_submap.transform_point(p.0, p.1))
            .collect();
        self.grid.insert(o, &world, hit);
        self.insertions += 1;
    }

    pub fn finish(&mut self) {
        self.finished = true;
        self.grid.shrink();
    }
}
