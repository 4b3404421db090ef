//! Scoring trajectories: the Freiburg relations metric (Kümmerle et al. 2009) and ATE.

mod ate;
mod relations;

pub use ate::{absolute_trajectory_error, AteResult};
pub use relations::{relations_error, ErrorStats, RelationsResult};

use crate::io::tum::StampedPose;

/// Looks poses up by timestamp: exact to the microsecond, else the nearest within `tol` s.
pub struct PoseLookup {
    sorted: Vec<(f64, usize)>,
    poses: Vec<StampedPose>,
    tol: f64,
}

impl PoseLookup {
    pub fn new(traj: &[StampedPose], tol: f64) -> Self {
        let mut sorted: Vec<(f64, usize)> =
            traj.iter().enumerate().map(|(i, p)| (p.stamp, i)).collect();
        sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
        PoseLookup {
            sorted,
            poses: traj.to_vec(),
            tol,
        }
    }

    pub fn get(&self, t: f64) -> Option<&StampedPose> {
        let k = self.sorted.partition_point(|(s, _)| *s < t);
        let mut best: Option<(f64, usize)> = None;
        for j in [k.wrapping_sub(1), k] {
            if let Some(&(s, i)) = self.sorted.get(j) {
                let d = (s - t).abs();
                if d <= self.tol && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, i));
                }
            }
        }
        best.map(|(_, i)| &self.poses[i])
    }
}
