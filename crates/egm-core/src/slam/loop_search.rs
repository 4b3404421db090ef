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
use crate::matching::{
    angular_step, search, voxel_filter, MaxGridStack, PreparedScan, SearchWindow,
};
use std::sync::Arc;

/// "Near the particle": within this many cells and rotation steps of its pose.
const NEAR_CELLS: f64 = 2.0;

/// How far (m) from the place found the fit is compared, in eight directions (each
/// within [`NEAR_CELLS`] of the point there).
const FLAT_SHIFT: f64 = 0.3;

/// What an update leaves for later searches: its scan's rays in `base_link` (the pose is
/// each particle's own, in its trajectory).
pub struct KeyframeScan {
    origin: (f64, f64),
    rays: Vec<(f64, f64)>,
    hit: Vec<bool>,
    /// `SlamConfig::clear_from`: where its rays begin to clear.
    clear_from: f64,
    /// Each ray's bearing and length from the origin, by bearing.
    fan: Vec<(f64, f64)>,
}

/// A ray is "toward" a place when its bearing is within this angle of the place's (rad).
const FAN_GAP: f64 = 0.05;

impl KeyframeScan {
    pub fn new(scan: &PreparedScan, clear_from: f64) -> Arc<Self> {
        let (ox, oy) = scan.origin;
        let mut fan: Vec<(f64, f64)> = scan
            .rays
            .iter()
            .map(|&(x, y)| ((y - oy).atan2(x - ox), (x - ox).hypot(y - oy)))
            .collect();
        fan.sort_by(|a, b| a.0.total_cmp(&b.0));
        Arc::new(KeyframeScan {
            origin: scan.origin,
            rays: scan.rays.clone(),
            hit: scan.ray_hit.clone(),
            clear_from,
            fan,
        })
    }

    /// The fraction of `points` (in this keyframe's `base_link`) that lay in what it saw,
    /// or within `slack` beyond: for each, the ray toward it ends no more than `slack`
    /// short of it.
    fn overlap(&self, points: &[(f64, f64)], slack: f64) -> f64 {
        let seen = points
            .iter()
            .filter(|&&(x, y)| {
                let (dx, dy) = (x - self.origin.0, y - self.origin.1);
                let (bearing, d) = (dy.atan2(dx), dx.hypot(dy));
                let i = self.fan.partition_point(|r| r.0 < bearing);
                [i.checked_sub(1), Some(i)]
                    .into_iter()
                    .flatten()
                    .filter_map(|j| self.fan.get(j))
                    .filter(|r| (r.0 - bearing).abs() <= FAN_GAP)
                    .any(|r| r.1 + slack >= d)
            })
            .count();
        seen as f64 / points.len().max(1) as f64
    }
}

/// A place the scan fits the old keyframes, far better than near the particle's pose
/// (taken only when [`Found::consistent`]).
#[derive(Debug, Clone, Copy)]
pub struct Found {
    pub pose: Pose2,
    /// Mean cell probability of the scan on the old keyframes' grid at `pose`, and the
    /// best of it near the particle's pose.
    pub score: f64,
    pub here: f64,
    /// The part of the shift (m) left out, along a direction the fit runs on in (see
    /// [`FLAT_SHIFT`]); 0 where the place is distinct.
    pub along: f64,
    /// The share of the scan's points that fall where the old keyframes saw free space
    /// (their cell and its eight neighbours), at the particle's pose and at `pose`.
    pub free_here: f64,
    pub free_there: f64,
}

impl Found {
    /// The place does not put more of the scan in the old keyframes' free space than the
    /// particle's pose does (`max_free_excess` allowed): else the scan was not taken there.
    pub fn consistent(&self, cfg: &LoopSearchConfig) -> bool {
        self.free_there <= self.free_here + cfg.max_free_excess
    }
}

