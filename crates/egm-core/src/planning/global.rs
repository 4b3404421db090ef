//! Global planners on the costmap: Dijkstra and A* over the 8-connected grid, cost-aware
//! like ROS navfn/global_planner (a step into a cell costs its length times
//! `neutral_cost + cost_factor · cost`), and the "is my path still free" check used to replan.

use super::costmap::{Costmap, INSCRIBED_INFLATED_OBSTACLE, NO_INFORMATION};
use crate::error::{EgmError, Result};
use crate::geometry::Pose2;
use serde::{Deserialize, Serialize};
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::f64::consts::SQRT_2;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum PlannerAlgorithm {
    Dijkstra,
    #[default]
    Astar,
}

impl std::str::FromStr for PlannerAlgorithm {
    type Err = EgmError;
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "dijkstra" => Ok(PlannerAlgorithm::Dijkstra),
            "astar" | "a*" => Ok(PlannerAlgorithm::Astar),
            _ => Err(EgmError::invalid(
                "algorithm",
                s,
                "expected \"astar\" or \"dijkstra\"",
            )),
        }
    }
}

/// Global planner parameters (ROS global_planner names).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GlobalPlannerConfig {
    pub algorithm: PlannerAlgorithm,
    /// Cost of one cell length of free space (global_planner 50).
    pub neutral_cost: f64,
    /// Weight of the costmap cost per cell length (global_planner 3).
    pub cost_factor: f64,
    /// Plan through `NO_INFORMATION` cells, at neutral cost (global_planner true).
    pub allow_unknown: bool,
    /// When the goal cell itself is lethal or inscribed (a person standing on the waypoint),
    /// plan instead to the first reachable free cell within this distance of the goal, m
    /// (navfn / global_planner `default_tolerance`; 0 = fail as before). The plan then ends
    /// at that cell, short of the goal: the caller can tell by comparing the last pose.
    pub goal_tolerance: f64,
    /// A start in inscribed (not lethal) space — the robot's estimate a few cm inside the
    /// margin beside a wall — may leave it through inscribed cells within this distance of
    /// the start, m, at the inscribed cost (navfn clears the robot's own cell for the same
    /// reason). 0 = such a start is an error.
    pub start_escape: f64,
}

impl Default for GlobalPlannerConfig {
    fn default() -> Self {
        GlobalPlannerConfig {
            algorithm: PlannerAlgorithm::Astar,
            neutral_cost: 50.0,
            cost_factor: 3.0,
            allow_unknown: true,
            goal_tolerance: 0.0,
            start_escape: 0.15,
        }
    }
}

/// A planned path in `map`: poses at cell centres (θ along the path), the exact start
/// position first and the goal pose last.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub poses: Vec<Pose2>,
    /// Total cost of the cell path (same units as `neutral_cost` per cell).
    pub cost: f64,
    /// Cells taken off the open list (search effort).
    pub expanded: usize,
}

impl Plan {
    /// Path length (m) along the poses.
    pub fn length(&self) -> f64 {
        self.poses
            .windows(2)
            .map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y))
            .sum()
    }
}

#[derive(Debug, Clone, Copy)]
struct Open {
    f: f64,
    g: f64,
    cell: u32,
}
impl PartialEq for Open {
    fn eq(&self, o: &Self) -> bool {
        self.f.total_cmp(&o.f) == Ordering::Equal
    }
}
impl Eq for Open {}
impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Open {
    // Min-heap on f; among equal f, deeper (larger g) first, which shortens A* ties.
    fn cmp(&self, o: &Self) -> Ordering {
        o.f.total_cmp(&self.f).then(self.g.total_cmp(&o.g))
    }
}

/// The planner with its search buffers, reused across plans.
#[derive(Debug, Clone, Default)]
pub struct GlobalPlanner {
    pub config: GlobalPlannerConfig,
    g: Vec<f64>,
    parent: Vec<u32>,
    closed: Vec<bool>,
    heap: BinaryHeap<Open>,
}

const NONE: u32 = u32::MAX;

/// Cost multiplier of entering a cell, or `None` if the robot may not be there.
#[inline]
fn cell_weight(cfg: &GlobalPlannerConfig, c: u8) -> Option<f64> {
    if c == NO_INFORMATION {
        return cfg.allow_unknown.then_some(cfg.neutral_cost);
    }
    if c >= INSCRIBED_INFLATED_OBSTACLE {
        return None;
    }
    Some(cfg.neutral_cost + cfg.cost_factor * c as f64)
}

