//! A dense probability grid (Cartographer's hit/miss model): cells hold the occupancy
//! probability, updated in odds with a hit or a miss at most once per inserted scan, read
//! cell by cell or bicubically interpolated. The graph back end's submaps are made of it,
//! and the filter's loop search builds one from its old keyframes.

use super::for_each_cell_on_ray;
use serde::{Deserialize, Serialize};

/// How a scan changes a cell: the probability a hit (or a miss) makes of a cell on its
/// first observation, and the odds factor of later ones; probabilities are clamped to
/// [min, max] so that a cell can still change.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct CellModel {
    pub hit_probability: f32,
    pub miss_probability: f32,
    pub min_probability: f32,
    pub max_probability: f32,
}

impl Default for CellModel {
    fn default() -> Self {
        CellModel {
            hit_probability: 0.65,
            miss_probability: 0.45,
            min_probability: 0.12,
            max_probability: 0.97,
        }
    }
}

/// Cell value of a never observed cell.
const UNKNOWN: f32 = 0.0;

#[inline]
fn odds(p: f32) -> f32 {
    p / (1.0 - p)
}

#[inline]
fn prob(o: f32) -> f32 {
    o / (1.0 + o)
}

#[inline]
fn floor_i(v: f64) -> i32 {
    v.floor() as i32
}

/// A growable dense probability grid. Cell (i, j) covers
/// `[(x0 + i)·res, (x0 + i + 1)·res) × [(y0 + j)·res, ...)` of the submap frame.
#[derive(Clone)]
pub struct ProbabilityGrid {
    resolution: f64,
    inv_res: f64,
    /// Cell coordinates of index (0, 0).
    x0: i32,
    y0: i32,
    width: i32,
    height: i32,
    cells: Vec<f32>,
    /// Insertion stamp of each cell's last update (one update per cell per scan).
    marks: Vec<u32>,
    generation: u32,
    model: CellModel,
}

impl ProbabilityGrid {
    pub fn new(resolution: f64, model: CellModel) -> Self {
        ProbabilityGrid {
            resolution,
            inv_res: 1.0 / resolution,
            x0: 0,
            y0: 0,
            width: 0,
            height: 0,
            cells: Vec::new(),
            marks: Vec::new(),
            generation: 0,
            model,
        }
    }

    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// How scans change its cells (no cell exceeds `model().max_probability`).
    pub fn model(&self) -> &CellModel {
        &self.model
    }

    /// Cell coordinates of a point of the submap frame.
    #[inline]
    pub fn cell_of(&self, x: f64, y: f64) -> (i32, i32) {
        (floor_i(x * self.inv_res), floor_i(y * self.inv_res))
    }

    /// (x0, y0, width, height) in cells.
    pub fn extent(&self) -> (i32, i32, i32, i32) {
        (self.x0, self.y0, self.width, self.height)
    }

    /// The stored value of a cell: its probability, or 0 if never observed or outside.
    #[inline]
    pub fn raw(&self, cx: i32, cy: i32) -> f32 {
        let (i, j) = (cx - self.x0, cy - self.y0);
        if i < 0 || j < 0 || i >= self.width || j >= self.height {
            return UNKNOWN;
        }
        self.cells[(j * self.width + i) as usize]
    }

    /// The probability the matcher sees: unknown cells count as the least occupied.
    #[inline]
    pub fn probability(&self, cx: i32, cy: i32) -> f32 {
        let v = self.raw(cx, cy);
        if v == UNKNOWN {
            self.model.min_probability
        } else {
            v
        }
    }

