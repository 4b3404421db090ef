//! The graph SLAM back end (Cartographer's structure in 2D): every scan is matched against
//! the current submap, so each scan has a refined pose; scans that moved enough become
//! nodes, inserted into the two active submaps; nodes and submaps are the variables of a
//! pose graph whose edges are the local matches, the local motion between consecutive
//! nodes and loop closures found by branch-and-bound search against older submaps. The
//! graph is optimised every few nodes (robust kernels and a consistency check on the
//! closures) and once more at the end.

use super::config::{GraphConfig, LoopClosureConfig, RefinementPrior};
use super::correlative::correlative_match;
use super::local_match::match_scan;
use super::optimizer::{optimize_consistent, OptimizeReport};
use super::pose_graph::{Edge, EdgeKind, PoseGraph};
use super::robust::RobustKernel;
use super::submap::Submap;
use crate::error::Result;
use crate::geometry::{normalize_angle, Pose2};
use crate::grid::{OccupancyMap, SlamGrid};
use crate::io::tum::StampedPose;
use crate::matching::{search, voxel_filter, MaxGridStack, PreparedScan, SearchWindow};
use crate::scan::LaserScan;
use crate::slam::{Admission, InputReport, OdometryGate};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// Totals of a run (written to run.json).
#[derive(Debug, Clone, Default, Serialize)]
pub struct GraphStats {
    pub scans: usize,
    pub nodes: usize,
    pub submaps: usize,
    pub finished_submaps: usize,
    pub intra_edges: usize,
    pub consecutive_edges: usize,
    /// Branch-and-bound searches run, closures they found (edges added), and closures the
    /// consistency check switched off.
    pub closure_searches: usize,
    pub closures_found: usize,
    pub closures_rejected: usize,
    /// Closures added without the kernel because others of their round agreed with them.
    pub closures_trusted: usize,
    /// The widest half-width (m) a closure search's translation window reached.
    pub widest_window: f64,
    /// Searches whose window was held at `loop_closure.max_linear_window`: the travel since
    /// the last kept closure implied more drift than the cap lets a search undo, so a loop
    /// that drifted further stays open.
    pub searches_at_window_cap: usize,
    pub optimisations: usize,
    pub optimisation_seconds: f64,
    pub optimisation_max_seconds: f64,
    /// Wall time of the local matching, the correlative search (part of it) included.
    pub local_match_seconds: f64,
    pub correlative_seconds: f64,
    /// Poses scored by the correlative search, all scans together.
    pub correlative_candidates: usize,
    /// Scans whose odometry turn the search did not believe: they fitted the submap
    /// better where the robot stood before (`correlative.turn_doubt_margin`).
    pub odometry_turns_overruled: usize,
    pub closure_search_seconds: f64,
    /// Mean interpolated submap probability at the scan points after local matching.
    pub mean_local_score: f64,
    /// Non-zeros of the last Cholesky factor.
    pub factor_nonzeros: usize,
}

struct Node {
    scan_index: usize,
    local: Pose2,
    var: usize,
    /// Distance along the nodes' local poses from the first node (m).
    travel: f64,
    /// Thinned hits (base_link) for the loop-closure search and its refinement.
    closure_points: Vec<(f64, f64)>,
    refine_points: Vec<(f64, f64)>,
    /// The scan for the final map (base_link).
    origin: (f64, f64),
    rays: Vec<(f64, f64)>,
    ray_hit: Vec<bool>,
    submaps: Vec<usize>,
}

struct SubmapSlot {
    submap: Submap,
    var: usize,
    stack: Option<MaxGridStack>,
    /// Nodes near this submap so far (the sampler of the closure search).
    candidates: usize,
}

struct PendingSearch {
    node: usize,
    submap: usize,
    /// The node's pose in the submap's frame, by the graph's estimate.
    guess: Pose2,
    linear_window: f64,
}

struct ScanRecord {
    stamp: f64,
    local: Pose2,
    /// The last node at or before this scan.
    node: usize,
}