/// The share of `points` at `pose` whose cell and its eight neighbours `grid` saw as free.
fn in_free_space(grid: &ProbabilityGrid, points: &[(f64, f64)], pose: &Pose2) -> f64 {
    let free = |cx: i32, cy: i32| {
        let v = grid.raw(cx, cy);
        v > 0.0 && v < 0.5
    };
    let n = points
        .iter()
        .filter(|&&(x, y)| {
            let (wx, wy) = pose.transform_point(x, y);
            let (cx, cy) = grid.cell_of(wx, wy);
            (-1..=1).all(|dy| (-1..=1).all(|dx| free(cx + dx, cy + dy)))
        })
        .count();
    n as f64 / points.len().max(1) as f64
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
    // How much wider than `linear_window` (and `radius`) the search reaches for a keyframe:
    // the drift since it grows with the path between.
    let growth = |k: usize| {
        (cfg.window_growth * since[k]).min((cfg.max_linear_window - cfg.linear_window).max(0.0))
    };
    // Old keyframes near the particle that saw what its scan sees (most of its points,
    // give or take the search window): one beyond a wall is near, but saw another room,
    // and a scan fits a look-alike room there as well as it fits its own.
    let mut old: Vec<(f64, usize)> = (0..n)
        .filter(|&k| since[k] >= cfg.min_travel)
        .map(|k| (dist(&path[k], &pose), k))
        .filter(|&(d, k)| d <= cfg.radius + growth(k))
        .collect();
    old.sort_by(|a, b| a.0.total_cmp(&b.0));
    let old: Vec<(f64, usize)> = old
        .into_iter()
        .filter(|&(_, k)| {
            let to_kf = path[k].inverse().compose(&pose);
            let pts: Vec<(f64, f64)> = points
                .iter()
                .map(|&(x, y)| to_kf.transform_point(x, y))
                .collect();
            keyframes[k].overlap(&pts, cfg.linear_window + growth(k)) >= cfg.min_overlap
        })
        .take(cfg.max_keyframes)
        .collect();
    if old.is_empty() {
        return None;
    }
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
        grid.insert(at.transform_point(ox, oy), &ends, &hit, kf.clear_from);
    }
    let window = SearchWindow {
        linear: cfg.linear_window + old.iter().map(|&(_, k)| growth(k)).fold(0.0, f64::max),
        angular: cfg.angular_window,
    };
    // The best near the particle's pose, at the search's own resolution (a cell-aligned
    // score is a step function: the pose itself, half a cell off a wall, scores low).
    let near_window = SearchWindow {
        linear: NEAR_CELLS * resolution,
        angular: NEAR_CELLS * angular_step(&points, resolution),
    };
    let here = search(
        &MaxGridStack::new(&grid, stack_depth(near_window.linear, resolution)),
        &points,
        pose,
        near_window,
        0.0,
    )
    .map_or(0.0, |r| r.score);
    // A place must fit at least 1 / max_near_ratio times as well as here: asked for that,
    // branch and bound prunes most of the window where the particle is already right.
    let bound = cfg.min_score.max(here / cfg.max_near_ratio);
    // No cell holds more than the model's maximum: where the particle already fits that
    // well, no place can, and the deep stack (most of the search's time) is not built.
    if bound > f64::from(grid.model().max_probability) {
        return None;
    }
    let stack = MaxGridStack::new(&grid, stack_depth(window.linear, resolution));
    let found = search(&stack, &points, pose, window, bound)?;
    // Where the fit runs on along one direction (a corridor; a wall alone) the place
    // along it is a guess: only the part of the shift across it is taken. Where it runs
    // on in two, nothing tells the place.
    let fit_along = |u: (f64, f64)| -> f64 {
        [1.0, -1.0]
            .iter()
            .map(|sign| {
                let p = &found.pose;
                let d = sign * FLAT_SHIFT;
                let at = Pose2::new(p.x + d * u.0, p.y + d * u.1, p.theta);
                search(&stack, &points, at, near_window, 0.0).map_or(0.0, |r| r.score)
            })
            .fold(0.0, f64::max)
    };
    let axes: Vec<((f64, f64), f64)> = (0..4)
        .map(|i| {
            let (s, c) = (i as f64 * std::f64::consts::FRAC_PI_4).sin_cos();
            ((c, s), fit_along((c, s)))
        })
        .collect();
    let flat = |k: usize| axes[k].1 >= cfg.flat_ratio * found.score;
    let flattest = (0..4).max_by(|&a, &b| axes[a].1.total_cmp(&axes[b].1))?;
    if flat(flattest) && flat((flattest + 2) % 4) {
        return None;
    }
    if !flat(flattest) {
        return Some(Found {
            pose: found.pose,
            score: found.score,
            here,
            along: 0.0,
            free_here: in_free_space(&grid, &points, &pose),
            free_there: in_free_space(&grid, &points, &found.pose),
        });
    }
    let u = axes[flattest].0;
    let mut at = found.pose;
    let along = (at.x - pose.x) * u.0 + (at.y - pose.y) * u.1;
    at.x -= along * u.0;
    at.y -= along * u.1;
    // The fit must hold where the filter is moved to, not only 0.3 m along.
    let there = search(&stack, &points, at, near_window, cfg.min_score)?;
    Some(Found {
        pose: there.pose,
        score: there.score,
        here,
        along: along.abs(),
        free_here: in_free_space(&grid, &points, &pose),
        free_there: in_free_space(&grid, &points, &there.pose),
    })
}

/// A loop found but not yet confirmed: where the search put the robot, the odometry of
/// that update, and how many consecutive updates have agreed on it.
#[derive(Debug, Clone, Copy)]
pub struct Pending {
    pub found: Pose2,
    pub odom: Pose2,
    pub count: usize,
}