/// A substitute for a blocked goal may lie this much (cells) farther than the nearest free
/// cell, so that the search takes the first one on the start's side.
const SUBSTITUTE_SLACK_CELLS: f64 = 1.0;

impl GlobalPlanner {
    pub fn new(config: GlobalPlannerConfig) -> Result<Self> {
        if !(config.neutral_cost.is_finite() && config.neutral_cost > 0.0) {
            return Err(EgmError::invalid(
                "neutral_cost",
                config.neutral_cost,
                "must be finite and > 0",
            ));
        }
        for (name, v) in [
            ("cost_factor", config.cost_factor),
            ("start_escape", config.start_escape),
            ("goal_tolerance", config.goal_tolerance),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(EgmError::invalid(name, v, "must be finite and >= 0"));
            }
        }
        Ok(GlobalPlanner {
            config,
            ..Default::default()
        })
    }

    #[inline]
    fn cell_weight(&self, c: u8) -> Option<f64> {
        cell_weight(&self.config, c)
    }

    /// Distance (cells) from cell (c, r) to the nearest cell the robot may enter, within
    /// `radius` cells.
    fn nearest_free(&self, cm: &Costmap, c: usize, r: usize, radius: f64) -> Option<f64> {
        let k = radius.floor() as i64;
        let mut best: Option<f64> = None;
        for dr in -k..=k {
            for dc in -k..=k {
                let d = (dc as f64).hypot(dr as f64);
                let (vc, vr) = (c as i64 + dc, r as i64 + dr);
                if d > radius || vc < 0 || vr < 0 || vc >= cm.width as i64 || vr >= cm.height as i64
                {
                    continue;
                }
                if best.is_none_or(|b| d < b)
                    && self
                        .cell_weight(cm.cost(vc as usize, vr as usize))
                        .is_some()
                {
                    best = Some(d);
                }
            }
        }
        best
    }

    fn endpoint(&self, cm: &Costmap, what: &str, p: &Pose2) -> Result<usize> {
        if !p.is_finite() {
            return Err(EgmError::invalid(what, format!("{p:?}"), "must be finite"));
        }
        let (c, r) = cm.world_to_cell(p.x, p.y).ok_or_else(|| {
            EgmError::invalid(
                what,
                format!("({:.3}, {:.3})", p.x, p.y),
                "is outside the costmap",
            )
        })?;
        let cost = cm.cost(c, r);
        let escapes = what == "start"
            && cost == INSCRIBED_INFLATED_OBSTACLE
            && self.config.start_escape > 0.0;
        if self.cell_weight(cost).is_none() && !escapes {
            return Err(EgmError::invalid(
                what,
                format!("({:.3}, {:.3})", p.x, p.y),
                format!("is in lethal or inscribed space (cost {cost})"),
            ));
        }
        Ok(r * cm.width + c)
    }

    /// Plans from `start` to `goal` (poses in `map`) with the configured algorithm. A goal in
    /// lethal or inscribed space is an error unless `goal_tolerance` > 0; then the path ends
    /// at the first free cell (in search order: near the start's side) within that distance.
    pub fn plan(&mut self, cm: &Costmap, start: &Pose2, goal: &Pose2) -> Result<Plan> {
        let s = self.endpoint(cm, "start", start)?;
        let (t, tol_cells) = match self.endpoint(cm, "goal", goal) {
            Ok(t) => (t, 0.0),
            Err(e) if self.config.goal_tolerance <= 0.0 || !goal.is_finite() => return Err(e),
            Err(e) => {
                let Some((c, r)) = cm.world_to_cell(goal.x, goal.y) else {
                    return Err(e);
                };
                let tol = self.config.goal_tolerance / cm.resolution;
                let Some(d) = self.nearest_free(cm, c, r, tol) else {
                    return Err(e);
                };
                // Stop at the edge of the obstacle, not at the rim of the tolerance: any
                // free cell hardly farther than the nearest one will do.
                (r * cm.width + c, (d + SUBSTITUTE_SLACK_CELLS).min(tol))
            }
        };
        let substitute = tol_cells > 0.0;
        let (w, h) = (cm.width, cm.height);
        let n = w * h;
        if n >= NONE as usize {
            return Err(EgmError::invalid(
                "costmap size",
                n,
                "too many cells for the planner",
            ));
        }
        self.g.clear();
        self.g.resize(n, f64::INFINITY);
        self.parent.clear();
        self.parent.resize(n, NONE);
        self.closed.clear();
        self.closed.resize(n, false);
        self.heap.clear();
        let astar = self.config.algorithm == PlannerAlgorithm::Astar;
        let (tc, tr) = ((t % w) as i64, (t / w) as i64);
        let neutral = self.config.neutral_cost;
        // Inscribed cells near an inscribed start: passable, at the inscribed cost.
        let (sc, sr) = ((s % w) as i64, (s / w) as i64);
        let escape_cells = if cm.costs()[s] == INSCRIBED_INFLATED_OBSTACLE {
            self.config.start_escape / cm.resolution
        } else {
            -1.0
        };
        let escape_weight = neutral + self.config.cost_factor * INSCRIBED_INFLATED_OBSTACLE as f64;
        let cfg = self.config.clone();
        let weight = |v: usize, c: u8| -> Option<f64> {
            cell_weight(&cfg, c).or_else(|| {
                let d = (((v % w) as i64 - sc) as f64).hypot(((v / w) as i64 - sr) as f64);
                (c == INSCRIBED_INFLATED_OBSTACLE && d <= escape_cells).then_some(escape_weight)
            })
        };
        let within_tolerance = |i: usize| -> bool {
            let dx = ((i % w) as i64 - tc) as f64;
            let dy = ((i / w) as i64 - tr) as f64;
            dx.hypot(dy) <= tol_cells
        };
        // Octile distance × the cheapest cell weight: admissible and consistent. Toward the
        // disc around a blocked goal: the Euclidean distance to its rim, likewise.
        let heur = |i: usize| -> f64 {
            if !astar {
                return 0.0;
            }
            let dx = ((i % w) as i64 - tc).abs() as f64;
            let dy = ((i / w) as i64 - tr).abs() as f64;
            if substitute {
                return neutral * (dx.hypot(dy) - tol_cells).max(0.0);
            }
            neutral * (dx.max(dy) + (SQRT_2 - 1.0) * dx.min(dy))
        };
        self.g[s] = 0.0;
        self.heap.push(Open {
            f: heur(s),
            g: 0.0,
            cell: s as u32,
        });
        let mut expanded = 0;
        const NB: [(i64, i64, f64); 8] = [
            (1, 0, 1.0),
            (-1, 0, 1.0),
            (0, 1, 1.0),
            (0, -1, 1.0),
            (1, 1, SQRT_2),
            (1, -1, SQRT_2),
            (-1, 1, SQRT_2),
            (-1, -1, SQRT_2),
        ];
        let costs = cm.costs();
        let mut found = None;
        while let Some(Open { g, cell, .. }) = self.heap.pop() {
            let u = cell as usize;
            if self.closed[u] || g > self.g[u] {
                continue;
            }
            self.closed[u] = true;
            expanded += 1;
            if u == t || (substitute && within_tolerance(u)) {
                found = Some(u);
                break;
            }
            let (uc, ur) = ((u % w) as i64, (u / w) as i64);
            for &(dc, dr, len) in &NB {
                let (vc, vr) = (uc + dc, ur + dr);
                if vc < 0 || vr < 0 || vc >= w as i64 || vr >= h as i64 {
                    continue;
                }
                let v = vr as usize * w + vc as usize;
                if self.closed[v] {
                    continue;
                }
                let Some(wv) = weight(v, costs[v]) else {
                    continue;
                };
                if dc != 0 && dr != 0 {
                    // No corner cutting past a forbidden cell.
                    let a = ur as usize * w + vc as usize;
                    let b = vr as usize * w + uc as usize;
                    if weight(a, costs[a]).is_none() || weight(b, costs[b]).is_none() {
                        continue;
                    }
                }
                let ng = g + len * wv;
                if ng < self.g[v] {
                    self.g[v] = ng;
                    self.parent[v] = u as u32;
                    self.heap.push(Open {
                        f: ng + heur(v),
                        g: ng,
                        cell: v as u32,
                    });
                }
            }
        }
        let Some(end) = found else {
            return Err(EgmError::invalid(
                "goal",
                format!("({:.3}, {:.3})", goal.x, goal.y),
                format!("is unreachable from start ({:.3}, {:.3})", start.x, start.y),
            ));
        };
        let mut cells = Vec::new();
        let mut c = end;
        while c != s {
            cells.push(c);
            c = self.parent[c] as usize;
        }
        cells.push(s);
        cells.reverse();
        let mut poses: Vec<Pose2> = cells
            .iter()
            .map(|&i| {
                let (x, y) = cm.cell_to_world(i % w, i / w);
                Pose2::new(x, y, 0.0)
            })
            .collect();
        if let Some(first) = poses.first_mut() {
            *first = Pose2::new(start.x, start.y, start.theta);
        }
        // The goal, or in its stead the substitute cell facing the goal.
        let last = if end == t {
            *goal
        } else {
            let (x, y) = cm.cell_to_world(end % w, end / w);
            Pose2::new(x, y, (goal.y - y).atan2(goal.x - x))
        };
        if poses.len() == 1 {
            poses.push(last);
        } else if let Some(p) = poses.last_mut() {
            *p = last;
        }
        // Headings along the path; the goal keeps its own.
        let k = poses.len();
        for i in 0..k - 1 {
            let (a, b) = (poses[i], poses[i + 1]);
            if (b.x - a.x).abs() + (b.y - a.y).abs() > 0.0 {
                poses[i].theta = (b.y - a.y).atan2(b.x - a.x);
            }
        }
        Ok(Plan {
            poses,
            cost: self.g[end],
            expanded,
        })
    }
}

