//! Branch-and-bound correlative scan matching (Hess, Kohler, Rapp, Andor: "Real-Time Loop
//! Closure in 2D LIDAR SLAM", ICRA 2016). A finished submap (or any probability grid) is turned into a stack of
//! max grids: level h holds, at each cell, the largest probability of the 2^h × 2^h cells
//! starting there, so a candidate offset at level h bounds the score of every finer offset
//! it covers. The search scores coarse candidates for every rotation, then descends
//! best-first, pruning any branch whose bound cannot beat the best leaf found so far.

use crate::geometry::Pose2;
use crate::grid::ProbabilityGrid;

/// One level of max grid, probabilities scaled to 0..=255.
struct MaxGrid {
    /// Cell coordinates of index (0, 0).
    x0: i32,
    y0: i32,
    width: i32,
    height: i32,
    data: Vec<u8>,
}

impl MaxGrid {
    #[inline]
    fn get(&self, cx: i32, cy: i32) -> u32 {
        let (i, j) = (cx - self.x0, cy - self.y0);
        if i < 0 || j < 0 || i >= self.width || j >= self.height {
            return 0;
        }
        self.data[(j * self.width + i) as usize] as u32
    }
}

/// The next level of a max grid: `src` (`w` × `h`) holds at index i the largest value of
/// the `half` cells ending there; the result (`w + half` × `h + half`) holds the largest of
/// the `2·half` cells ending at each index, in both directions. A window of 2·half is two
/// windows of half side by side, so each cell takes the larger of two values per axis.
fn double_window(src: &[u8], w: usize, h: usize, half: usize) -> Vec<u8> {
    let nw = w + half;
    // Rows: out[i] = max(src[i], src[i − half]), cells outside the row counting as 0.
    let mut rows = vec![0u8; nw * h];
    for (out, row) in rows.chunks_exact_mut(nw).zip(src.chunks_exact(w)) {
        out[..w].copy_from_slice(row);
        for (o, &v) in out[half..].iter_mut().zip(row) {
            *o = (*o).max(v);
        }
    }
    // Columns: row j takes the larger of rows j and j − half.
    let mut data = vec![0u8; nw * (h + half)];
    data[..nw * h].copy_from_slice(&rows);
    for (out, row) in data[nw * half..]
        .chunks_exact_mut(nw)
        .zip(rows.chunks_exact(nw))
    {
        for (o, &v) in out.iter_mut().zip(row) {
            *o = (*o).max(v);
        }
    }
    data
}

/// The precomputed max grids of one submap.
pub struct MaxGridStack {
    levels: Vec<MaxGrid>,
    resolution: f64,
}

impl MaxGridStack {
    pub fn new(grid: &ProbabilityGrid, depth: usize) -> Self {
        let (x0, y0, w, h) = grid.extent();
        let base: Vec<u8> = (0..h)
            .flat_map(|j| (0..w).map(move |i| (i, j)))
            .map(|(i, j)| {
                let v = grid.raw(x0 + i, y0 + j);
                (v * 255.0).round().clamp(0.0, 255.0) as u8
            })
            .collect();
        let mut levels = Vec::with_capacity(depth);
        levels.push(MaxGrid {
            x0,
            y0,
            width: w,
            height: h,
            data: base,
        });
        // Level k from level k − 1 by doubling its window; index (0, 0) is the window
        // that ends at the grid's first cell, so the origin moves out by the window less one.
        for level in 1..depth {
            let half = 1usize << (level - 1);
            let prev = &levels[level - 1];
            let data = double_window(&prev.data, prev.width as usize, prev.height as usize, half);
            let win = (2 * half) as i32;
            levels.push(MaxGrid {
                x0: x0 - (win - 1),
                y0: y0 - (win - 1),
                width: prev.width + half as i32,
                height: prev.height + half as i32,
                data,
            });
        }
        MaxGridStack {
            levels,
            resolution: grid.resolution(),
        }
    }

    pub fn depth(&self) -> usize {
        self.levels.len()
    }

    /// Bytes held by the grids.
    pub fn bytes(&self) -> usize {
        self.levels.iter().map(|l| l.data.len()).sum()
    }
}

#[derive(Debug, Clone, Copy)]
pub struct SearchWindow {
    /// Half-width of the translation window (m).
    pub linear: f64,
    /// Half-width of the rotation window (rad).
    pub angular: f64,
}

