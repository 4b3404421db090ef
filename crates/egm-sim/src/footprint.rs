//! 2D footprints of parts and the exact ray/footprint queries the sensors need.
//!
//! rapier2d holds the same shapes for the physics; the sensors use these analytic forms
//! because a camera ray needs the *interval* a ray spends inside a footprint (entry and
//! exit), which a plain first-hit ray cast does not give.

use egm_core::Pose2;
use serde::{Deserialize, Serialize};

/// Most vertices a convex polygon footprint may have (kept inline for cache-friendly tests).
pub const MAX_VERTS: usize = 8;

/// A footprint shape in its part's local frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    Circle {
        radius: f64,
    },
    /// An axis-aligned box in the part frame, given by half extents.
    Box {
        half_x: f64,
        half_y: f64,
    },
    /// A convex polygon (3..=8 vertices, any winding).
    Polygon {
        points: Vec<[f64; 2]>,
    },
}

impl Shape {
    /// The vertices of the polygonal shapes in the part frame (none for a circle).
    pub fn vertices(&self) -> Vec<[f64; 2]> {
        match self {
            Shape::Circle { .. } => Vec::new(),
            Shape::Box { half_x, half_y } => vec![
                [-half_x, -half_y],
                [*half_x, -half_y],
                [*half_x, *half_y],
                [-half_x, *half_y],
            ],
            Shape::Polygon { points } => points.clone(),
        }
    }
}

/// A footprint placed in the world frame, with its height band: what sensors test against.
#[derive(Debug, Clone, Copy)]
pub struct Geom {
    /// Centre (circle centre or polygon vertex centroid).
    pub cx: f64,
    pub cy: f64,
    /// Bounding radius about the centre (the circle's radius for a circle).
    pub r: f64,
    /// 0 for a circle, else the number of polygon vertices (counter-clockwise).
    pub n: u8,
    pub verts: [[f64; 2]; MAX_VERTS],
    /// Per edge: outward normal (nx, ny) and offset c, inside ⇔ n·p ≤ c for every edge.
    pub edges: [[f64; 3]; MAX_VERTS],
    pub z_min: f64,
    pub z_max: f64,
    /// False while the object is not (yet) in the world.
    pub active: bool,
}

impl Geom {
    /// Places `shape` at `pose` (world frame) with the band [z_min, z_max].
    pub fn new(shape: &Shape, pose: &Pose2, z_min: f64, z_max: f64) -> Geom {
        let mut g = Geom {
            cx: pose.x,
            cy: pose.y,
            r: 0.0,
            n: 0,
            verts: [[0.0; 2]; MAX_VERTS],
            edges: [[0.0; 3]; MAX_VERTS],
            z_min,
            z_max,
            active: true,
        };
        match shape {
            Shape::Circle { radius } => g.r = *radius,
            _ => g.set_polygon(&shape.vertices(), pose),
        }
        g
    }

    fn set_polygon(&mut self, local: &[[f64; 2]], pose: &Pose2) {
        let n = local.len().min(MAX_VERTS);
        let mut area2 = 0.0;
        for (v, l) in self.verts.iter_mut().zip(&local[..n]) {
            let (x, y) = pose.transform_point(l[0], l[1]);
            *v = [x, y];
        }
        for i in 0..n {
            let a = self.verts[i];
            let b = self.verts[(i + 1) % n];
            area2 += a[0] * b[1] - b[0] * a[1];
        }
        if area2 < 0.0 {
            self.verts[..n].reverse();
        }
        let (mut sx, mut sy) = (0.0, 0.0);
        for v in &self.verts[..n] {
            sx += v[0];
            sy += v[1];
        }
        self.cx = sx / n as f64;
        self.cy = sy / n as f64;
        self.r = self.verts[..n]
            .iter()
            .map(|v| (v[0] - self.cx).hypot(v[1] - self.cy))
            .fold(0.0, f64::max);
        for i in 0..n {
            let a = self.verts[i];
            let b = self.verts[(i + 1) % n];
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let len = ex.hypot(ey).max(1e-12);
            // CCW polygon: the outward normal of edge a→b is (ey, -ex).
            let (nx, ny) = (ey / len, -ex / len);
            self.edges[i] = [nx, ny, nx * a[0] + ny * a[1]];
        }
        self.n = n as u8;
    }

    /// The interval [s_in, s_out] of the ray o + s·u (u unit) inside the footprint, if the
    /// infinite line meets it; s_in may be negative (origin inside or behind).
    #[inline]
    pub fn ray_interval(&self, ox: f64, oy: f64, ux: f64, uy: f64) -> Option<(f64, f64)> {
        if self.n == 0 {
            let (dx, dy) = (ox - self.cx, oy - self.cy);
            let b = ux * dx + uy * dy;
            let c = dx * dx + dy * dy - self.r * self.r;
            let disc = b * b - c;
            if disc < 0.0 {
                return None;
            }
            let sq = disc.sqrt();
            return Some((-b - sq, -b + sq));
        }
        // Cyrus–Beck clipping against the edge half-planes.
        let mut s_in = f64::NEG_INFINITY;
        let mut s_out = f64::INFINITY;
        for e in &self.edges[..self.n as usize] {
            let denom = e[0] * ux + e[1] * uy;
            let num = e[2] - (e[0] * ox + e[1] * oy);
            if denom.abs() < 1e-15 {
                if num < 0.0 {
                    return None;
                }
                continue;
            }
            let s = num / denom;
            if denom < 0.0 {
                s_in = s_in.max(s);
            } else {
                s_out = s_out.min(s);
            }
            if s_in > s_out {
                return None;
            }
        }
        Some((s_in, s_out))
    }