pub struct GraphSlam {
    cfg: GraphConfig,
    graph: PoseGraph,
    submaps: Vec<SubmapSlot>,
    active: Vec<usize>,
    nodes: Vec<Node>,
    scans: Vec<ScanRecord>,
    /// Odometry plausibility, as the filter's; holds the last accepted reading.
    gate: OdometryGate,
    local_pose: Pose2,
    last_node_stamp: f64,
    nodes_since_optimisation: usize,
    closures_since_optimisation: usize,
    /// Closure searches chosen when their node was added, run (in parallel) just before
    /// the next optimisation.
    pending_searches: Vec<PendingSearch>,
    /// (edge, node) of every closure added to the graph.
    closure_edges: Vec<(usize, usize)>,
    /// `travel` of the latest node with a closure the graph kept.
    closed_travel: f64,
    score_sum: f64,
    stats: GraphStats,
    reports: Vec<OptimizeReport>,
}

impl GraphSlam {
    pub fn new(cfg: GraphConfig) -> Result<Self> {
        cfg.validate()?;
        Ok(GraphSlam {
            gate: OdometryGate::new(cfg.odometry_bounds),
            cfg,
            graph: PoseGraph::default(),
            submaps: Vec::new(),
            active: Vec::new(),
            nodes: Vec::new(),
            scans: Vec::new(),
            local_pose: Pose2::IDENTITY,
            last_node_stamp: f64::NEG_INFINITY,
            nodes_since_optimisation: 0,
            closures_since_optimisation: 0,
            pending_searches: Vec::new(),
            closure_edges: Vec::new(),
            closed_travel: 0.0,
            score_sum: 0.0,
            stats: GraphStats::default(),
            reports: Vec::new(),
        })
    }

    pub fn config(&self) -> &GraphConfig {
        &self.cfg
    }