    /// Grows the grid so that cells `[a, b] × [c, d]` are inside (with a margin).
    fn reserve(&mut self, a: i32, c: i32, b: i32, d: i32) {
        if self.width > 0
            && a >= self.x0
            && c >= self.y0
            && b < self.x0 + self.width
            && d < self.y0 + self.height
        {
            return;
        }
        const MARGIN: i32 = 32;
        let (nx0, ny0, nx1, ny1) = if self.width == 0 {
            (a - MARGIN, c - MARGIN, b + MARGIN, d + MARGIN)
        } else {
            (
                if a < self.x0 { a - MARGIN } else { self.x0 },
                if c < self.y0 { c - MARGIN } else { self.y0 },
                (b + MARGIN).max(self.x0 + self.width - 1),
                (d + MARGIN).max(self.y0 + self.height - 1),
            )
        };
        let (w, h) = (nx1 - nx0 + 1, ny1 - ny0 + 1);
        let mut cells = vec![UNKNOWN; (w * h) as usize];
        let mut marks = vec![0u32; (w * h) as usize];
        for j in 0..self.height {
            let src = (j * self.width) as usize;
            let dst = ((j + self.y0 - ny0) * w + (self.x0 - nx0)) as usize;
            let n = self.width as usize;
            cells[dst..dst + n].copy_from_slice(&self.cells[src..src + n]);
            marks[dst..dst + n].copy_from_slice(&self.marks[src..src + n]);
        }
        (self.x0, self.y0, self.width, self.height) = (nx0, ny0, w, h);
        self.cells = cells;
        self.marks = marks;
    }

    #[inline]
    fn apply(&mut self, cx: i32, cy: i32, p_obs: f32) {
        let (i, j) = (cx - self.x0, cy - self.y0);
        let k = (j * self.width + i) as usize;
        if self.marks[k] == self.generation {
            return;
        }
        self.marks[k] = self.generation;
        let v = self.cells[k];
        let p = if v == UNKNOWN {
            p_obs
        } else {
            prob(odds(v) * odds(p_obs))
        };
        self.cells[k] = p.clamp(self.model.min_probability, self.model.max_probability);
    }

    /// Inserts one scan: `origin` and the ray ends in the submap frame; `hit[i]` says
    /// whether ray i ended on an obstacle. Rays miss cells from `clear_from` (m) out (0: from
    /// the sensor; see [`super::clear_start`]). Hits are applied first, so a cell both hit
    /// and passed through in one scan counts as hit.
    pub fn insert(
        &mut self,
        origin: (f64, f64),
        ends: &[(f64, f64)],
        hit: &[bool],
        clear_from: f64,
    ) {
        let m = self.model;
        let o = self.cell_of(origin.0, origin.1);
        let (mut a, mut c, mut b, mut d) = (o.0, o.1, o.0, o.1);
        for &(x, y) in ends {
            let (cx, cy) = self.cell_of(x, y);
            (a, c, b, d) = (a.min(cx), c.min(cy), b.max(cx), d.max(cy));
        }
        self.reserve(a, c, b, d);
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.marks.iter_mut().for_each(|m| *m = u32::MAX);
            self.generation = 1;
        }
        for (&(x, y), &h) in ends.iter().zip(hit) {
            if h {
                let (cx, cy) = self.cell_of(x, y);
                self.apply(cx, cy, m.hit_probability);
            }
        }
        for (&(x, y), &h) in ends.iter().zip(hit) {
            let Some(start) = super::clear_start(origin, (x, y), clear_from) else {
                continue;
            };
            let s = self.cell_of(start.0, start.1);
            let (cx, cy) = self.cell_of(x, y);
            for_each_cell_on_ray(s.0, s.1, cx, cy, |fx, fy| {
                self.apply(fx, fy, m.miss_probability)
            });
            if !h {
                self.apply(cx, cy, m.miss_probability);
            }
        }
    }

    /// Drops the per-scan update marks (a finished submap takes no more scans).
    pub fn shrink(&mut self) {
        self.marks = Vec::new();
    }

    /// Probability at a point of the submap frame, bicubically interpolated (Catmull-Rom
    /// through the cell centres), and its gradient (per m).
    #[inline]
    pub fn interpolate(&self, x: f64, y: f64) -> (f64, f64, f64) {
        let u = x * self.inv_res - 0.5;
        let v = y * self.inv_res - 0.5;
        let (iu, iv) = (u.floor(), v.floor());
        let (tu, tv) = (u - iu, v - iv);
        let (iu, iv) = (iu as i32, iv as i32);
        let (wu, du) = catmull_rom(tu);
        let (wv, dv) = catmull_rom(tv);
        let (mut f, mut fx, mut fy) = (0.0, 0.0, 0.0);
        for (j, (&wvj, &dvj)) in wv.iter().zip(&dv).enumerate() {
            let (mut row, mut drow) = (0.0, 0.0);
            for (i, (&wui, &dui)) in wu.iter().zip(&du).enumerate() {
                let p = self.probability(iu - 1 + i as i32, iv - 1 + j as i32) as f64;
                row += wui * p;
                drow += dui * p;
            }
            f += wvj * row;
            fx += wvj * drow;
            fy += dvj * row;
        }
        (f, fx * self.inv_res, fy * self.inv_res)
    }
}