impl Pending {
    /// This update's finding, counted on from the previous update's: it agrees when it
    /// lies where the previous finding, moved by the odometry since, puts the robot
    /// (odometry over one update is good to centimetres; the particles' own climbs are
    /// not a fair judge, the wrong copy of the place may already pull them).
    pub fn next(
        before: Option<Pending>,
        found: Pose2,
        odom: Pose2,
        cfg: &LoopSearchConfig,
    ) -> Self {
        let agrees = |b: &Pending| {
            let d = b
                .found
                .compose(&odom.relative_to(&b.odom))
                .relative_to(&found);
            d.translation_norm() <= cfg.agree_xy && d.theta.abs() <= cfg.agree_theta
        };
        let count = before.filter(agrees).map_or(1, |b| b.count + 1);
        Pending { found, odom, count }
    }
}

/// Levels of a [`MaxGridStack`] whose coarsest covers a window of ± `linear` m.
fn stack_depth(linear: f64, resolution: f64) -> usize {
    ((2.0 * linear / resolution).log2().ceil() as usize).clamp(1, 12)
}

fn dist(a: &Pose2, b: &Pose2) -> f64 {
    (a.x - b.x).hypot(a.y - b.y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scan::LaserScan;
    use crate::synthetic::{cast, world, Segment};

    /// A 360-beam scan of `walls` from `at` (base_link = laser).
    fn scan(walls: &[Segment], at: &Pose2) -> PreparedScan {
        let n = 360;
        let inc = std::f64::consts::TAU / n as f64;
        let ranges = (0..n)
            .map(|i| cast(walls, at, -std::f64::consts::PI + i as f64 * inc, 30.0) as f32)
            .collect();
        let s = LaserScan {
            stamp: 0.0,
            angle_min: -std::f32::consts::PI,
            angle_increment: inc as f32,
            range_min: 0.1,
            range_max: 30.0,
            ranges,
        };
        PreparedScan::new(&s, &Pose2::IDENTITY, 30.0, 0.05, 0, 0.0)
    }

    /// Keyframes at `old` (believed where they were), then a detour far away (about 320 m
    /// of travel), then the search for the scan taken at `truth` from where the particle
    /// believes it is.
    fn find(walls: &[Segment], old: &[Pose2], truth: Pose2, belief: Pose2) -> Option<Found> {
        find_with(&LoopSearchConfig::default(), walls, old, truth, belief)
    }

    fn find_with(
        cfg: &LoopSearchConfig,
        walls: &[Segment],
        old: &[Pose2],
        truth: Pose2,
        belief: Pose2,
    ) -> Option<Found> {
        let mut path: Vec<Pose2> = old.to_vec();
        path.extend((1..=3).map(|k| Pose2::new(0.0, 20.0 * k as f64 + 100.0, 0.0)));
        let keyframes: Vec<_> = path
            .iter()
            .map(|p| KeyframeScan::new(&scan(walls, p), 0.0))
            .collect();
        search_loop(cfg, 0.05, &path, &keyframes, belief, &scan(walls, &truth))
    }

    /// Old keyframes in the synthetic room, and where the robot is back.
    fn room_visit() -> (Vec<Pose2>, Pose2) {
        let old = [(4.0, 0.5), (5.0, 0.5), (6.0, 0.6), (6.5, 1.5)]
            .iter()
            .map(|&(x, y)| Pose2::new(x, y, 0.1))
            .collect();
        (old, Pose2::new(5.2, 1.0, 0.05))
    }

    #[test]
    fn in_a_room_the_loop_search_finds_the_place_in_full() {
        let (old, truth) = room_visit();
        let belief = truth.compose(&Pose2::new(0.6, -0.4, 0.06));
        let f = find(&world(), &old, truth, belief).expect("found");
        let e = f.pose.relative_to(&truth);
        assert!(
            e.translation_norm() < 0.08 && e.theta.abs() < 0.02 && f.along == 0.0,
            "{f:?}"
        );
    }

    #[test]
    fn a_place_that_puts_the_scan_in_the_old_keyframes_free_space_is_not_where_it_was_taken() {
        // The room's old keyframes saw its middle free: the scan at its true pose falls on
        // their walls, the same scan 1.2 m off (a place the search might find in a
        // look-alike part) falls in that free space.
        let (old, truth) = room_visit();
        let mut grid = ProbabilityGrid::new(0.05, CellModel::default());
        for p in &old {
            let s = scan(&world(), p);
            let ends: Vec<_> = s
                .rays
                .iter()
                .map(|&(x, y)| p.transform_point(x, y))
                .collect();
            grid.insert((p.x, p.y), &ends, &s.ray_hit, 0.0);
        }
        let points = voxel_filter(&scan(&world(), &truth).hits, 0.1);
        let at_truth = in_free_space(&grid, &points, &truth);
        let off = in_free_space(&grid, &points, &truth.compose(&Pose2::new(-1.2, 0.4, 0.0)));
        assert!(
            at_truth < 0.02 && off > 0.2,
            "free share at the truth {at_truth}, off {off}"
        );
        // The room's real loop (the test above) is consistent by the same measure.
        let belief = truth.compose(&Pose2::new(0.6, -0.4, 0.06));
        let f = find(&world(), &old, truth, belief).expect("found");
        assert!(f.consistent(&LoopSearchConfig::default()), "{f:?}");
        let strict = Found {
            free_there: f.free_here + 0.06,
            ..f
        };
        assert!(!strict.consistent(&LoopSearchConfig::default()));
    }

    #[test]
    fn the_window_grows_with_the_path_since_the_old_keyframes() {
        // Back after a ~320 m detour, 2.5 m off along x: beyond the 2 m window, within the
        // 3.6 m the detour grows it to. (Whole cells off, so that the search's candidates
        // hold the truth: this is about the window's reach, not the cell alignment.)
        let (old, truth) = room_visit();
        let belief = Pose2::new(truth.x + 2.5, truth.y - 0.3, truth.theta);
        let fixed = LoopSearchConfig {
            window_growth: 0.0,
            ..Default::default()
        };
        let near_truth = |f: &Found| {
            let e = f.pose.relative_to(&truth);
            e.translation_norm() < 0.08 && e.theta.abs() < 0.02 && f.along == 0.0
        };
        assert!(
            !find_with(&fixed, &world(), &old, truth, belief).is_some_and(|f| near_truth(&f)),
            "a fixed 2 m window should not reach 2.5 m"
        );
        let f = find(&world(), &old, truth, belief).expect("found");
        assert!(near_truth(&f), "{f:?}");
    }

    #[test]
    fn a_particle_already_in_place_finds_no_loop() {
        // The same room, believed exactly: the fit here is above what any other place
        // could reach by `max_near_ratio`, so the search ends before the wide window.
        let (old, truth) = room_visit();
        assert!(find(&world(), &old, truth, truth).is_none());
    }

    #[test]
    fn in_a_corridor_the_loop_search_takes_only_the_shift_across_it() {
        // Two long walls, nothing else within the search's 15 m: along x the fit is flat.
        let corridor = [((-40.0, -1.0), (40.0, -1.0)), ((-40.0, 1.0), (40.0, 1.0))];
        let old: Vec<Pose2> = (-2..=2).map(|x| Pose2::new(x as f64, 0.0, 0.0)).collect();
        let truth = Pose2::new(0.5, 0.3, 0.0);
        let belief = Pose2::new(1.3, -0.1, 0.04);
        let f = find(&corridor, &old, truth, belief).expect("found");
        // Across: as the truth; along: where the particle was (give or take the two cells
        // the fit there is searched over).
        assert!((f.pose.y - truth.y).abs() < 0.06, "{f:?}");
        assert!(f.pose.theta.abs() < 0.02, "{f:?}");
        assert!((f.pose.x - belief.x).abs() <= 0.1 + 1e-6, "{f:?}");
    }

    #[test]
    fn a_finding_is_confirmed_only_where_odometry_puts_the_previous_one() {
        let cfg = LoopSearchConfig {
            agree_xy: 0.2,
            agree_theta: 0.05,
            ..Default::default()
        };
        // The robot drove 1 m ahead and turned 0.1 rad between the two updates; the loop
        // puts it 1.5 m beside where the filter thinks (the odometry frame is irrelevant).
        let (odom0, odom1) = (
            Pose2::new(5.0, 5.0, 0.3),
            Pose2::new(5.0, 5.0, 0.3).compose(&Pose2::new(1.0, 0.0, 0.1)),
        );
        let found0 = Pose2::new(0.0, 1.5, 1.0);
        let first = Pending::next(None, found0, odom0, &cfg);
        assert_eq!(first.count, 1);
        let there = found0.compose(&Pose2::new(1.0, 0.0, 0.1));
        assert_eq!(Pending::next(Some(first), there, odom1, &cfg).count, 2);
        // A second place 0.5 m off, or turned 0.1 rad, starts over.
        let off = there.compose(&Pose2::new(0.0, 0.5, 0.0));
        assert_eq!(Pending::next(Some(first), off, odom1, &cfg).count, 1);
        let turned = there.compose(&Pose2::new(0.0, 0.0, 0.1));
        assert_eq!(Pending::next(Some(first), turned, odom1, &cfg).count, 1);
        // Counting goes on from the count before.
        let third = Pending::next(Some(Pending { count: 2, ..first }), there, odom1, &cfg);
        assert_eq!(third.count, 3);
    }
}
