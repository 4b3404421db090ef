//! Scan-to-submap matching: Gauss-Newton (with Levenberg damping) on
//! Σ (w_occ/√n · (1 − p(T·qᵢ)))² + (w_t·|t − t₀|)² + (w_r·(θ − θ₀))², p the bicubically
//! interpolated submap probability, T = (t, θ) the scan's pose in the submap frame and
//! (t₀, θ₀) the prediction. Cartographer's Ceres scan matcher, solved in closed 3×3 form.

use super::config::LocalMatchConfig;
use crate::geometry::{normalize_angle, Pose2};
use crate::grid::ProbabilityGrid;
use nalgebra::{Matrix3, Vector3};

#[derive(Debug, Clone, Copy)]
pub struct LocalMatch {
    pub pose: Pose2,
    /// Mean interpolated probability at the points (0..1): how well the scan fits.
    pub score: f64,
    pub iterations: usize,
}

/// Cost and its normal equations at `pose`.
fn linearize(
    grid: &ProbabilityGrid,
    points: &[(f64, f64)],
    pose: &Pose2,
    prior: &Pose2,
    cfg: &LocalMatchConfig,
) -> (f64, Matrix3<f64>, Vector3<f64>, f64) {
    let (s, c) = pose.theta.sin_cos();
    let a = cfg.occupied_weight / (points.len().max(1) as f64).sqrt();
    let mut h = Matrix3::zeros();
    let mut g = Vector3::zeros();
    let (mut cost, mut psum) = (0.0, 0.0);
    for &(qx, qy) in points {
        let (x, y) = (pose.x + c * qx - s * qy, pose.y + s * qx + c * qy);
        let (p, px, py) = grid.interpolate(x, y);
        let r = a * (1.0 - p);
        // d(x, y)/dθ = (−s qx − c qy, c qx − s qy).
        let dth = px * (-s * qx - c * qy) + py * (c * qx - s * qy);
        let j = Vector3::new(-a * px, -a * py, -a * dth);
        h += j * j.transpose();
        g += j * r;
        cost += r * r;
        psum += p;
    }
    // The translation prior in the prior's own frame: along its heading and across it.
    let (wa, wl, wr) = (
        cfg.translation_weight,
        cfg.lateral_weight,
        cfg.rotation_weight,
    );
    let (ps, pc) = prior.theta.sin_cos();
    let (ex, ey) = (pose.x - prior.x, pose.y - prior.y);
    let (ea, el) = (pc * ex + ps * ey, -ps * ex + pc * ey);
    let et = normalize_angle(pose.theta - prior.theta);
    cost += wa * wa * ea * ea + wl * wl * el * el + wr * wr * et * et;
    // Jacobians of (ea, el) by (x, y): the rows (c, s) and (−s, c).
    let (a2, l2) = (wa * wa, wl * wl);
    h[(0, 0)] += a2 * pc * pc + l2 * ps * ps;
    h[(1, 1)] += a2 * ps * ps + l2 * pc * pc;
    h[(0, 1)] += (a2 - l2) * pc * ps;
    h[(1, 0)] += (a2 - l2) * pc * ps;
    h[(2, 2)] += wr * wr;
    g += Vector3::new(
        a2 * ea * pc - l2 * el * ps,
        a2 * ea * ps + l2 * el * pc,
        wr * wr * et,
    );
    (cost, h, g, psum / points.len().max(1) as f64)
}

