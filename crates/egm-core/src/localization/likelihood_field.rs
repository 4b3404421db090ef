//! The likelihood field of a map: distance from every cell to the nearest occupied cell,
//! precomputed once per map, and the beam model of ROS amcl's `likelihood_field` laser model
//! built on it (Thrun et al., *Probabilistic Robotics*, §6.4).

use crate::error::Result;
use crate::geometry::Pose2;
use crate::grid::DistanceTransform;
use crate::grid::{GridGeometry, OccupancyMap};

/// Distances to the nearest obstacle (m), clamped at `max_dist`, on the map's grid.
#[derive(Debug, Clone)]
pub struct LikelihoodField {
    /// Cap of the stored distances (ROS `laser_likelihood_max_dist`); also the distance
    /// given to points outside the map.
    pub max_dist: f32,
    /// Row-major, like [`OccupancyMap::data`].
    dist: Vec<f32>,
    geometry: GridGeometry,
}

impl LikelihoodField {
    /// Cells with occupancy ≥ `occupied_thresh` are obstacles; unknown (< 0) cells are not.
    pub fn new(map: &OccupancyMap, occupied_thresh: f32, max_dist: f32) -> Result<Self> {
        let geometry = map.checked_geometry()?;
        let seed: Vec<bool> = map
            .data
            .iter()
            .map(|&p| p >= occupied_thresh && p >= 0.0)
            .collect();
        let mut sq = Vec::new();
        DistanceTransform::new().squared(map.width, map.height, &seed, &mut sq);
        let res = map.resolution as f32;
        let dist = sq
            .iter()
            .map(|&d2| (d2.sqrt() * res).min(max_dist))
            .collect();
        Ok(LikelihoodField {
            max_dist,
            dist,
            geometry,
        })
    }

    /// Where the field lies in `map` (the map's geometry).
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Index of the cell holding the map point (x, y), if inside.
    #[inline]
    pub fn index(&self, x: f64, y: f64) -> Option<usize> {
        self.geometry.index(x, y)
    }

    /// Distance (m) from the map point (x, y) to the nearest obstacle; `max_dist` outside.
    #[inline]
    pub fn distance(&self, x: f64, y: f64) -> f32 {
        match self.index(x, y) {
            Some(i) => self.dist[i],
            None => self.max_dist,
        }
    }

    /// The per-cell distances, row-major.
    pub fn distances(&self) -> &[f32] {
        &self.dist
    }
}

/// Beam model of ROS amcl's `likelihood_field`: every used beam endpoint contributes
/// `pz = z_hit·exp(−d²/2σ²) + z_rand/range_max`, and the scan's likelihood is `1 + Σ pz³`
/// (amcl's ad-hoc combination, which tolerates unmodelled obstacles better than `Π pz`).
#[derive(Debug, Clone)]
pub struct BeamModel {
    field: LikelihoodField,
    /// `z_hit·exp(−d²/2σ²)` per cell, so the inner loop is one lookup.
    hit: Vec<f32>,
    hit_outside: f32,
    z_rand: f32,
}

impl BeamModel {
    pub fn new(field: LikelihoodField, z_hit: f64, z_rand: f64, sigma_hit: f64) -> Self {
        let denom = 2.0 * sigma_hit * sigma_hit;
        let f = |d: f32| (z_hit * (-(d as f64) * (d as f64) / denom).exp()) as f32;
        let hit = field.dist.iter().map(|&d| f(d)).collect();
        let hit_outside = f(field.max_dist);
        BeamModel {
            field,
            hit,
            hit_outside,
            z_rand: z_rand as f32,
        }
    }

    pub fn field(&self) -> &LikelihoodField {
        &self.field
    }

    /// Likelihood of beam endpoints `points` (in the laser frame) seen from `laser` (in map).
    /// `range_max` scales the random-measurement term.
    #[inline]
    pub fn likelihood(&self, laser: &Pose2, points: &[(f64, f64)], range_max: f64) -> f64 {
        let (s, c) = laser.theta.sin_cos();
        let rand = self.z_rand / range_max as f32;
        let mut p = 1.0f64;
        for &(bx, by) in points {
            let wx = laser.x + c * bx - s * by;
            let wy = laser.y + s * bx + c * by;
            let h = match self.field.index(wx, wy) {
                Some(i) => self.hit[i],
                None => self.hit_outside,
            };
            let pz = (h + rand) as f64;
            p += pz * pz * pz;
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall_map() -> OccupancyMap {
        // 20 × 10 cells of 0.1 m, free, with an occupied column at col 10.
        let mut m = OccupancyMap::new(20, 10, 0.1, Pose2::new(-1.0, 0.0, 0.0)).expect("map");
        for v in m.data.iter_mut() {
            *v = 0.0;
        }
        for r in 0..10 {
            m.data[r * 20 + 10] = 1.0;
        }
        m
    }

    #[test]
    fn distance_grows_away_from_the_wall_and_caps() {
        let f = LikelihoodField::new(&wall_map(), 0.65, 0.5).expect("field");
        // The wall's cells are centred at x = 0.05.
        assert!(f.distance(0.05, 0.5) < 1e-6);
        assert!((f.distance(0.35, 0.5) - 0.3).abs() < 1e-5);
        assert!((f.distance(-0.95, 0.5) - 0.5).abs() < 1e-6, "capped");
        assert_eq!(f.distance(5.0, 5.0), 0.5, "outside → max_dist");
    }

    #[test]
    fn endpoints_on_the_wall_are_more_likely() {
        let model = BeamModel::new(
            LikelihoodField::new(&wall_map(), 0.65, 2.0).expect("field"),
            0.95,
            0.05,
            0.2,
        );
        let laser = Pose2::new(-0.5, 0.5, 0.0);
        let on = model.likelihood(&laser, &[(0.55, 0.0), (0.55, 0.1)], 4.0);
        let off = model.likelihood(&laser, &[(0.2, 0.0), (0.2, 0.1)], 4.0);
        assert!(on > off + 0.5, "on {on} off {off}");
    }
}
