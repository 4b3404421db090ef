//! A scan turned into the points the matcher and the map update need, in `base_link`.

use crate::geometry::Pose2;
use crate::scan::LaserScan;

#[derive(Debug, Clone, Default)]
pub struct PreparedScan {
    /// Laser origin in `base_link`.
    pub origin: (f64, f64),
    /// Endpoints of the beams used for matching (hits within the usable range).
    pub hits: Vec<(f64, f64)>,
    /// For each matched endpoint, a point one cell back along the beam (must be free).
    pub free: Vec<(f64, f64)>,
    /// Every beam's end for the map update (no-returns and long beams cut at the
    /// usable range), and whether it ended on an obstacle.
    pub rays: Vec<(f64, f64)>,
    pub ray_hit: Vec<bool>,
}

impl PreparedScan {
    /// `usable_range`: hits beyond it are not matched and only clear free space up to it.
    /// `no_return_range`: no-return beams (+inf / ≥ range_max) clear free space up to this
    /// range (0 = not at all). NaN and readings below `range_min` are ignored.
    pub fn new(
        scan: &LaserScan,
        mount: &Pose2,
        usable_range: f64,
        free_step: f64,
        beam_skip: usize,
        no_return_range: f64,
    ) -> Self {
        let mut p = PreparedScan {
            origin: (mount.x, mount.y),
            ..Default::default()
        };
        p.hits.reserve(scan.len());
        p.rays.reserve(scan.len());
        for (i, &r) in scan.ranges.iter().enumerate() {
            if r.is_nan() || r < scan.range_min {
                continue;
            }
            let a = mount.theta + scan.angle(i) as f64;
            let (s, c) = a.sin_cos();
            let at = |d: f64| (mount.x + c * d, mount.y + s * d);
            let is_hit = scan.is_hit(r);
            let r = r as f64;
            if is_hit && r <= usable_range {
                if i % (beam_skip + 1) == 0 {
                    p.hits.push(at(r));
                    p.free.push(at((r - free_step).max(0.0)));
                }
                p.rays.push(at(r));
                p.ray_hit.push(true);
            } else if is_hit {
                p.rays.push(at(usable_range));
                p.ray_hit.push(false);
            } else if no_return_range > 0.0 {
                p.rays.push(at(no_return_range));
                p.ray_hit.push(false);
            }
        }
        p
    }
}

/// One point per square of edge `voxel` (the first of each), in scan order. 0 keeps all.
pub fn voxel_filter(points: &[(f64, f64)], voxel: f64) -> Vec<(f64, f64)> {
    if voxel <= 0.0 {
        return points.to_vec();
    }
    let mut seen = std::collections::HashSet::with_capacity(points.len());
    points
        .iter()
        .filter(|p| seen.insert(((p.0 / voxel).floor() as i64, (p.1 / voxel).floor() as i64)))
        .copied()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn voxel_filter_keeps_one_point_per_square() {
        let pts = [(0.01, 0.01), (0.02, 0.02), (0.3, 0.0)];
        assert_eq!(voxel_filter(&pts, 0.1).len(), 2);
        assert_eq!(voxel_filter(&pts, 0.0).len(), 3);
    }
}
