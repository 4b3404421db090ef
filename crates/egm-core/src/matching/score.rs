//! How well a scan fits a map at a pose. For each endpoint, the nearest hit mean among the
//! occupied cells of a small window, whose cell one step back along the beam is not
//! occupied (so a beam cannot "match" a wall from behind), gives the distance d.

use super::PreparedScan;
use crate::geometry::Pose2;
use crate::grid::{SlamGrid, TILE_CELLS as TILE};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct ScoreConfig {
    /// Search window half-width in cells (GMapping `kernelSize`).
    pub kernel: i32,
    /// A cell with reflection probability above this is occupied.
    pub occupied_threshold: f32,
    /// Score kernel: each beam adds exp(−d²/`score_sigma`) (GMapping `sigma`, m²).
    pub score_sigma: f64,
    /// Likelihood: each matched beam adds −d²/`likelihood_sigma` (GMapping `lsigma`).
    pub likelihood_sigma: f64,
    /// Log-likelihood (before division by `likelihood_sigma`) of a beam that matches
    /// nothing (GMapping's `nullLikelihood`).
    pub null_likelihood: f64,
}

impl Default for ScoreConfig {
    fn default() -> Self {
        ScoreConfig {
            kernel: 1,
            occupied_threshold: 0.2,
            score_sigma: 0.05,
            likelihood_sigma: 0.075,
            null_likelihood: -0.5,
        }
    }
}

#[derive(Debug, Clone, Copy, Default)]
pub struct Evaluation {
    pub score: f64,
    pub log_likelihood: f64,
    pub matched: usize,
}

/// Squared distance from world point `e` to the nearest acceptable hit mean, if any.
#[inline]
fn nearest_hit_sq(grid: &SlamGrid, cfg: &ScoreConfig, e: (f64, f64), f: (f64, f64)) -> Option<f64> {
    let (ex, ey) = grid.world_to_cell(e.0, e.1);
    let (fx, fy) = grid.world_to_cell(f.0, f.1);
    let k = cfg.kernel;
    // Most windows lie inside one tile: then the tile's occupancy mask says at once
    // which cells of the window are occupied (and which free-side cells are not free).
    if k <= 3
        && grid.occupied_threshold() == cfg.occupied_threshold
        && SlamGrid::window_in_one_tile(ex, ey, k)
        && SlamGrid::window_in_one_tile(fx, fy, k)
    {
        let (hit_mask, cells) = grid.tile_with_mask(ex, ey)?;
        let free_mask = grid.tile_with_mask(fx, fy).map_or(0, |t| t.0);
        let (hx, hy) = (ex & (TILE - 1), ey & (TILE - 1));
        let (gx, gy) = (fx & (TILE - 1), fy & (TILE - 1));
        let row_bits = (1u64 << (2 * k + 1)) - 1;
        let mut best = f64::INFINITY;
        for dy in -k..=k {
            let mut row = (hit_mask >> ((hy + dy) * TILE + hx - k)) & row_bits;
            let blocked = (free_mask >> ((gy + dy) * TILE + gx - k)) & row_bits;
            row &= !blocked;
            while row != 0 {
                let dx = row.trailing_zeros() as i32 - k;
                row &= row - 1;
                let (cx, cy) = (ex + dx, ey + dy);
                let (mx, my) = grid.hit_mean(cx, cy, &cells[SlamGrid::cell_offset(cx, cy)]);
                best = best.min((mx - e.0).powi(2) + (my - e.1).powi(2));
            }
        }
        return best.is_finite().then_some(best);
    }
    window(
        grid,
        cfg,
        e,
        (ex, ey),
        (fx, fy),
        |x, y| grid.cell(x, y),
        |x, y| grid.cell(x, y),
    )
}

#[inline(always)]
fn window<'g>(
    grid: &SlamGrid,
    cfg: &ScoreConfig,
    e: (f64, f64),
    (ex, ey): (i32, i32),
    (fx, fy): (i32, i32),
    hit_cell: impl Fn(i32, i32) -> Option<&'g crate::grid::Cell>,
    free_cell: impl Fn(i32, i32) -> Option<&'g crate::grid::Cell>,
) -> Option<f64> {
    let k = cfg.kernel;
    let thr = cfg.occupied_threshold;
    let mut best = f64::INFINITY;
    for dy in -k..=k {
        for dx in -k..=k {
            let Some(c) = hit_cell(ex + dx, ey + dy) else {
                continue;
            };
            if !c.is_occupied(thr)
                || free_cell(fx + dx, fy + dy).is_some_and(|c| c.is_occupied(thr))
            {
                continue;
            }
            let (mx, my) = grid.hit_mean(ex + dx, ey + dy, c);
            best = best.min((mx - e.0).powi(2) + (my - e.1).powi(2));
        }
    }
    best.is_finite().then_some(best)
}

/// Evaluates the scan at robot pose `pose`.
pub fn evaluate(
    grid: &SlamGrid,
    scan: &PreparedScan,
    pose: &Pose2,
    cfg: &ScoreConfig,
) -> Evaluation {
    let (s, c) = pose.theta.sin_cos();
    let to_world = |p: &(f64, f64)| (pose.x + c * p.0 - s * p.1, pose.y + s * p.0 + c * p.1);
    let mut ev = Evaluation::default();
    let no_hit = cfg.null_likelihood / cfg.likelihood_sigma;
    for (h, f) in scan.hits.iter().zip(&scan.free) {
        match nearest_hit_sq(grid, cfg, to_world(h), to_world(f)) {
            Some(d2) => {
                ev.score += (-d2 / cfg.score_sigma).exp();
                ev.log_likelihood += -d2 / cfg.likelihood_sigma;
                ev.matched += 1;
            }
            None => ev.log_likelihood += no_hit,
        }
    }
    ev
}