#[derive(Debug, Clone, Copy)]
pub struct SearchResult {
    /// The scan's pose in the submap frame.
    pub pose: Pose2,
    /// Mean cell probability at the points (0..1).
    pub score: f64,
    /// Candidates scored (all levels).
    pub evaluated: usize,
}

#[derive(Clone, Copy)]
struct Candidate {
    angle: usize,
    dx: i32,
    dy: i32,
    score: u32,
}

/// The rotation step of [`search`]: the angle that moves the farthest of `points` (in the
/// scan's frame) by about one cell.
pub fn angular_step(points: &[(f64, f64)], resolution: f64) -> f64 {
    let max_r = points
        .iter()
        .map(|p| p.0.hypot(p.1))
        .fold(resolution, f64::max);
    (1.0 - resolution * resolution / (2.0 * max_r * max_r))
        .clamp(-1.0, 1.0)
        .acos()
}

/// Finds the pose within `window` around `guess` (the scan's pose in the submap frame)
/// that maximises the mean probability at `points` (base_link), if it reaches
/// `min_score`. The answer is the same as an exhaustive search at the finest level.
pub fn search(
    stack: &MaxGridStack,
    points: &[(f64, f64)],
    guess: Pose2,
    window: SearchWindow,
    min_score: f64,
) -> Option<SearchResult> {
    if points.is_empty() || stack.levels.is_empty() {
        return None;
    }
    let res = stack.resolution;
    let step = angular_step(points, res);
    let n_ang = (window.angular / step).ceil() as i64;
    let lin = (window.linear / res).ceil() as i32;
    // Each rotation's points as cells (offset 0 = the guess's translation).
    let scans: Vec<Vec<(i32, i32)>> = (-n_ang..=n_ang)
        .map(|k| {
            let th = guess.theta + k as f64 * step;
            let (s, c) = th.sin_cos();
            points
                .iter()
                .map(|&(qx, qy)| {
                    let x = guess.x + c * qx - s * qy;
                    let y = guess.y + s * qx + c * qy;
                    ((x / res).floor() as i32, (y / res).floor() as i32)
                })
                .collect()
        })
        .collect();
    let n = points.len() as u32;
    let threshold = (min_score * 255.0 * n as f64).ceil() as u32;
    let top = stack.depth() - 1;
    let score_of = |level: usize, a: usize, dx: i32, dy: i32| -> u32 {
        let g = &stack.levels[level];
        scans[a].iter().map(|&(x, y)| g.get(x + dx, y + dy)).sum()
    };
    let stride = 1i32 << top;
    let mut cands = Vec::new();
    for a in 0..scans.len() {
        let mut dx = -lin;
        while dx <= lin {
            let mut dy = -lin;
            while dy <= lin {
                cands.push(Candidate {
                    angle: a,
                    dx,
                    dy,
                    score: score_of(top, a, dx, dy),
                });
                dy += stride;
            }
            dx += stride;
        }
    }
    let mut evaluated = cands.len();
    cands.sort_unstable_by_key(|c| std::cmp::Reverse(c.score));
    let mut best: Option<Candidate> = None;
    let mut bound = threshold.saturating_sub(1);
    descend(
        &cands,
        top,
        lin,
        &score_of,
        &mut bound,
        &mut best,
        &mut evaluated,
    );
    let b = best?;
    let th = guess.theta + (b.angle as i64 - n_ang) as f64 * step;
    Some(SearchResult {
        pose: Pose2::new(
            guess.x + b.dx as f64 * res,
            guess.y + b.dy as f64 * res,
            crate::geometry::normalize_angle(th),
        ),
        score: b.score as f64 / (255.0 * n as f64),
        evaluated,
    })
}

