//! Absolute trajectory error: the estimate rigidly aligned (SE(2), least squares) to the
//! ground truth on matching stamps, then the RMSE of the position differences.

use super::PoseLookup;
use crate::error::{EgmError, Result};
use crate::geometry::Pose2;
use crate::io::tum::StampedPose;
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct AteResult {
    pub matched: usize,
    pub rmse: f64,
    pub mean: f64,
    pub max: f64,
    /// The alignment applied to the estimate (gt ≈ alignment ⊕ est).
    pub alignment: Pose2,
}

pub fn absolute_trajectory_error(
    est: &[StampedPose],
    gt: &[StampedPose],
    tol: f64,
) -> Result<AteResult> {
    let lookup = PoseLookup::new(gt, tol);
    let pairs: Vec<(Pose2, Pose2)> = est
        .iter()
        .filter_map(|e| lookup.get(e.stamp).map(|g| (e.pose, g.pose)))
        .collect();
    if pairs.len() < 2 {
        return Err(EgmError::invalid(
            "ground truth",
            format!("{} matching stamps", pairs.len()),
            "ATE needs at least 2 poses with matching timestamps",
        ));
    }
    let n = pairs.len() as f64;
    let (mut ex, mut ey, mut gx, mut gy) = (0.0, 0.0, 0.0, 0.0);
    for (e, g) in &pairs {
        ex += e.x;
        ey += e.y;
        gx += g.x;
        gy += g.y;
    }
    let (ex, ey, gx, gy) = (ex / n, ey / n, gx / n, gy / n);
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (e, g) in &pairs {
        let (ax, ay, bx, by) = (e.x - ex, e.y - ey, g.x - gx, g.y - gy);
        sxx += ax * bx + ay * by;
        sxy += ax * by - ay * bx;
    }
    let th = sxy.atan2(sxx);
    let (s, c) = th.sin_cos();
    let align = Pose2::new(gx - (c * ex - s * ey), gy - (s * ex + c * ey), th);
    let errs: Vec<f64> = pairs
        .iter()
        .map(|(e, g)| {
            let (x, y) = align.transform_point(e.x, e.y);
            (x - g.x).hypot(y - g.y)
        })
        .collect();
    Ok(AteResult {
        matched: errs.len(),
        rmse: (errs.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
        mean: errs.iter().sum::<f64>() / n,
        max: errs.iter().copied().fold(0.0, f64::max),
        alignment: align,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rigidly_moved_copy_has_zero_ate() {
        let gt: Vec<StampedPose> = (0..20)
            .map(|i| StampedPose {
                stamp: i as f64,
                pose: Pose2::new((i as f64 * 0.3).sin() * 3.0, i as f64 * 0.2, 0.1 * i as f64),
            })
            .collect();
        let t = Pose2::new(4.0, -1.0, 1.3);
        let est: Vec<StampedPose> = gt
            .iter()
            .map(|p| StampedPose {
                stamp: p.stamp,
                pose: t.compose(&p.pose),
            })
            .collect();
        let r = absolute_trajectory_error(&est, &gt, 1e-3).expect("ate");
        assert!(r.rmse < 1e-9, "{}", r.rmse);
    }
}