    /// Feeds one scan with the odometry pose at its time and the laser's mounting in
    /// `base_link`. Returns whether the scan became a node of the graph.
    pub fn process(&mut self, odom: Pose2, scan: &LaserScan, mount: &Pose2) -> Result<bool> {
        let admission = self.gate.admit_scan(self.scans.len(), odom, scan, mount)?;
        if let Admission::Skipped { .. } = admission {
            // Not matched or mapped; the scan keeps the last accepted pose.
            self.scans.push(ScanRecord {
                stamp: scan.stamp,
                local: self.local_pose,
                node: self.nodes.len().saturating_sub(1),
            });
            self.stats.scans = self.scans.len();
            return Ok(false);
        }
        let cfg = &self.cfg;
        let prepared = PreparedScan::new(
            scan,
            mount,
            cfg.usable_range,
            cfg.resolution,
            0,
            cfg.no_return_range.min(cfg.usable_range),
        );
        let predicted = match admission {
            Admission::First => Pose2::IDENTITY,
            Admission::Moved { prev } => self.local_pose.compose(&odom.relative_to(&prev)),
            // a reset: no motion over the jump
            Admission::Reanchored { .. } | Admission::Skipped { .. } => self.local_pose,
        };
        // A turn the search window cannot hold may be the odometry's, not the robot's.
        let doubted = cfg.correlative.turn_doubt_margin.filter(|_| {
            normalize_angle(predicted.theta - self.local_pose.theta).abs()
                > cfg.correlative.angular_window
        });
        let points = voxel_filter(&prepared.hits, cfg.local_match.voxel_size);
        let t0 = Instant::now();
        let mut local = predicted;
        if let Some(&front) = self.active.first() {
            let sub = &self.submaps[front].submap;
            if sub.insertions >= cfg.local_match.min_submap_nodes && !points.is_empty() {
                let predicted_in_sub = predicted.relative_to(&sub.origin);
                let (mut guess, mut prior) = (predicted_in_sub, predicted_in_sub);
                if cfg.correlative.enabled {
                    let tc = Instant::now();
                    let search = |centre: Pose2| {
                        correlative_match(&sub.grid, &points, centre, &cfg.correlative)
                            .map(|c| (centre, c))
                    };
                    let mut found = search(predicted_in_sub);
                    if let Some(margin) = doubted {
                        let still = search(self.local_pose.relative_to(&sub.origin));
                        if let (Some((_, a)), Some((_, b))) = (&found, &still) {
                            self.stats.correlative_candidates += b.candidates;
                            if b.value > a.value * (1.0 + margin) {
                                found = still;
                                self.stats.odometry_turns_overruled += 1;
                            }
                        }
                    }
                    if let Some((centre, c)) = found {
                        guess = c.pose;
                        prior = match cfg.correlative.prior {
                            RefinementPrior::Prediction => centre,
                            RefinementPrior::SearchRotation => {
                                Pose2::new(centre.x, centre.y, c.pose.theta)
                            }
                            RefinementPrior::Search => c.pose,
                        };
                        self.stats.correlative_candidates += c.candidates;
                    }
                    self.stats.correlative_seconds += tc.elapsed().as_secs_f64();
                }
                let m = match_scan(&sub.grid, &points, guess, prior, &cfg.local_match);
                if m.pose.is_finite() {
                    local = sub.origin.compose(&m.pose);
                    self.score_sum += m.score;
                }
            }
        }
        self.stats.local_match_seconds += t0.elapsed().as_secs_f64();
        self.local_pose = local;
        let is_node = match self.nodes.last() {
            None => true,
            Some(last) => {
                let d = local.relative_to(&last.local);
                let m = &self.cfg.motion_filter;
                d.translation_norm() >= m.distance
                    || d.theta.abs() >= m.angle
                    || (m.time >= 0.0 && scan.stamp - self.last_node_stamp >= m.time)
            }
        };
        if is_node {
            self.last_node_stamp = scan.stamp;
            self.add_node(local, &prepared, points)?;
        }
        self.scans.push(ScanRecord {
            stamp: scan.stamp,
            local,
            node: self.nodes.len() - 1,
        });
        self.stats.scans = self.scans.len();
        Ok(is_node)
    }

    /// Checks `odom` against the odometry bounds (as the filter does): `false` skips the
    /// scan; two consecutive readings that agree after a jump are an odometry reset, and
    /// the back end continues from the new frame as if the robot had not moved over it.
    /// What the back end noticed about its inputs (stamps, odometry jumps).
    pub fn input_report(&self) -> &InputReport {
        self.gate.report()
    }

    /// Map-frame pose minus local pose at the last node: what carries a new local pose
    /// into the map frame.
    fn correction(&self) -> Pose2 {
        match self.nodes.last() {
            None => Pose2::IDENTITY,
            Some(n) => self.graph.poses[n.var].compose(&n.local.inverse()),
        }
    }

