//! The pose graph: variables are planar poses (nodes and submaps in the `map` frame),
//! edges are relative-pose measurements between two of them with a diagonal information
//! and an optional robust kernel. Konolige-style sparse pose adjustment residual:
//! e = h(a, b) − z with h = (R_aᵀ(t_b − t_a), θ_b − θ_a).

use super::robust::RobustKernel;
use crate::geometry::{normalize_angle, Pose2};
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EdgeKind {
    /// A node in a submap it was inserted into (local SLAM).
    Intra,
    /// Local-SLAM motion between consecutive nodes.
    Consecutive,
    /// A node matched against an older, finished submap.
    LoopClosure,
}

#[derive(Debug, Clone)]
pub struct Edge {
    /// Variable indices: `b` measured in `a`'s frame.
    pub a: usize,
    pub b: usize,
    /// Measured pose of `b` in `a`'s frame.
    pub z: Pose2,
    /// Inverse variances of (x, y, θ) of the residual.
    pub info: [f64; 3],
    pub kernel: RobustKernel,
    pub kind: EdgeKind,
    /// Switched off by the consistency check (a rejected closure).
    pub active: bool,
}

impl Edge {
    pub fn new(
        a: usize,
        b: usize,
        z: Pose2,
        sigma_xy: f64,
        sigma_theta: f64,
        kind: EdgeKind,
    ) -> Self {
        Edge {
            a,
            b,
            z,
            info: [
                1.0 / (sigma_xy * sigma_xy),
                1.0 / (sigma_xy * sigma_xy),
                1.0 / (sigma_theta * sigma_theta),
            ],
            kernel: RobustKernel::None,
            kind,
            active: true,
        }
    }

    /// The residual e = h(a, b) − z.
    #[inline]
    pub fn residual(&self, pa: &Pose2, pb: &Pose2) -> [f64; 3] {
        let (s, c) = pa.theta.sin_cos();
        let (dx, dy) = (pb.x - pa.x, pb.y - pa.y);
        [
            c * dx + s * dy - self.z.x,
            -s * dx + c * dy - self.z.y,
            normalize_angle(pb.theta - pa.theta - self.z.theta),
        ]
    }

    /// Mahalanobis distance of the residual.
    #[inline]
    pub fn distance(&self, pa: &Pose2, pb: &Pose2) -> f64 {
        let e = self.residual(pa, pb);
        (0..3)
            .map(|k| e[k] * e[k] * self.info[k])
            .sum::<f64>()
            .sqrt()
    }

    /// Jacobians of the residual with respect to a and b (rows x, y, θ; cols x, y, θ).
    #[inline]
    pub fn jacobians(&self, pa: &Pose2, pb: &Pose2) -> ([[f64; 3]; 3], [[f64; 3]; 3]) {
        let (s, c) = pa.theta.sin_cos();
        let (dx, dy) = (pb.x - pa.x, pb.y - pa.y);
        let ja = [
            [-c, -s, -s * dx + c * dy],
            [s, -c, -c * dx - s * dy],
            [0.0, 0.0, -1.0],
        ];
        let jb = [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]];
        (ja, jb)
    }
}

/// All variables and edges. Variable 0 is held fixed (it fixes the map frame).
#[derive(Debug, Clone, Default)]
pub struct PoseGraph {
    pub poses: Vec<Pose2>,
    pub edges: Vec<Edge>,
}

impl PoseGraph {
    pub fn add_pose(&mut self, p: Pose2) -> usize {
        self.poses.push(p);
        self.poses.len() - 1
    }

    pub fn add_edge(&mut self, e: Edge) -> usize {
        self.edges.push(e);
        self.edges.len() - 1
    }

    /// Total robust cost of the active edges.
    pub fn cost(&self) -> f64 {
        self.edges
            .iter()
            .filter(|e| e.active)
            .map(|e| {
                e.kernel
                    .cost(e.distance(&self.poses[e.a], &self.poses[e.b]))
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobians_match_finite_differences() {
        let e = Edge::new(0, 1, Pose2::new(0.3, -0.1, 0.2), 0.1, 0.1, EdgeKind::Intra);
        let (pa, pb) = (Pose2::new(1.0, 2.0, 0.7), Pose2::new(1.5, 1.8, -0.4));
        let (ja, jb) = e.jacobians(&pa, &pb);
        let h = 1e-7;
        for k in 0..3 {
            let bump = |p: &Pose2, d: f64| {
                let mut q = *p;
                match k {
                    0 => q.x += d,
                    1 => q.y += d,
                    _ => q.theta += d,
                }
                q
            };
            let (ra, rb) = (
                e.residual(&bump(&pa, h), &pb),
                e.residual(&pa, &bump(&pb, h)),
            );
            let r0 = e.residual(&pa, &pb);
            for row in 0..3 {
                assert!(((ra[row] - r0[row]) / h - ja[row][k]).abs() < 1e-5);
                assert!(((rb[row] - r0[row]) / h - jb[row][k]).abs() < 1e-5);
            }
        }
        // The measured relative pose has zero residual.
        let z = pb.relative_to(&pa);
        let e2 = Edge::new(0, 1, z, 0.1, 0.1, EdgeKind::Intra);
        assert!(e2.distance(&pa, &pb) < 1e-9);
    }
}