/// Index of the first pose of `path[from..]` whose cell is lethal, inscribed, or off the
/// map — the point where the robot would touch an obstacle. Inscribed poses at the start
/// of `path[from..]` (the robot escaping the margin it stands in) do not count.
pub fn first_blocked(cm: &Costmap, path: &[Pose2], from: usize) -> Option<usize> {
    let mut escaping = true;
    path.iter()
        .enumerate()
        .skip(from)
        .find_map(|(i, p)| match cm.cost_at(p.x, p.y) {
            Some(c) if c < INSCRIBED_INFLATED_OBSTACLE || c == NO_INFORMATION => {
                escaping = false;
                None
            }
            Some(INSCRIBED_INFLATED_OBSTACLE) if escaping => None,
            _ => Some(i),
        })
}

/// True when the path crosses an obstacle (or its inscribed ring) of the current costmap:
/// time to replan.
pub fn path_blocked(cm: &Costmap, path: &[Pose2]) -> bool {
    first_blocked(cm, path, 0).is_some()
}

/// Plan with a fresh planner (convenience for one-off calls).
pub fn plan(
    cm: &Costmap,
    start: &Pose2,
    goal: &Pose2,
    algorithm: PlannerAlgorithm,
) -> Result<Plan> {
    GlobalPlanner::new(GlobalPlannerConfig {
        algorithm,
        ..Default::default()
    })?
    .plan(cm, start, goal)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::OccupancyMap;
    use crate::planning::costmap::CostmapConfig;

    fn wall_map() -> Costmap {
        // 4 × 3 m; a wall at x = 2 from y = 0 to 2.2 leaves a gap at the top.
        let mut m = OccupancyMap::new(80, 60, 0.05, Pose2::IDENTITY).expect("map");
        m.data.iter_mut().for_each(|v| *v = 0.0);
        for r in 0..44 {
            m.data[r * 80 + 40] = 1.0;
        }
        Costmap::from_map(&m, CostmapConfig::default()).expect("cm")
    }

    #[test]
    fn goes_around_the_wall() {
        let cm = wall_map();
        let p = plan(
            &cm,
            &Pose2::new(1.0, 0.5, 0.0),
            &Pose2::new(3.0, 0.5, 1.0),
            PlannerAlgorithm::Astar,
        )
        .expect("plan");
        assert!(
            p.poses.iter().any(|q| q.y > 2.2),
            "detours over the wall's end"
        );
        assert_eq!(p.poses.last().map(|q| q.theta), Some(1.0));
        assert!(!path_blocked(&cm, &p.poses));
    }

    #[test]
    fn clear_errors() {
        let cm = wall_map();
        let e = plan(
            &cm,
            &Pose2::new(1.0, 0.5, 0.0),
            &Pose2::new(9.0, 0.5, 0.0),
            PlannerAlgorithm::Astar,
        )
        .expect_err("outside");
        assert!(
            e.to_string().contains("goal") && e.to_string().contains("outside"),
            "{e}"
        );
        let e = plan(
            &cm,
            &Pose2::new(2.02, 0.5, 0.0),
            &Pose2::new(3.0, 0.5, 0.0),
            PlannerAlgorithm::Dijkstra,
        )
        .expect_err("lethal");
        assert!(
            e.to_string().contains("start") && e.to_string().contains("lethal"),
            "{e}"
        );
        assert!("bfs".parse::<PlannerAlgorithm>().is_err());
    }

    /// Regression (complex scenario, the east room's 0.85 m passage): the robot's estimate
    /// a few cm inside the inscribed margin of the wall made every plan fail ("start is in
    /// inscribed space") and the robot gave up every later goal from there.
    #[test]
    fn a_start_in_inscribed_space_escapes_it() {
        let cm = wall_map();
        // 0.28 m right of the wall at x = 2.0 (inscribed radius 0.3), not on a lethal cell.
        let start = Pose2::new(2.305, 0.5, 0.0);
        let goal = Pose2::new(3.5, 0.5, 0.0);
        let (sc, sr) = cm.world_to_cell(start.x, start.y).expect("cell");
        assert_eq!(cm.cost(sc, sr), INSCRIBED_INFLATED_OBSTACLE);
        let p = plan(&cm, &start, &goal, PlannerAlgorithm::Astar).expect("escapes");
        assert_eq!((p.poses[0].x, p.poses[0].y), (start.x, start.y));
        // It leaves the margin at once (away from the wall) and never enters it again.
        let first_free = p
            .poses
            .iter()
            .position(|q| {
                cm.cost_at(q.x, q.y)
                    .is_some_and(|c| c < INSCRIBED_INFLATED_OBSTACLE)
            })
            .expect("reaches free space");
        assert!(first_free <= 2, "escaped after {first_free} cells");
        assert!(p.poses[first_free..].iter().all(|q| cm
            .cost_at(q.x, q.y)
            .is_some_and(|c| c < INSCRIBED_INFLATED_OBSTACLE)));
        assert!(!path_blocked(&cm, &p.poses), "the escape is not a blockage");
        // Without the escape, the old error.
        let mut strict = GlobalPlanner::new(GlobalPlannerConfig {
            start_escape: 0.0,
            ..Default::default()
        })
        .expect("planner");
        let e = strict
            .plan(&cm, &start, &goal)
            .expect_err("inscribed start");
        assert!(e.to_string().contains("inscribed"), "{e}");
        // A path that enters inscribed space later is still blocked.
        let mut through = p.poses.clone();
        through.push(Pose2::new(2.2, 0.5, 0.0));
        assert!(path_blocked(&cm, &through));
    }

    /// Regression (complex scenario, P3): a walker standing on the waypoint made the goal
    /// cell inscribed, every plan failed and the robot gave the goal up 3 m before it.
    #[test]
    fn goal_occupied_by_a_person_plans_to_its_edge() {
        let mut m = OccupancyMap::new(80, 60, 0.05, Pose2::IDENTITY).expect("map");
        m.data.iter_mut().for_each(|v| *v = 0.0);
        // A "person" (0.2 m blob) on the goal (3.0, 1.5).
        for r in 28..32 {
            for c in 58..62 {
                m.data[r * 80 + c] = 1.0;
            }
        }
        let cm = Costmap::from_map(&m, CostmapConfig::default()).expect("cm");
        let (start, goal) = (Pose2::new(0.5, 1.5, 0.0), Pose2::new(3.0, 1.5, 0.0));
        let e = plan(&cm, &start, &goal, PlannerAlgorithm::Astar).expect_err("occupied");
        assert!(e.to_string().contains("inscribed"), "{e}");
        for algorithm in [PlannerAlgorithm::Astar, PlannerAlgorithm::Dijkstra] {
            let mut gp = GlobalPlanner::new(GlobalPlannerConfig {
                algorithm,
                goal_tolerance: 0.8,
                ..Default::default()
            })
            .expect("planner");
            let p = gp.plan(&cm, &start, &goal).expect("plan to the edge");
            let end = *p.poses.last().expect("poses");
            let d = (end.x - goal.x).hypot(end.y - goal.y);
            // The blob is 0.1 m in radius, inscribed 0.3 m more: the edge is ~0.4 m out.
            assert!(
                d > 0.3 && d < 0.6,
                "{algorithm:?}: ends {d} m from the goal"
            );
            assert!(end.x < goal.x, "on the start's side: {end:?}");
            let toward = (goal.y - end.y).atan2(goal.x - end.x);
            assert!(
                (end.theta - toward).abs() < 1e-9,
                "faces the goal: {}",
                end.theta
            );
            assert!(!path_blocked(&cm, &p.poses));
        }
        // A free goal is still planned to exactly, tolerance or not.
        let mut gp = GlobalPlanner::new(GlobalPlannerConfig {
            goal_tolerance: 0.8,
            ..Default::default()
        })
        .expect("planner");
        let free = Pose2::new(3.0, 0.4, 0.5);
        assert_eq!(
            gp.plan(&cm, &start, &free).expect("plan").poses.last(),
            Some(&free)
        );
        assert!(GlobalPlanner::new(GlobalPlannerConfig {
            goal_tolerance: -1.0,
            ..Default::default()
        })
        .is_err());
    }
}