fn descend(
    cands: &[Candidate],
    level: usize,
    lin: i32,
    score_of: &dyn Fn(usize, usize, i32, i32) -> u32,
    bound: &mut u32,
    best: &mut Option<Candidate>,
    evaluated: &mut usize,
) {
    for c in cands {
        if c.score <= *bound {
            // Sorted: nothing after this can beat the bound either.
            return;
        }
        if level == 0 {
            *bound = c.score;
            *best = Some(*c);
            return;
        }
        let half = 1i32 << (level - 1);
        let mut kids = Vec::with_capacity(4);
        for (ox, oy) in [(0, 0), (half, 0), (0, half), (half, half)] {
            let (dx, dy) = (c.dx + ox, c.dy + oy);
            if dx > lin || dy > lin {
                continue;
            }
            kids.push(Candidate {
                angle: c.angle,
                dx,
                dy,
                score: score_of(level - 1, c.angle, dx, dy),
            });
        }
        *evaluated += kids.len();
        kids.sort_unstable_by_key(|c| std::cmp::Reverse(c.score));
        descend(&kids, level - 1, lin, score_of, bound, best, evaluated);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::CellModel;

    fn room() -> Vec<(f64, f64)> {
        let mut pts = Vec::new();
        for k in 0..100 {
            let t = -2.5 + 0.05 * k as f64;
            pts.push((3.0, t));
            pts.push((t, 2.2));
            if k % 2 == 0 {
                pts.push((-1.8, 0.4 * t));
                pts.push((0.5 * t + 0.5, -1.4));
            }
        }
        pts
    }

    fn grid_of(pts: &[(f64, f64)]) -> ProbabilityGrid {
        let mut g = ProbabilityGrid::new(0.05, CellModel::default());
        let hit = vec![true; pts.len()];
        for _ in 0..20 {
            g.insert((0.0, 0.0), pts, &hit, 0.0);
        }
        g
    }

    #[test]
    fn finds_a_far_offset_and_equals_exhaustive_search() {
        let pts = room();
        let g = grid_of(&pts);
        let stack = MaxGridStack::new(&g, 6);
        // The scan seen from a pose 0.8 m and 0.2 rad away from the truth.
        let truth = Pose2::new(0.3, -0.2, 0.1);
        let scan: Vec<(f64, f64)> = pts
            .iter()
            .map(|&(x, y)| {
                let l = Pose2::new(x, y, 0.0).relative_to(&truth);
                (l.x, l.y)
            })
            .collect();
        let guess = Pose2::new(truth.x + 0.6, truth.y - 0.5, truth.theta - 0.2);
        let w = SearchWindow {
            linear: 1.0,
            angular: 0.3,
        };
        let r = search(&stack, &scan, guess, w, 0.5).expect("match");
        assert!(
            (r.pose.x - truth.x).abs() < 0.06
                && (r.pose.y - truth.y).abs() < 0.06
                && (r.pose.theta - truth.theta).abs() < 0.03,
            "{r:?}"
        );
        // Exhaustive check at the finest level over the same candidates.
        let one = MaxGridStack::new(&g, 1);
        let e = search(&one, &scan, guess, w, 0.5).expect("exhaustive");
        assert!((e.score - r.score).abs() < 1e-12, "{e:?} vs {r:?}");
        assert!(
            r.evaluated < e.evaluated / 5,
            "{} vs {}",
            r.evaluated,
            e.evaluated
        );
        // A bar nobody reaches gives no match.
        assert!(search(&stack, &scan, guess, w, 0.999).is_none());
    }

    #[test]
    fn each_level_holds_the_largest_value_of_its_window() {
        // A grid of scattered values; every level against the brute-force window maximum.
        let pts: Vec<(f64, f64)> = (0..40)
            .map(|k| {
                let t = k as f64 * 0.7;
                (1.3 * t.sin() + 0.01 * k as f64, 0.9 * (1.7 * t).cos())
            })
            .collect();
        let g = grid_of(&pts);
        let stack = MaxGridStack::new(&g, 5);
        let (x0, y0, w, h) = g.extent();
        let cell = |x: i32, y: i32| -> u32 {
            let inside = x >= x0 && y >= y0 && x < x0 + w && y < y0 + h;
            if inside {
                (g.raw(x, y) * 255.0).round() as u32
            } else {
                0
            }
        };
        for (level, grid) in stack.levels.iter().enumerate() {
            let win = 1i32 << level;
            for cy in y0 - win - 1..y0 + h + 1 {
                for cx in x0 - win - 1..x0 + w + 1 {
                    let want = (cx..cx + win)
                        .flat_map(|x| (cy..cy + win).map(move |y| (x, y)))
                        .map(|(x, y)| cell(x, y))
                        .max()
                        .expect("a window holds at least one cell");
                    assert_eq!(grid.get(cx, cy), want, "level {level} at ({cx}, {cy})");
                }
            }
        }
    }
}