    fn add_node(
        &mut self,
        local: Pose2,
        prepared: &PreparedScan,
        points: Vec<(f64, f64)>,
    ) -> Result<()> {
        let corr = self.correction();
        let scfg = self.cfg.submap.clone();
        let need_new = match self.active.last() {
            None => true,
            Some(&b) => self.submaps[b].submap.insertions >= scfg.nodes_per_submap,
        };
        if need_new {
            let submap = Submap::new(local, self.cfg.resolution, &scfg, self.cfg.clear_from);
            let var = self.graph.add_pose(corr.compose(&submap.origin));
            self.submaps.push(SubmapSlot {
                submap,
                var,
                stack: None,
                candidates: 0,
            });
            self.active.push(self.submaps.len() - 1);
            self.stats.submaps = self.submaps.len();
        }
        let var = self.graph.add_pose(corr.compose(&local));
        let o = &self.cfg.optimizer;
        let (isx, ist) = (o.intra_sigma_xy, o.intra_sigma_theta);
        let (csx, cst) = (o.consecutive_sigma_xy, o.consecutive_sigma_theta);
        for &s in &self.active {
            let slot = &mut self.submaps[s];
            slot.submap
                .insert(&local, prepared.origin, &prepared.rays, &prepared.ray_hit);
            let z = local.relative_to(&slot.submap.origin);
            self.graph
                .add_edge(Edge::new(slot.var, var, z, isx, ist, EdgeKind::Intra));
            self.stats.intra_edges += 1;
        }
        if let Some(prev) = self.nodes.last() {
            let z = local.relative_to(&prev.local);
            self.graph
                .add_edge(Edge::new(prev.var, var, z, csx, cst, EdgeKind::Consecutive));
            self.stats.consecutive_edges += 1;
        }
        let travel = self.nodes.last().map_or(0.0, |prev| {
            prev.travel + local.relative_to(&prev.local).translation_norm()
        });
        let node = Node {
            scan_index: self.scans.len(),
            local,
            var,
            travel,
            closure_points: voxel_filter(&points, self.cfg.loop_closure.voxel_size)
                .into_iter()
                .filter(|p| {
                    (p.0 - prepared.origin.0).hypot(p.1 - prepared.origin.1)
                        <= self.cfg.loop_closure.max_range
                })
                .collect(),
            refine_points: points,
            origin: prepared.origin,
            rays: prepared.rays.clone(),
            ray_hit: prepared.ray_hit.clone(),
            submaps: self.active.clone(),
        };
        self.nodes.push(node);
        self.stats.nodes = self.nodes.len();
        if let Some(&front) = self.active.first() {
            if self.submaps[front].submap.insertions >= 2 * scfg.nodes_per_submap {
                self.submaps[front].submap.finish();
                self.active.remove(0);
                self.stats.finished_submaps += 1;
            }
        }
        self.search_closures(self.nodes.len() - 1);
        self.nodes_since_optimisation += 1;
        if self.nodes_since_optimisation >= self.cfg.optimizer.every_n_nodes {
            self.optimise()?;
        }
        Ok(())
    }

    /// Chooses the finished submaps near the node's estimate to search it against (the
    /// nearest first, every `every_nth`-th candidate of each submap). The searches wait
    /// for the next optimisation: until then no pose of the graph changes, so what they
    /// find does not depend on when they run.
    fn search_closures(&mut self, n: usize) {
        let lc = &self.cfg.loop_closure;
        let since_closure = self.nodes[n].travel - self.closed_travel;
        let growth = window_growth(lc, since_closure);
        let node_pose = self.graph.poses[self.nodes[n].var];
        let mut near: Vec<(f64, usize, Pose2)> = (0..self.submaps.len())
            .filter(|&s| self.submaps[s].submap.finished && !self.nodes[n].submaps.contains(&s))
            .map(|s| {
                let rel = node_pose.relative_to(&self.graph.poses[self.submaps[s].var]);
                (rel.translation_norm(), s, rel)
            })
            .filter(|c| c.0 <= lc.max_distance + growth)
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        for &(_, s, rel) in near.iter().take(lc.max_submaps_per_node) {
            let slot = &mut self.submaps[s];
            slot.candidates += 1;
            if (slot.candidates - 1).is_multiple_of(lc.every_nth) {
                self.pending_searches.push(PendingSearch {
                    node: n,
                    submap: s,
                    guess: rel,
                    linear_window: lc.linear_window + growth,
                });
            }
        }
    }

