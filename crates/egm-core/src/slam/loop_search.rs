//! The filter's loop search. A particle's climb reaches a few cells from its guess, so a
//! loop whose drift exceeds that is closed only if some particle happened to drift
//! little; after a long loop the particles often descend from one ancestor and none did
//! (ACES: the bad seeds come back to the start 0.9–1.4 m off and map it again beside
//! itself). So when the best particle is back where its own path passed long ago, its scan
//! is searched over a wide window against a grid made of those old keyframes alone (branch
//! and bound, as the graph back end searches a finished submap). A loop is found when the
//! scan fits the old keyframes well somewhere in the window but not near the particle's
//! pose: where it already fits them half as well as anywhere, the climbs are in reach, or
//! the place is ambiguous (a corridor shifted along itself fits nearly as well).
//!
//! Each particle's own map agrees with its own recent scans, so once a lineage has mapped
//! a place twice no later likelihood tells the two copies apart; the decision is made here,
//! on the old keyframes, and the whole filter moves.

use super::config::LoopSearchConfig;
use crate::geometry::Pose2;
use crate::grid::{CellModel, ProbabilityGrid};
use crate::matching::{search, voxel_filter, MaxGridStack, PreparedScan, SearchWindow};
use std::sync::Arc;

/// "Near the particle": within this many cells and rotation steps of its pose.
const NEAR_CELLS: f64 = 2.0;

/// What an update leaves for later searches: its scan's rays in `base_link` (the pose is
/// each particle's own, in its trajectory).
pub struct KeyframeScan {
    origin: (f64, f64),
    rays: Vec<(f64, f64)>,
    hit: Vec<bool>,
}

impl KeyframeScan {
    pub fn new(scan: &PreparedScan) -> Arc<Self> {
        Arc::new(KeyframeScan {
            origin: scan.origin,
            rays: scan.rays.clone(),
            hit: scan.ray_hit.clone(),
        })
    }
}

/// A place the scan fits the old keyframes, far better than near the particle's pose.
#[derive(Debug, Clone, Copy)]
pub struct Found {
    pub pose: Pose2,
    /// Mean cell probability of the scan on the old keyframes' grid at `pose`, and the
    /// best of it near the particle's pose.
    pub score: f64,
    pub here: f64,
}

/// Searches the scan of a particle at `pose` whose trajectory is `path` (one pose per
/// keyframe, `keyframes[k]` taken at `path[k]`). `None` when no old keyframe is near, or
/// the search finds no loop.
pub fn search_loop(
    cfg: &LoopSearchConfig,
    resolution: f64,
    path: &[Pose2],
    keyframes: &[Arc<KeyframeScan>],
    pose: Pose2,
    scan: &PreparedScan,
) -> Option<Found> {
    let n = path.len().min(keyframes.len());
    if n == 0 {
        return None;
    }
    // Path length travelled since each keyframe.
    let mut since = vec![0.0; n];
    let mut travel = dist(&pose, &path[n - 1]);
    for k in (0..n).rev() {
        since[k] = travel;
        if k > 0 {
            travel += dist(&path[k], &path[k - 1]);
        }
    }
    let mut old: Vec<(f64, usize)> = (0..n)
        .filter(|&k| since[k] >= cfg.min_travel)
        .map(|k| (dist(&path[k], &pose), k))
        .filter(|&(d, _)| d <= cfg.radius)
        .collect();
    if old.is_empty() {
        return None;
    }
    old.sort_by(|a, b| a.0.total_cmp(&b.0));
    old.truncate(cfg.max_keyframes);
    let mut grid = ProbabilityGrid::new(resolution, CellModel::default());
    // Rays are cut at `max_range` (a cut ray ends free), which bounds the grid to what the
    // search's points can reach.
    let (mut ends, mut hit) = (Vec::new(), Vec::new());
    for &(_, k) in &old {
        let (kf, at) = (&keyframes[k], path[k]);
        let (ox, oy) = kf.origin;
        ends.clear();
        hit.clear();
        for (&(x, y), &h) in kf.rays.iter().zip(&kf.hit) {
            let r = (x - ox).hypot(y - oy);
            let cut = r > cfg.max_range;
            let f = if cut { cfg.max_range / r } else { 1.0 };
            ends.push(at.transform_point(ox + f * (x - ox), oy + f * (y - oy)));
            hit.push(h && !cut);
        }
        grid.insert(at.transform_point(ox, oy), &ends, &hit);
    }
    let near: Vec<(f64, f64)> = scan
        .hits
        .iter()
        .copied()
        .filter(|p| (p.0 - scan.origin.0).hypot(p.1 - scan.origin.1) <= cfg.max_range)
        .collect();
    let points = voxel_filter(&near, 2.0 * resolution);
    if points.is_empty() {
        return None;
    }
    let window = SearchWindow {
        linear: cfg.linear_window,
        angular: cfg.angular_window,
    };
    // The coarsest level covers the window.
    let depth = ((2.0 * cfg.linear_window / resolution).log2().ceil() as usize).clamp(1, 12);
    let stack = MaxGridStack::new(&grid, depth);
    let found = search(&stack, &points, pose, window, cfg.min_score)?;
    // The best near the particle's pose, at the search's own resolution (a cell-aligned
    // score is a step function: the pose itself, half a cell off a wall, scores low).
    let near_window = SearchWindow {
        linear: NEAR_CELLS * resolution,
        angular: NEAR_CELLS * angular_step(&points, resolution),
    };
    let here = search(&stack, &points, pose, near_window, 0.0).map_or(0.0, |r| r.score);
    (here <= cfg.max_near_ratio * found.score).then_some(Found {
        pose: found.pose,
        score: found.score,
        here,
    })
}

fn dist(a: &Pose2, b: &Pose2) -> f64 {
    (a.x - b.x).hypot(a.y - b.y)
}

/// The rotation step of [`search`]: the angle that moves the farthest point by a cell.
fn angular_step(points: &[(f64, f64)], resolution: f64) -> f64 {
    let r = points
        .iter()
        .map(|p| p.0.hypot(p.1))
        .fold(resolution, f64::max);
    (1.0 - resolution * resolution / (2.0 * r * r))
        .clamp(-1.0, 1.0)
        .acos()
}
