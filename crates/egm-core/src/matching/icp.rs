//! Point-to-line ICP against the particle's map: each endpoint is paired with the nearest
//! occupied hit mean in a window, the local wall direction comes from the hit means around
//! it, and a Gauss–Newton step solves the linearised point-to-line problem.

use super::{evaluate, MatchResult, PreparedScan, ScanMatcher, ScoreConfig};
use crate::geometry::{normalize_angle, Pose2};
use crate::grid::SlamGrid;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct IcpMatcher {
    pub max_iterations: u32,
    /// Correspondence search half-width in cells.
    pub search_cells: i32,
    /// Stop when a step moves less than this (m, and rad).
    pub epsilon: f64,
    /// Scores the result and weights the particle.
    pub score: ScoreConfig,
}

impl Default for IcpMatcher {
    fn default() -> Self {
        IcpMatcher {
            max_iterations: 15,
            search_cells: 2,
            epsilon: 1e-4,
            score: ScoreConfig::default(),
        }
    }
}

impl IcpMatcher {
    /// Nearest occupied hit mean to `e`, and the unit normal of the wall through it.
    fn correspondence(&self, grid: &SlamGrid, e: (f64, f64)) -> Option<((f64, f64), (f64, f64))> {
        let (ex, ey) = grid.world_to_cell(e.0, e.1);
        let k = self.search_cells;
        let thr = self.score.occupied_threshold;
        let mut best: Option<(f64, i32, i32)> = None;
        for dy in -k..=k {
            for dx in -k..=k {
                let (cx, cy) = (ex + dx, ey + dy);
                let Some(c) = grid.cell(cx, cy) else { continue };
                if c.is_occupied(thr) {
                    let (mx, my) = grid.hit_mean(cx, cy, c);
                    let d2 = (mx - e.0).powi(2) + (my - e.1).powi(2);
                    if best.is_none_or(|(b, _, _)| d2 < b) {
                        best = Some((d2, cx, cy));
                    }
                }
            }
        }
        let (_, qx, qy) = best?;
        // Wall direction: principal axis of the occupied hit means around the match.
        let (mut n, mut sx, mut sy) = (0.0, 0.0, 0.0);
        let mut pts = [(0.0, 0.0); 25];
        for dy in -2..=2 {
            for dx in -2..=2 {
                if let Some(c) = grid.cell(qx + dx, qy + dy) {
                    if c.is_occupied(thr) {
                        let m = grid.hit_mean(qx + dx, qy + dy, c);
                        pts[n as usize] = m;
                        n += 1.0;
                        sx += m.0;
                        sy += m.1;
                    }
                }
            }
        }
        if n < 3.0 {
            return None;
        }
        let (mx, my) = (sx / n, sy / n);
        let (mut cxx, mut cxy, mut cyy) = (0.0, 0.0, 0.0);
        for p in &pts[..n as usize] {
            let (a, b) = (p.0 - mx, p.1 - my);
            cxx += a * a;
            cxy += a * b;
            cyy += b * b;
        }
        // Direction of the largest eigenvalue; the normal is perpendicular to it.
        let angle = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
        let q = grid.cell(qx, qy).map(|c| grid.hit_mean(qx, qy, c))?;
        Some((q, (-angle.sin(), angle.cos())))
    }
}

impl ScanMatcher for IcpMatcher {
    fn refine(&self, grid: &SlamGrid, scan: &PreparedScan, guess: Pose2) -> MatchResult {
        let mut pose = guess;
        let max_d = (self.search_cells as f64 + 0.5) * grid.resolution();
        for _ in 0..self.max_iterations {
            let (s, c) = pose.theta.sin_cos();
            let mut h = Matrix3::<f64>::zeros();
            let mut g = Vector3::<f64>::zeros();
            let mut used = 0;
            for p in &scan.hits {
                let e = (pose.x + c * p.0 - s * p.1, pose.y + s * p.0 + c * p.1);
                let Some((q, nrm)) = self.correspondence(grid, e) else {
                    continue;
                };
                let r = nrm.0 * (e.0 - q.0) + nrm.1 * (e.1 - q.1);
                if r.abs() > max_d {
                    continue;
                }
                // d(e)/dθ = perp(e − t).
                let j = Vector3::new(
                    nrm.0,
                    nrm.1,
                    nrm.0 * -(e.1 - pose.y) + nrm.1 * (e.0 - pose.x),
                );
                h += j * j.transpose();
                g += j * r;
                used += 1;
            }
            if used < 10 {
                break;
            }
            let Some(step) = (h + Matrix3::identity() * 1e-6).lu().solve(&(-g)) else {
                break;
            };
            pose = Pose2::new(
                pose.x + step[0],
                pose.y + step[1],
                normalize_angle(pose.theta + step[2]),
            );
            if step[0].hypot(step[1]) < self.epsilon && step[2].abs() < self.epsilon {
                break;
            }
        }
        let ev = evaluate(grid, scan, &pose, &self.score);
        MatchResult {
            pose,
            score: ev.score,
            log_likelihood: ev.log_likelihood,
            evaluations: self.max_iterations,
        }
    }
}