    /// Runs the pending closure searches, in parallel (branch and bound, then the local
    /// refinement), and adds the closures they find in the order they were chosen.
    fn run_closure_searches(&mut self) {
        if self.pending_searches.is_empty() {
            return;
        }
        let t0 = Instant::now();
        let lc = &self.cfg.loop_closure;
        let pending = std::mem::take(&mut self.pending_searches);
        for p in &pending {
            let slot = &mut self.submaps[p.submap];
            slot.stack
                .get_or_insert_with(|| MaxGridStack::new(&slot.submap.grid, lc.depth));
        }
        let (nodes, submaps, local) = (&self.nodes, &self.submaps, &self.cfg.local_match);
        let found: Vec<Option<Edge>> = pending
            .par_iter()
            .map(|p| {
                let (node, slot) = (&nodes[p.node], &submaps[p.submap]);
                let stack = slot.stack.as_ref()?;
                let window = SearchWindow {
                    linear: p.linear_window,
                    angular: lc.angular_window,
                };
                let found = search(stack, &node.closure_points, p.guess, window, lc.min_score)?;
                let refined = match_scan(
                    &slot.submap.grid,
                    &node.refine_points,
                    found.pose,
                    found.pose,
                    local,
                );
                refined.pose.is_finite().then(|| {
                    let mut e = Edge::new(
                        slot.var,
                        node.var,
                        refined.pose,
                        lc.sigma_xy,
                        lc.sigma_theta,
                        EdgeKind::LoopClosure,
                    );
                    e.kernel = lc.kernel;
                    e
                })
            })
            .collect();
        let found = trust_agreeing_groups(found, &pending, &self.nodes, lc);
        self.stats.closure_searches += pending.len();
        for p in &pending {
            self.stats.widest_window = self.stats.widest_window.max(p.linear_window);
            self.stats.searches_at_window_cap +=
                usize::from(p.linear_window >= lc.max_linear_window && lc.window_growth > 0.0);
        }
        for (p, e) in pending.iter().zip(found) {
            let Some(e) = e else { continue };
            if e.kernel == RobustKernel::None && lc.kernel != RobustKernel::None {
                self.stats.closures_trusted += 1;
            }
            let k = self.graph.add_edge(e);
            self.closure_edges.push((k, p.node));
            self.stats.closures_found += 1;
            self.closures_since_optimisation += 1;
        }
        self.stats.closure_search_seconds += t0.elapsed().as_secs_f64();
    }

    fn optimise(&mut self) -> Result<()> {
        self.run_closure_searches();
        let o = &self.cfg.optimizer;
        let r = optimize_consistent(
            &mut self.graph,
            o.max_iterations,
            self.cfg.loop_closure.reject_distance,
            o.rejection_rounds,
        )?;
        self.stats.optimisations += 1;
        self.stats.optimisation_seconds += r.seconds;
        self.stats.optimisation_max_seconds = self.stats.optimisation_max_seconds.max(r.seconds);
        self.stats.closures_rejected += r.rejected.len();
        let kept = self
            .closure_edges
            .iter()
            .filter(|&&(e, _)| self.graph.edges[e].active);
        if let Some(travel) = kept.map(|&(_, n)| self.nodes[n].travel).reduce(f64::max) {
            self.closed_travel = travel;
        }
        self.stats.factor_nonzeros = r.factor_nonzeros;
        self.reports.push(r);
        self.nodes_since_optimisation = 0;
        self.closures_since_optimisation = 0;
        Ok(())
    }

    /// Optimises the graph once more if nodes or closures were added since the last time
    /// (call at the end of a log, before reading the map and trajectory).
    pub fn finish(&mut self) -> Result<()> {
        if self.nodes_since_optimisation > 0 || self.closures_since_optimisation > 0 {
            self.optimise()?;
        }
        Ok(())
    }

    pub fn stats(&self) -> GraphStats {
        let mut s = self.stats.clone();
        s.mean_local_score = self.score_sum / self.scans.len().max(1) as f64;
        s
    }

    /// One report per optimisation.
    pub fn optimisation_reports(&self) -> &[OptimizeReport] {
        &self.reports
    }

    pub fn scans_processed(&self) -> usize {
        self.scans.len()
    }

    /// The newest scan's pose in the map frame.
    pub fn current_pose(&self) -> Pose2 {
        self.correction().compose(&self.local_pose)
    }

    /// The pose graph (variables: submaps and nodes in the order they were made).
    pub fn pose_graph(&self) -> &PoseGraph {
        &self.graph
    }

