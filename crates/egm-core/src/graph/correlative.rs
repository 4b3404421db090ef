//! Real-time correlative scan matching (Olson, ICRA 2009; Cartographer's online matcher):
//! an exhaustive search of the scan's pose against a submap over a small window around
//! the prediction, before the local (gradient) refinement. The gradient matcher alone
//! only converges within a cell or two of the truth; when odometry is off by more (a fast
//! turn, a wheel slip), it settles on a wrong local optimum and the submap is written at
//! the wrong pose. The exhaustive search finds the right basin first.
//!
//! Every rotation of the window is tried at a step that moves the far points (the
//! `range_quantile` of the points' ranges) by one cell; for each rotation every whole-cell
//! translation in the window is scored by the mean probability of the cells the points
//! fall in, times a motion prior `exp(−w_t·|Δt|² − w_r·Δθ²)`.

use super::config::CorrelativeConfig;
use crate::geometry::{normalize_angle, Pose2};
use crate::grid::ProbabilityGrid;
use rayon::prelude::*;

#[derive(Debug, Clone, Copy)]
pub struct CorrelativeMatch {
    /// The best pose of the window (submap frame).
    pub pose: Pose2,
    /// Its mean cell probability (0..1), without the motion prior.
    pub score: f64,
    /// The score times the motion prior: what the search maximised.
    pub value: f64,
    /// Poses scored.
    pub candidates: usize,
}

/// The rotation step (rad) that moves a point at range `r` by about one cell of size `res`
/// (Cartographer's `acos(1 − res²/(2r²))`), for the `quantile` of the points' ranges.
pub fn angular_step(points: &[(f64, f64)], res: f64, quantile: f64) -> f64 {
    let mut ranges: Vec<f64> = points.iter().map(|p| p.0.hypot(p.1)).collect();
    if ranges.is_empty() {
        return std::f64::consts::PI;
    }
    let k = ((ranges.len() - 1) as f64 * quantile.clamp(0.0, 1.0)).round() as usize;
    let (_, r, _) = ranges.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
    let r = r.max(res);
    (1.0 - res * res / (2.0 * r * r)).clamp(-1.0, 1.0).acos()
}