/// Refines `guess` (the scan's pose in the submap frame) against `grid`, pulled towards
/// `prior`. `points` are the scan's hits in base_link.
pub fn match_scan(
    grid: &ProbabilityGrid,
    points: &[(f64, f64)],
    guess: Pose2,
    prior: Pose2,
    cfg: &LocalMatchConfig,
) -> LocalMatch {
    let mut pose = guess;
    let (mut cost, mut h, mut g, mut score) = linearize(grid, points, &pose, &prior, cfg);
    let mut lambda = 1e-4;
    let mut iterations = 0;
    for _ in 0..cfg.max_iterations {
        iterations += 1;
        // The absolute floor keeps a direction neither the scan nor the prior constrains
        // (a zero weight in a featureless place) from taking an unbounded step.
        let damped =
            h + Matrix3::from_diagonal(&h.diagonal()) * lambda + Matrix3::identity() * 1e-9;
        let Some(step) = damped.cholesky().map(|ch| ch.solve(&(-g))) else {
            break;
        };
        let trial = Pose2::new(
            pose.x + step[0],
            pose.y + step[1],
            normalize_angle(pose.theta + step[2]),
        );
        let (c2, h2, g2, s2) = linearize(grid, points, &trial, &prior, cfg);
        if c2 < cost {
            (pose, cost, h, g, score) = (trial, c2, h2, g2, s2);
            lambda = (lambda * 0.3).max(1e-7);
            if step[0].hypot(step[1]) < 1e-5 && step[2].abs() < 1e-5 {
                break;
            }
        } else {
            lambda *= 10.0;
            if lambda > 1e4 {
                break;
            }
        }
    }
    LocalMatch {
        pose,
        score,
        iterations,
    }
}

/// Mean interpolated probability of the points at `pose`.
pub fn score_at(grid: &ProbabilityGrid, points: &[(f64, f64)], pose: &Pose2) -> f64 {
    let sum: f64 = points
        .iter()
        .map(|&(qx, qy)| {
            let (x, y) = pose.transform_point(qx, qy);
            grid.interpolate(x, y).0
        })
        .sum();
    sum / points.len().max(1) as f64
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::grid::CellModel;

    /// A room's walls as points of a scan from the origin.
    pub(crate) fn room_points() -> Vec<(f64, f64)> {
        let mut pts = Vec::new();
        for k in 0..80 {
            // Walls through cell centres (a grid's peak is at the centre of the hit cell).
            let t = -2.0 + 0.05 * k as f64;
            pts.push((3.025, t));
            pts.push((t, 2.525));
            pts.push((-1.475, t * 0.6));
        }
        pts
    }

    #[test]
    fn recovers_a_small_offset() {
        let mut g = ProbabilityGrid::new(0.05, CellModel::default());
        let pts = room_points();
        let hit = vec![true; pts.len()];
        for _ in 0..10 {
            g.insert((0.0, 0.0), &pts, &hit, 0.0);
        }
        let truth = Pose2::IDENTITY;
        let guess = Pose2::new(0.06, -0.04, 0.03);
        let m = match_scan(
            &g,
            &pts,
            guess,
            guess,
            &LocalMatchConfig {
                translation_weight: 0.0,
                lateral_weight: 0.0,
                rotation_weight: 0.0,
                ..Default::default()
            },
        );
        assert!(
            (m.pose.x - truth.x).abs() < 0.01
                && (m.pose.y - truth.y).abs() < 0.01
                && m.pose.theta.abs() < 0.005,
            "{:?}",
            m.pose
        );
        assert!(m.score > score_at(&g, &pts, &guess));
    }

    #[test]
    fn the_prior_holds_across_the_heading_harder_than_along_it() {
        // An empty grid says nothing: the prior alone decides. Along the prior's heading
        // (here 90°, so along y) a zero weight leaves the guess's offset; across it the
        // weight pulls the guess back.
        let g = ProbabilityGrid::new(0.05, CellModel::default());
        let prior = Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2);
        let guess = Pose2::new(1.2, 2.3, std::f64::consts::FRAC_PI_2);
        let cfg = LocalMatchConfig {
            translation_weight: 0.0,
            lateral_weight: 10.0,
            ..Default::default()
        };
        let m = match_scan(&g, &room_points(), guess, prior, &cfg);
        assert!((m.pose.x - 1.0).abs() < 1e-3, "across: {:?}", m.pose);
        assert!((m.pose.y - 2.3).abs() < 1e-3, "along: {:?}", m.pose);
    }
}