    /// Distance from (x, y) to the footprint (0 inside).
    pub fn distance(&self, x: f64, y: f64) -> f64 {
        if self.n == 0 {
            return ((x - self.cx).hypot(y - self.cy) - self.r).max(0.0);
        }
        let n = self.n as usize;
        let inside = self.edges[..n].iter().all(|e| e[0] * x + e[1] * y <= e[2]);
        if inside {
            return 0.0;
        }
        let mut best = f64::INFINITY;
        for i in 0..n {
            let a = self.verts[i];
            let b = self.verts[(i + 1) % n];
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let l2 = (ex * ex + ey * ey).max(1e-24);
            let t = (((x - a[0]) * ex + (y - a[1]) * ey) / l2).clamp(0.0, 1.0);
            best = best.min((x - a[0] - t * ex).hypot(y - a[1] - t * ey));
        }
        best
    }

    /// The outline in the world frame (a circle as a 24-gon), for drawing.
    pub fn outline(&self) -> Vec<[f64; 2]> {
        if self.n == 0 {
            (0..24)
                .map(|k| {
                    let a = k as f64 * std::f64::consts::TAU / 24.0;
                    [self.cx + self.r * a.cos(), self.cy + self.r * a.sin()]
                })
                .collect()
        } else {
            self.verts[..self.n as usize].to_vec()
        }
    }

    /// Axis-aligned bounds (min x, min y, max x, max y).
    pub fn aabb(&self) -> [f64; 4] {
        if self.n == 0 {
            return [
                self.cx - self.r,
                self.cy - self.r,
                self.cx + self.r,
                self.cy + self.r,
            ];
        }
        let mut b = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for v in &self.verts[..self.n as usize] {
            b[0] = b[0].min(v[0]);
            b[1] = b[1].min(v[1]);
            b[2] = b[2].max(v[0]);
            b[3] = b[3].max(v[1]);
        }
        b
    }

    /// Whether the band overlaps [lo, hi] (touching counts).
    #[inline]
    pub fn band_overlaps(&self, lo: f64, hi: f64) -> bool {
        self.z_min <= hi && self.z_max >= lo
    }
}

/// Whether a polygon (any winding) is convex and non-degenerate.
pub fn is_convex(points: &[[f64; 2]]) -> bool {
    let n = points.len();
    if n < 3 {
        return false;
    }
    let mut sign = 0.0;
    for i in 0..n {
        let a = points[i];
        let b = points[(i + 1) % n];
        let c = points[(i + 2) % n];
        let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        if cross.abs() < 1e-12 {
            continue;
        }
        if sign == 0.0 {
            sign = cross.signum();
        } else if cross.signum() != sign {
            return false;
        }
    }
    sign != 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_interval_and_distance() {
        let g = Geom::new(
            &Shape::Box {
                half_x: 1.0,
                half_y: 0.5,
            },
            &Pose2::new(5.0, 0.0, 0.0),
            0.0,
            1.0,
        );
        let (a, b) = g.ray_interval(0.0, 0.0, 1.0, 0.0).expect("hit");
        assert!((a - 4.0).abs() < 1e-12 && (b - 6.0).abs() < 1e-12);
        assert!(g.ray_interval(0.0, 1.0, 1.0, 0.0).is_none());
        assert!((g.distance(5.0, 1.5) - 1.0).abs() < 1e-12);
        assert_eq!(g.distance(5.5, 0.2), 0.0);
    }

    #[test]
    fn rotated_box_and_circle() {
        let g = Geom::new(
            &Shape::Box {
                half_x: 1.0,
                half_y: 1.0,
            },
            &Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_4),
            0.0,
            1.0,
        );
        let (a, _) = g.ray_interval(-5.0, 0.0, 1.0, 0.0).expect("hit");
        assert!((a - (5.0 - 2f64.sqrt())).abs() < 1e-9);
        let c = Geom::new(
            &Shape::Circle { radius: 0.5 },
            &Pose2::new(2.0, 0.0, 0.0),
            0.0,
            1.0,
        );
        let (a, b) = c.ray_interval(0.0, 0.0, 1.0, 0.0).expect("hit");
        assert!((a - 1.5).abs() < 1e-12 && (b - 2.5).abs() < 1e-12);
    }

    #[test]
    fn convexity() {
        assert!(is_convex(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]));
        assert!(!is_convex(&[
            [0.0, 0.0],
            [2.0, 0.0],
            [0.5, 0.5],
            [0.0, 2.0]
        ]));
    }
}