/// Searches the window of `cfg` around `prediction` (the scan's pose in the submap frame).
/// `points` are the scan's hits in base_link. None when there are no points.
pub fn correlative_match(
    grid: &ProbabilityGrid,
    points: &[(f64, f64)],
    prediction: Pose2,
    cfg: &CorrelativeConfig,
) -> Option<CorrelativeMatch> {
    if points.is_empty() {
        return None;
    }
    let res = grid.resolution();
    let step = angular_step(points, res, cfg.range_quantile);
    let n_ang = (cfg.angular_window / step).ceil() as i32;
    let n_lin = (cfg.linear_window / res).ceil() as i32;
    let inv_n = 1.0 / points.len() as f64;
    // The rotations are independent: each is scored on its own thread and the best of
    // each is reduced in rotation order, so the result is the serial search's (the first
    // best in (rotation, dy, dx) order) whatever the thread count.
    let best = (-n_ang..=n_ang)
        .into_par_iter()
        .map(|a| {
            let dth = a as f64 * step;
            let theta = normalize_angle(prediction.theta + dth);
            let (s, c) = theta.sin_cos();
            let cells: Vec<(i32, i32)> = points
                .iter()
                .map(|&(qx, qy)| {
                    grid.cell_of(
                        prediction.x + c * qx - s * qy,
                        prediction.y + s * qx + c * qy,
                    )
                })
                .collect();
            let rot_cost = cfg.rotation_delta_cost_weight * dth * dth;
            let mut best: Option<(f64, CorrelativeMatch)> = None;
            for dy in -n_lin..=n_lin {
                for dx in -n_lin..=n_lin {
                    let (tx, ty) = (dx as f64 * res, dy as f64 * res);
                    let prior =
                        (-cfg.translation_delta_cost_weight * (tx * tx + ty * ty) - rot_cost).exp();
                    let sum: f64 = cells
                        .iter()
                        .map(|&(cx, cy)| grid.probability(cx + dx, cy + dy) as f64)
                        .sum();
                    let score = sum * inv_n;
                    let value = score * prior;
                    if best.as_ref().is_none_or(|(v, _)| value > *v) {
                        best = Some((
                            value,
                            CorrelativeMatch {
                                pose: Pose2::new(prediction.x + tx, prediction.y + ty, theta),
                                score,
                                value,
                                candidates: 0,
                            },
                        ));
                    }
                }
            }
            best
        })
        .reduce(
            || None,
            // `a` holds earlier rotations than `b`: `b` wins only when strictly better.
            |a, b| match (a, b) {
                (Some(a), Some(b)) => Some(if b.0 > a.0 { b } else { a }),
                (a, b) => a.or(b),
            },
        );
    let side = (2 * n_lin + 1) as usize;
    let candidates = (2 * n_ang + 1) as usize * side * side;
    best.map(|(_, mut m)| {
        m.candidates = candidates;
        m
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::CellModel;

    /// An L-shaped room with a pillar, as hits of a scan from the origin.
    fn room_points() -> Vec<(f64, f64)> {
        let mut pts = crate::graph::local_match::tests::room_points();
        for k in 0..10 {
            pts.push((1.0 + 0.02 * k as f64, -1.0));
        }
        pts
    }

    fn grid_of(pts: &[(f64, f64)]) -> ProbabilityGrid {
        let mut g = ProbabilityGrid::new(0.05, CellModel::default());
        let hit = vec![true; pts.len()];
        for _ in 0..10 {
            g.insert((0.0, 0.0), pts, &hit, 0.0);
        }
        g
    }

    #[test]
    fn finds_the_pose_far_outside_the_gradient_basin() {
        let pts = room_points();
        let g = grid_of(&pts);
        // 12 cm and 9° off: the gradient matcher does not reach this from the guess.
        let guess = Pose2::new(0.12, -0.08, 9f64.to_radians());
        // (The search alone: the default motion prior would weigh against a 9° offset.)
        let cfg = CorrelativeConfig {
            linear_window: 0.2,
            rotation_delta_cost_weight: 0.1,
            ..Default::default()
        };
        let m = correlative_match(&g, &pts, guess, &cfg).expect("points");
        assert!(
            m.pose.x.abs() < 0.03 && m.pose.y.abs() < 0.03 && m.pose.theta.abs() < 0.02,
            "{:?}",
            m.pose
        );
        // Most points land on wall cells (the rotation grid does not hold exactly −9°).
        let at_guess = correlative_match(
            &g,
            &pts,
            guess,
            &CorrelativeConfig {
                linear_window: 0.0,
                angular_window: 0.0,
                ..Default::default()
            },
        )
        .expect("points");
        assert!(
            m.score > 0.6 && at_guess.score < 0.3,
            "{} {}",
            m.score,
            at_guess.score
        );
        assert!(m.candidates > 25);
    }

    #[test]
    fn the_motion_prior_breaks_ties_towards_the_prediction() {
        // A single long wall: sliding along it changes nothing, so the prior decides.
        let wall: Vec<(f64, f64)> = (0..200)
            .map(|k| (2.025, -4.975 + 0.05 * k as f64))
            .collect();
        let g = grid_of(&wall);
        let pts = &wall[50..150];
        let guess = Pose2::new(0.0, 0.05, 0.0);
        let m = correlative_match(&g, pts, guess, &CorrelativeConfig::default()).expect("points");
        assert!((m.pose.y - 0.05).abs() < 1e-9, "{:?}", m.pose);
        assert!(m.pose.x.abs() < 0.03, "{:?}", m.pose);
    }

    #[test]
    fn angular_step_follows_the_far_points() {
        let near = [(1.0, 0.0); 10];
        let far = [(10.0, 0.0); 10];
        let (a, b) = (
            angular_step(&near, 0.05, 0.9),
            angular_step(&far, 0.05, 0.9),
        );
        assert!(
            (a - 0.05).abs() < 1e-3 && (b - 0.005).abs() < 1e-4,
            "{a} {b}"
        );
        assert!(
            correlative_match(&grid_of(&near), &[], Pose2::IDENTITY, &Default::default()).is_none()
        );
    }
}
