//! The relations metric: for each ground-truth relation δ between the poses at t1 and t2,
//! e = δ⁻¹ ⊕ (est(t1)⁻¹ ⊕ est(t2)); report |translation| (m) and |rotation| (deg),
//! absolute and squared, as mean ± sample std.

use super::PoseLookup;
use crate::error::{EgmError, Result};
use crate::io::relations::Relation;
use crate::io::tum::StampedPose;
use serde::Serialize;

#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct ErrorStats {
    pub mean: f64,
    pub std: f64,
    pub max: f64,
}

impl ErrorStats {
    pub fn of(v: &[f64]) -> Self {
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = if v.len() > 1 {
            v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
        } else {
            0.0
        };
        ErrorStats {
            mean,
            std: var.sqrt(),
            max: v.iter().copied().fold(0.0, f64::max),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct RelationsResult {
    pub matched: usize,
    pub missed: usize,
    /// |translation error| (m).
    pub trans: ErrorStats,
    /// translation error squared (m²).
    pub trans_sq: ErrorStats,
    /// |rotation error| (deg).
    pub rot_deg: ErrorStats,
    /// rotation error squared (deg²).
    pub rot_sq_deg: ErrorStats,
}

/// Timestamps match within 1 ms (the logs' ipc stamps are microsecond-exact).
pub const STAMP_TOLERANCE: f64 = 1e-3;

pub fn relations_error(traj: &[StampedPose], relations: &[Relation]) -> Result<RelationsResult> {
    let lookup = PoseLookup::new(traj, STAMP_TOLERANCE);
    let (mut t, mut r) = (Vec::new(), Vec::new());
    let mut missed = 0;
    for rel in relations {
        match (lookup.get(rel.t1), lookup.get(rel.t2)) {
            (Some(a), Some(b)) => {
                let est = b.pose.relative_to(&a.pose);
                let e = est.relative_to(&rel.delta);
                t.push(e.translation_norm());
                r.push(e.theta.abs().to_degrees());
            }
            _ => missed += 1,
        }
    }
    if t.is_empty() {
        return Err(EgmError::invalid(
            "relations",
            format!("{} relations", relations.len()),
            "no relation's timestamps match the trajectory (is it the right log?)",
        ));
    }
    let sq = |v: &[f64]| v.iter().map(|x| x * x).collect::<Vec<_>>();
    Ok(RelationsResult {
        matched: t.len(),
        missed,
        trans: ErrorStats::of(&t),
        trans_sq: ErrorStats::of(&sq(&t)),
        rot_deg: ErrorStats::of(&r),
        rot_sq_deg: ErrorStats::of(&sq(&r)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose2;

    fn traj(poses: &[(f64, Pose2)]) -> Vec<StampedPose> {
        poses
            .iter()
            .map(|&(stamp, pose)| StampedPose { stamp, pose })
            .collect()
    }

    #[test]
    fn perfect_trajectory_scores_zero_even_in_another_frame() {
        let gt = [
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(1.0, 0.5, 0.3),
            Pose2::new(2.0, 0.0, 1.2),
        ];
        let frame = Pose2::new(5.0, -3.0, 2.0);
        let est = traj(&[
            (1.0, frame.compose(&gt[0])),
            (2.0, frame.compose(&gt[1])),
            (3.0, frame.compose(&gt[2])),
        ]);
        let rels = vec![
            Relation {
                t1: 1.0,
                t2: 2.0,
                delta: gt[1].relative_to(&gt[0]),
            },
            Relation {
                t1: 1.0,
                t2: 3.0,
                delta: gt[2].relative_to(&gt[0]),
            },
        ];
        let r = relations_error(&est, &rels).expect("scores");
        assert_eq!(r.matched, 2);
        assert!(r.trans.mean < 1e-9 && r.rot_deg.mean < 1e-9);
    }

    #[test]
    fn known_offset_is_measured() {
        let est = traj(&[
            (1.0, Pose2::new(0.0, 0.0, 0.0)),
            (2.0, Pose2::new(1.1, 0.0, 0.0)),
        ]);
        let rels = vec![Relation {
            t1: 1.0,
            t2: 2.0,
            delta: Pose2::new(1.0, 0.0, 0.0),
        }];
        let r = relations_error(&est, &rels).expect("scores");
        assert!((r.trans.mean - 0.1).abs() < 1e-9);
    }

    #[test]
    fn no_matching_stamps_is_an_error() {
        let est = traj(&[(1.0, Pose2::IDENTITY)]);
        let rels = vec![Relation {
            t1: 10.0,
            t2: 20.0,
            delta: Pose2::IDENTITY,
        }];
        assert!(relations_error(&est, &rels).is_err());
    }
}