    /// Map-frame poses of the nodes.
    pub fn node_poses(&self) -> Vec<Pose2> {
        self.nodes.iter().map(|n| self.graph.poses[n.var]).collect()
    }

    /// The pose of every scan: its local pose carried by the corrections of the nodes on
    /// either side (blended by scan index when `interpolate_trajectory`).
    pub fn trajectory(&self) -> Vec<StampedPose> {
        let corr = |k: usize| {
            let n = &self.nodes[k];
            self.graph.poses[n.var].compose(&n.local.inverse())
        };
        self.scans
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let k = s.node;
                let from_prev = corr(k).compose(&s.local);
                let pose = match self.nodes.get(k + 1) {
                    Some(next)
                        if self.cfg.interpolate_trajectory && self.nodes[k].scan_index != i =>
                    {
                        let from_next = corr(k + 1).compose(&s.local);
                        let a = self.nodes[k].scan_index;
                        let t = (i - a) as f64 / (next.scan_index - a) as f64;
                        from_prev.interpolate(&from_next, t)
                    }
                    _ => from_prev,
                };
                StampedPose {
                    stamp: s.stamp,
                    pose,
                }
            })
            .collect()
    }

    /// Every node's scan integrated at its optimised pose into a counting grid.
    fn render(&self) -> SlamGrid {
        let mut grid = SlamGrid::new(self.cfg.resolution, self.cfg.map_occupied_threshold);
        let mut ends = Vec::new();
        for n in &self.nodes {
            let p = self.graph.poses[n.var];
            ends.clear();
            ends.extend(n.rays.iter().map(|q| p.transform_point(q.0, q.1)));
            grid.integrate(
                p.transform_point(n.origin.0, n.origin.1),
                &ends,
                &n.ray_hit,
                self.cfg.clear_from,
            );
        }
        grid
    }

    /// The map: 1 occupied, 0 free, -1 unknown.
    pub fn map(&self) -> OccupancyMap {
        self.render()
            .to_occupancy_map(self.cfg.map_occupied_threshold)
    }

    /// The raw (hits, visits) counts behind [`GraphSlam::map`].
    pub fn map_counts(&self) -> (OccupancyMap, OccupancyMap) {
        self.render().to_counts()
    }

    /// (submaps, bytes of their grids and max-grid stacks).
    pub fn map_memory(&self) -> (usize, usize) {
        let bytes = self
            .submaps
            .iter()
            .map(|s| {
                let (_, _, w, h) = s.submap.grid.extent();
                (w * h) as usize * 4 + s.stack.as_ref().map_or(0, |st| st.bytes())
            })
            .sum();
        (self.submaps.len(), bytes)
    }
}

/// How much wider than `linear_window` (and `max_distance`) the closure search of a node
/// is that `since_closure` metres of travel separate from the last node with a closure.
fn window_growth(lc: &LoopClosureConfig, since_closure: f64) -> f64 {
    (lc.window_growth * since_closure.max(0.0)).min(lc.max_linear_window - lc.linear_window)
}