/// Catmull-Rom weights of the samples at −1, 0, 1, 2 for a point at `t` ∈ [0, 1), and
/// their derivatives.
#[inline]
fn catmull_rom(t: f64) -> ([f64; 4], [f64; 4]) {
    let (t2, t3) = (t * t, t * t * t);
    (
        [
            0.5 * (-t3 + 2.0 * t2 - t),
            0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
            0.5 * (-3.0 * t3 + 4.0 * t2 + t),
            0.5 * (t3 - t2),
        ],
        [
            0.5 * (-3.0 * t2 + 4.0 * t - 1.0),
            0.5 * (9.0 * t2 - 10.0 * t),
            0.5 * (-9.0 * t2 + 8.0 * t + 1.0),
            0.5 * (3.0 * t2 - 2.0 * t),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_miss_cells_only_from_clear_from_out() {
        let cfg = CellModel::default();
        let mut g = ProbabilityGrid::new(0.05, cfg);
        g.insert((0.0, 0.01), &[(3.0, 0.01)], &[true], 1.3);
        let p = |g: &ProbabilityGrid, x: f64| {
            let (cx, cy) = g.cell_of(x, 0.01);
            g.raw(cx, cy)
        };
        assert!((p(&g, 2.0) - cfg.miss_probability).abs() < 1e-6);
        assert!((p(&g, 1.4) - cfg.miss_probability).abs() < 1e-6);
        assert_eq!(p(&g, 1.0), UNKNOWN, "nearer than 1.3 m: untouched");
        assert!((p(&g, 3.0) - cfg.hit_probability).abs() < 1e-6);
    }

    #[test]
    fn hits_raise_and_misses_lower_probability_once_per_scan() {
        let cfg = CellModel::default();
        let mut g = ProbabilityGrid::new(0.05, cfg);
        // Two rays to the same end: the end cell is updated once.
        g.insert((0.0, 0.0), &[(1.0, 0.01), (1.0, 0.02)], &[true, true], 0.0);
        let (cx, cy) = g.cell_of(1.0, 0.01);
        assert!((g.raw(cx, cy) - cfg.hit_probability).abs() < 1e-6);
        let (fx, fy) = g.cell_of(0.5, 0.01);
        assert!((g.raw(fx, fy) - cfg.miss_probability).abs() < 1e-6);
        for _ in 0..50 {
            g.insert((0.0, 0.0), &[(1.0, 0.01)], &[true], 0.0);
        }
        assert_eq!(g.raw(cx, cy), cfg.max_probability);
        assert_eq!(g.probability(1000, 1000), cfg.min_probability);
    }

    #[test]
    fn interpolation_passes_through_cell_centres_with_a_true_gradient() {
        let cfg = CellModel::default();
        let mut g = ProbabilityGrid::new(0.1, cfg);
        for k in 0..10 {
            g.insert((0.0, 0.0), &[(2.0, 0.05 * k as f64)], &[true], 0.0);
        }
        let (cx, cy) = g.cell_of(2.0, 0.0);
        let centre = ((cx as f64 + 0.5) * 0.1, (cy as f64 + 0.5) * 0.1);
        let (f, _, _) = g.interpolate(centre.0, centre.1);
        assert!((f - g.probability(cx, cy) as f64).abs() < 1e-9);
        let (x, y, h) = (1.93, 0.033, 1e-6);
        let (_, gx, gy) = g.interpolate(x, y);
        let nx = (g.interpolate(x + h, y).0 - g.interpolate(x - h, y).0) / (2.0 * h);
        let ny = (g.interpolate(x, y + h).0 - g.interpolate(x, y - h).0) / (2.0 * h);
        assert!((gx - nx).abs() < 1e-4 && (gy - ny).abs() < 1e-4);
    }
}
