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
    /// `SubmapConfig::fill_tolerance` and `fill_max_gap`.
    fill: (f64, f64),
    /// `GraphConfig::clear_from`.
    clear_from: f64,
}

impl Submap {
    pub fn new(origin: Pose2, resolution: f64, cfg: &SubmapConfig, clear_from: f64) -> Self {
        Submap {
            origin: Pose2::new(origin.x, origin.y, 0.0),
            grid: ProbabilityGrid::new(resolution, cfg.cell_model()),
            insertions: 0,
            finished: false,
            fill: (cfg.fill_tolerance, cfg.fill_max_gap),
            clear_from,
        }
    }

    /// Inserts a scan taken at `pose` (local frame): `origin` and `ends` in base_link.
    pub fn insert(&mut self, pose: &Pose2, origin: (f64, f64), ends: &[(f64, f64)], hit: &[bool]) {
        let (tolerance, max_gap) = self.fill;
        if tolerance > 0.0 {
            let (ends, hit) = fill_surfaces(ends, hit, self.grid.resolution(), tolerance, max_gap);
            self.insert_rays(pose, origin, &ends, &hit);
        } else {
            self.insert_rays(pose, origin, ends, hit);
        }
    }

    fn insert_rays(&mut self, pose: &Pose2, origin: (f64, f64), ends: &[(f64, f64)], hit: &[bool]) {
        let in_submap = pose.relative_to(&self.origin);
        let o = in_submap.transform_point(origin.0, origin.1);
        let world: Vec<(f64, f64)> = ends
            .iter()
            .map(|p| in_submap.transform_point(p.0, p.1))
            .collect();
        self.grid.insert(o, &world, hit, self.clear_from);
        self.insertions += 1;
    }

    pub fn finish(&mut self) {
        self.finished = true;
        self.grid.shrink();
    }
}

/// `ends` with extra hits, one per cell, on the segment between each two neighbouring hits
/// (in beam order) that are more than a cell and at most `max_gap` apart and lie on one line
/// with the hit before and the hit after them (each within `tolerance` of it): the wall
/// the beams sampled. A corner, a gap in a wall or a step between two surfaces breaks the
/// line and is left as the beams saw it.
pub fn fill_surfaces(
    ends: &[(f64, f64)],
    hit: &[bool],
    resolution: f64,
    tolerance: f64,
    max_gap: f64,
) -> (Vec<(f64, f64)>, Vec<bool>) {
    let (mut out, mut out_hit) = (ends.to_vec(), hit.to_vec());
    // Distance of `q` from the line through `a` and `b`.
    let off_line = |a: (f64, f64), b: (f64, f64), q: (f64, f64)| {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        ((q.0 - a.0) * dy - (q.1 - a.1) * dx).abs() / dx.hypot(dy).max(1e-12)
    };
    for i in 1..ends.len().saturating_sub(2) {
        if !hit[i - 1..=i + 2].iter().all(|&h| h) {
            continue;
        }
        let (a, b) = (ends[i], ends[i + 1]);
        let gap = (b.0 - a.0).hypot(b.1 - a.1);
        if gap <= 1.5 * resolution || gap > max_gap {
            continue;
        }
        if off_line(a, b, ends[i - 1]) > tolerance || off_line(a, b, ends[i + 2]) > tolerance {
            continue;
        }
        let n = (gap / resolution).floor() as usize;
        for k in 1..n {
            let f = k as f64 / n as f64;
            out.push((a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)));
            out_hit.push(true);
        }
    }
    (out, out_hit)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hits at `xs` on the line y = 2 (a wall seen at a glancing angle).
    fn wall(xs: &[f64]) -> Vec<(f64, f64)> {
        xs.iter().map(|&x| (x, 2.0)).collect()
    }

    #[test]
    fn a_sparsely_sampled_wall_is_filled_between_its_hits() {
        let ends = wall(&[1.0, 1.3, 1.8, 2.5, 3.4]);
        let (out, hit) = fill_surfaces(&ends, &[true; 5], 0.05, 0.02, 1.0);
        assert_eq!(&out[..5], &ends[..]);
        // Only the inner gaps have a hit on each side: 1.3-1.8 and 1.8-2.5.
        let added = &out[5..];
        assert_eq!(
            added.len(),
            (0.5f64 / 0.05) as usize - 1 + (0.7f64 / 0.05) as usize - 1
        );
        assert!(added
            .iter()
            .all(|p| (p.1 - 2.0).abs() < 1e-12 && p.0 > 1.3 && p.0 < 2.5));
        assert!(hit.iter().all(|&h| h));
    }

    #[test]
    fn corners_wide_gaps_and_beams_without_a_hit_are_left_as_seen() {
        // A corner: the last point leaves the line.
        let corner = [(1.0, 2.0), (1.3, 2.0), (1.8, 2.0), (1.9, 2.6)];
        assert_eq!(
            fill_surfaces(&corner, &[true; 4], 0.05, 0.02, 1.0).0.len(),
            4
        );
        // A gap wider than `max_gap`.
        let wide = wall(&[0.0, 0.5, 2.0, 2.5]);
        assert_eq!(fill_surfaces(&wide, &[true; 4], 0.05, 0.02, 1.0).0.len(), 4);
        // A beam that ended without a hit next to the gap.
        let ends = wall(&[1.0, 1.3, 1.8, 2.5]);
        let (out, _) = fill_surfaces(&ends, &[true, true, true, false], 0.05, 0.02, 1.0);
        assert_eq!(out.len(), 4);
    }

    #[test]
    fn a_filled_submap_holds_the_wall_between_the_hits() {
        let cfg = SubmapConfig::default();
        let bare = SubmapConfig {
            fill_tolerance: 0.0,
            ..cfg.clone()
        };
        let ends = wall(&[1.0, 1.3, 1.8, 2.5, 3.4]);
        let at = |c: &SubmapConfig| {
            let mut s = Submap::new(Pose2::IDENTITY, 0.05, c, 0.0);
            s.insert(&Pose2::IDENTITY, (0.0, 0.0), &ends, &[true; 5]);
            s.grid.interpolate(2.15, 2.0).0
        };
        assert!(at(&cfg) > 0.5, "{}", at(&cfg));
        assert!(at(&bare) <= 0.5, "{}", at(&bare));
    }
}