/// Drops the kernel of the closures that at least `trusted_group − 1` others of the same
/// round against the same submap agree with: two closures agree when the relative pose
/// they imply between their nodes is local SLAM's within `reject_distance` (their
/// covariances added). Closures that corroborate each other this way are very unlikely
/// to be false, and a kernel would keep them from undoing a large drift.
fn trust_agreeing_groups(
    mut found: Vec<Option<Edge>>,
    pending: &[PendingSearch],
    nodes: &[Node],
    lc: &LoopClosureConfig,
) -> Vec<Option<Edge>> {
    if lc.trusted_group == 0 {
        return found;
    }
    let info = [
        0.5 / (lc.sigma_xy * lc.sigma_xy),
        0.5 / (lc.sigma_xy * lc.sigma_xy),
        0.5 / (lc.sigma_theta * lc.sigma_theta),
    ];
    let agree = |i: usize, j: usize| -> bool {
        let (Some(a), Some(b)) = (&found[i], &found[j]) else {
            return false;
        };
        let (ni, nj) = (&nodes[pending[i].node], &nodes[pending[j].node]);
        let implied = b.z.relative_to(&a.z);
        let d = implied.relative_to(&nj.local.relative_to(&ni.local));
        let m2 = d.x * d.x * info[0] + d.y * d.y * info[1] + d.theta * d.theta * info[2];
        m2.sqrt() <= lc.reject_distance
    };
    let trusted: Vec<bool> = (0..found.len())
        .map(|i| {
            found[i].is_some()
                && (0..found.len())
                    .filter(|&j| j != i && pending[j].submap == pending[i].submap && agree(i, j))
                    .count()
                    + 1
                    >= lc.trusted_group
        })
        .collect();
    for (e, t) in found.iter_mut().zip(trusted) {
        if let (Some(e), true) = (e, t) {
            e.kernel = RobustKernel::None;
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(local: Pose2) -> Node {
        Node {
            scan_index: 0,
            local,
            var: 0,
            travel: 0.0,
            closure_points: Vec::new(),
            refine_points: Vec::new(),
            origin: (0.0, 0.0),
            rays: Vec::new(),
            ray_hit: Vec::new(),
            submaps: Vec::new(),
        }
    }

    fn closure(z: Pose2, lc: &LoopClosureConfig) -> Option<Edge> {
        let mut e = Edge::new(0, 1, z, lc.sigma_xy, lc.sigma_theta, EdgeKind::LoopClosure);
        e.kernel = lc.kernel;
        Some(e)
    }

    #[test]
    fn closures_that_agree_with_each_other_are_trusted_a_lone_one_is_not() {
        let lc = LoopClosureConfig::default();
        // Four nodes 0.5 m apart along x; local SLAM knows their relative poses.
        let nodes: Vec<Node> = (0..4)
            .map(|k| node(Pose2::new(0.5 * k as f64, 0.0, 0.0)))
            .collect();
        // Three closures against submap 0 put the nodes 3 m off the graph's estimate,
        // all by the same offset: they agree with each other. The fourth is 0.5 m off
        // the others; the fifth is the only one against submap 1.
        let shifted = |k: usize, dy: f64| Pose2::new(3.0 + 0.5 * k as f64, 1.0 + dy, 0.05);
        let found = vec![
            closure(shifted(0, 0.0), &lc),
            closure(shifted(1, 0.0), &lc),
            closure(shifted(2, 0.0), &lc),
            closure(shifted(3, 0.5), &lc),
            closure(shifted(3, 0.0), &lc),
            None,
        ];
        let pending: Vec<PendingSearch> = [(0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (2, 1)]
            .into_iter()
            .map(|(node, submap)| PendingSearch {
                node,
                submap,
                guess: Pose2::IDENTITY,
                linear_window: lc.linear_window,
            })
            .collect();
        let out = trust_agreeing_groups(found.clone(), &pending, &nodes, &lc);
        let trusted: Vec<bool> = out
            .iter()
            .map(|e| e.as_ref().is_some_and(|e| e.kernel == RobustKernel::None))
            .collect();
        assert_eq!(trusted, [true, true, true, false, false, false]);
        let none = LoopClosureConfig {
            trusted_group: 0,
            ..lc.clone()
        };
        let out = trust_agreeing_groups(found, &pending, &nodes, &none);
        assert!(out.iter().flatten().all(|e| e.kernel == lc.kernel));
    }

    #[test]
    fn the_closure_window_widens_with_travel_since_the_last_closure() {
        let lc = LoopClosureConfig::default();
        assert_eq!(window_growth(&lc, 0.0), 0.0);
        assert!((window_growth(&lc, 100.0) - 100.0 * lc.window_growth).abs() < 1e-12);
        assert_eq!(
            window_growth(&lc, 1e6),
            lc.max_linear_window - lc.linear_window
        );
    }
}
