//! The per-particle map of the RBPF: a reflection (hit / visit count) grid in small tiles
//! shared between particles. Cloning a grid copies tile pointers only; writing a tile that
//! another particle still uses copies that tile first (`Arc::make_mut`), so resampling costs
//! pointers, not cells.
//!
//! Each cell also keeps the mean of the beam endpoints that hit it, so scan matching is
//! accurate below the cell size (GMapping's idea).

use crate::geometry::Pose2;
use crate::grid::OccupancyMap;
use std::sync::Arc;

const TILE_SHIFT: i32 = 3;
/// Cells along a tile's edge.
pub const TILE_CELLS: i32 = 1 << TILE_SHIFT;
const TILE_MASK: i32 = TILE_CELLS - 1;
/// Tiles added beyond the needed area on each side when the table grows.
pub const TILE_MARGIN: i32 = 16;
/// Cell coordinates stay within ±this (≈ 2.7e8 cells), so tile arithmetic never overflows.
const MAX_CELL: i32 = 1 << 28;
const CELLS_PER_TILE: usize = (TILE_CELLS * TILE_CELLS) as usize;
/// Sub-cell position unit: a cell edge is 65536 units.
const SUB: f64 = 65536.0;

/// 6 bytes: when the visits reach the grid's `visit_limit` (at most 255) both counts are
/// halved, keeping the ratio, so the newest observations weigh most and the map can still
/// change; the hit mean is a fixed-point offset inside the cell.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Cell {
    pub hits: u8,
    pub visits: u8,
    mean_x: u16,
    mean_y: u16,
}

impl Cell {
    /// Probability of reflection, or `None` if never observed.
    #[inline]
    pub fn occupancy(&self) -> Option<f32> {
        (self.visits > 0).then(|| self.hits as f32 / self.visits as f32)
    }

    /// Reflection probability above `threshold` (never true for an unobserved cell when
    /// `threshold` ≥ 0). No division: this sits in the scan matcher's inner loop.
    #[inline]
    pub fn is_occupied(&self, threshold: f32) -> bool {
        self.hits as f32 > threshold * self.visits as f32
    }

    #[inline]
    fn saturate(&mut self, visit_limit: u8) {
        if self.visits >= visit_limit {
            self.visits = self.visits.div_ceil(2);
            self.hits = self.hits.div_ceil(2);
        }
    }
}

/// floor() without a libm call (the baseline x86-64 target has no rounding instruction).
#[inline]
fn fast_floor(v: f64) -> i32 {
    let i = v as i32;
    i - ((i as f64) > v) as i32
}

#[derive(Clone)]
struct Tile {
    cells: [Cell; CELLS_PER_TILE],
    /// Bit i set ⇔ cells[i] is occupied at the grid's threshold: the matcher reads a
    /// window of occupancy with one load instead of one per cell.
    occupied: u64,
}

impl Tile {
    fn empty() -> Self {
        Tile {
            cells: [Cell::default(); CELLS_PER_TILE],
            occupied: 0,
        }
    }
}

/// A growable grid of shared tiles, in integer cell coordinates `(floor(x/res), floor(y/res))`.
#[derive(Clone)]
pub struct SlamGrid {
    occupied_threshold: f32,
    visit_limit: u8,
    resolution: f64,
    inv_res: f64,
    /// Tile coordinates of `tiles[0]`, and the table's size in tiles.
    tx0: i32,
    ty0: i32,
    ntx: i32,
    nty: i32,
    tiles: Vec<Option<Arc<Tile>>>,
    /// The most slots the tile table may hold (its memory bound).
    max_slots: usize,
}

impl SlamGrid {
    /// `occupied_threshold`: the reflection probability above which the tiles' occupancy
    /// masks mark a cell (the scan matcher's threshold).
    pub fn new(resolution: f64, occupied_threshold: f32) -> Self {
        SlamGrid {
            occupied_threshold,
            visit_limit: u8::MAX,
            resolution,
            inv_res: 1.0 / resolution,
            tx0: 0,
            ty0: 0,
            ntx: 0,
            nty: 0,
            tiles: Vec::new(),
            max_slots: 1 << 26,
        }
    }

    /// The same grid whose tile table holds at most `slots` slots (8 bytes each): beams
    /// that would grow it beyond are not mapped ([`SlamGrid::integrate`] counts them).
    pub fn with_max_slots(mut self, slots: usize) -> Self {
        self.max_slots = slots.max(1);
        self
    }

    /// The same grid whose cells halve their counts when the visits reach `limit` (≥ 2;
    /// the default is 255, the most a cell holds). A small limit makes the map forget: a
    /// cell seen occupied for a while and then free about as often turns free.
    pub fn with_visit_limit(mut self, limit: u8) -> Self {
        self.visit_limit = limit.max(2);
        self
    }

    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    #[inline]
    pub fn world_to_cell(&self, x: f64, y: f64) -> (i32, i32) {
        (fast_floor(x * self.inv_res), fast_floor(y * self.inv_res))
    }

    /// The cells of the tile holding (cx, cy), indexed by [`SlamGrid::cell_offset`], if
    /// that tile was ever written. Lets a caller read a whole window with one lookup.
    #[inline]
    pub fn tile_cells(&self, cx: i32, cy: i32) -> Option<&[Cell]> {
        Some(&self.tiles[self.tile_index(cx, cy)?].as_deref()?.cells[..])
    }

    /// Index of cell (cx, cy) inside its tile's cells.
    #[inline]
    pub fn cell_offset(cx: i32, cy: i32) -> usize {
        Self::offset(cx, cy)
    }

    /// Whether the window of half-width `k` around (cx, cy) lies inside one tile.
    #[inline]
    pub fn window_in_one_tile(cx: i32, cy: i32, k: i32) -> bool {
        let (ox, oy) = (cx & TILE_MASK, cy & TILE_MASK);
        ox >= k && oy >= k && ox < TILE_CELLS - k && oy < TILE_CELLS - k
    }

    #[inline]
    fn tile_index(&self, cx: i32, cy: i32) -> Option<usize> {
        let tx = (cx >> TILE_SHIFT) - self.tx0;
        let ty = (cy >> TILE_SHIFT) - self.ty0;
        if tx < 0 || ty < 0 || tx >= self.ntx || ty >= self.nty {
            return None;
        }
        Some((ty * self.ntx + tx) as usize)
    }

    #[inline]
    fn offset(cx: i32, cy: i32) -> usize {
        (((cy & TILE_MASK) << TILE_SHIFT) | (cx & TILE_MASK)) as usize
    }

    /// The cell, or `None` where nothing was ever observed.
    #[inline]
    pub fn cell(&self, cx: i32, cy: i32) -> Option<&Cell> {
        let t = self.tiles[self.tile_index(cx, cy)?].as_deref()?;
        Some(&t.cells[Self::offset(cx, cy)])
    }

    /// The mean hit point of a cell, in world coordinates.
    #[inline]
    pub fn hit_mean(&self, cx: i32, cy: i32, cell: &Cell) -> (f64, f64) {
        (
            (cx as f64 + cell.mean_x as f64 / SUB) * self.resolution,
            (cy as f64 + cell.mean_y as f64 / SUB) * self.resolution,
        )
    }

    /// Makes sure tiles covering cells `[x0, x1] × [y0, y1]` have slots (with margin if the
    /// memory bound allows, else without). Returns false, changing nothing, when even the
    /// bare area would exceed the bound or the coordinates are out of range.
    pub fn reserve(&mut self, x0: i32, y0: i32, x1: i32, y1: i32) -> bool {
        if [x0, y0, x1, y1].iter().any(|v| v.abs() > MAX_CELL) {
            return false;
        }
        let (ta, tb) = (x0 >> TILE_SHIFT, x1 >> TILE_SHIFT);
        let (ua, ub) = (y0 >> TILE_SHIFT, y1 >> TILE_SHIFT);
        if self.ntx > 0
            && ta >= self.tx0
            && ua >= self.ty0
            && tb < self.tx0 + self.ntx
            && ub < self.ty0 + self.nty
        {
            return true;
        }
        for margin in [TILE_MARGIN, 0] {
            let (nx0, ny0, nx1, ny1) = if self.ntx == 0 {
                (ta - margin, ua - margin, tb + margin, ub + margin)
            } else {
                (
                    if ta < self.tx0 { ta - margin } else { self.tx0 },
                    if ua < self.ty0 { ua - margin } else { self.ty0 },
                    if tb >= self.tx0 + self.ntx {
                        tb + margin
                    } else {
                        self.tx0 + self.ntx - 1
                    },
                    if ub >= self.ty0 + self.nty {
                        ub + margin
                    } else {
                        self.ty0 + self.nty - 1
                    },
                )
            };
            let (ntx, nty) = (nx1 - nx0 + 1, ny1 - ny0 + 1);
            if (ntx as i64) * (nty as i64) <= self.max_slots as i64 {
                self.grow_to(nx0, ny0, ntx, nty);
                return true;
            }
        }
        false
    }

    fn grow_to(&mut self, nx0: i32, ny0: i32, ntx: i32, nty: i32) {
        let mut tiles = vec![None; (ntx as usize) * (nty as usize)];
        for ty in 0..self.nty {
            for tx in 0..self.ntx {
                let old = (ty * self.ntx + tx) as usize;
                let new = ((ty + self.ty0 - ny0) * ntx + (tx + self.tx0 - nx0)) as usize;
                tiles[new] = self.tiles[old].take();
            }
        }
        self.tiles = tiles;
        (self.tx0, self.ty0, self.ntx, self.nty) = (nx0, ny0, ntx, nty);
    }

    /// Changes one cell (the caller has reserved it) and keeps its tile's occupancy mask
    /// true. Copies a shared tile on first write.
    #[inline]
    fn update_cell(&mut self, cx: i32, cy: i32, f: impl FnOnce(&mut Cell)) {
        let Some(i) = self.tile_index(cx, cy) else {
            return;
        };
        let thr = self.occupied_threshold;
        let tile = Arc::make_mut(self.tiles[i].get_or_insert_with(|| Arc::new(Tile::empty())));
        let o = Self::offset(cx, cy);
        let c = &mut tile.cells[o];
        f(c);
        let bit = 1u64 << o;
        if c.is_occupied(thr) {
            tile.occupied |= bit;
        } else {
            tile.occupied &= !bit;
        }
    }

    /// The threshold the occupancy masks use.
    pub fn occupied_threshold(&self) -> f32 {
        self.occupied_threshold
    }

    /// The occupancy mask of the tile holding (cx, cy) (bit [`SlamGrid::cell_offset`]),
    /// and its cells; `None` where the tile was never written.
    #[inline]
    pub fn tile_with_mask(&self, cx: i32, cy: i32) -> Option<(u64, &[Cell])> {
        let t = self.tiles[self.tile_index(cx, cy)?].as_deref()?;
        Some((t.occupied, &t.cells[..]))
    }

    /// A beam passed through the cell.
    #[inline]
    pub fn mark_free(&mut self, cx: i32, cy: i32) {
        let limit = self.visit_limit;
        self.update_cell(cx, cy, |c| {
            c.saturate(limit);
            c.visits += 1;
        });
    }

    /// A beam ended at world point (x, y) inside cell (cx, cy).
    #[inline]
    pub fn mark_hit(&mut self, cx: i32, cy: i32, x: f64, y: f64) {
        let (fx, fy) = (
            ((x * self.inv_res - cx as f64) * SUB).clamp(0.0, SUB - 1.0),
            ((y * self.inv_res - cy as f64) * SUB).clamp(0.0, SUB - 1.0),
        );
        let limit = self.visit_limit;
        self.update_cell(cx, cy, |c| {
            c.saturate(limit);
            c.visits += 1;
            c.hits += 1;
            let n = c.hits as f64;
            c.mean_x = (c.mean_x as f64 + (fx - c.mean_x as f64) / n).round() as u16;
            c.mean_y = (c.mean_y as f64 + (fy - c.mean_y as f64) / n).round() as u16;
        });
    }

    /// Integrates one scan: cells along each beam are free from `clear_from` (m) out (0:
    /// from the sensor; see [`super::clear_start`]), the end cell of a hit is occupied.
    /// `endpoints` are world points; `hit[i]` says whether beam i ended on an obstacle
    /// (else it only clears free space up to its end). When the scan's area does not fit
    /// the table's memory bound, only the beams inside the table as it is are mapped;
    /// returns the number of beams left out.
    pub fn integrate(
        &mut self,
        origin: (f64, f64),
        endpoints: &[(f64, f64)],
        hit: &[bool],
        clear_from: f64,
    ) -> usize {
        let (ox, oy) = self.world_to_cell(origin.0, origin.1);
        let (mut x0, mut y0, mut x1, mut y1) = (ox, oy, ox, oy);
        for &(x, y) in endpoints {
            let (cx, cy) = self.world_to_cell(x, y);
            (x0, y0, x1, y1) = (x0.min(cx), y0.min(cy), x1.max(cx), y1.max(cy));
        }
        let all_fit = self.reserve(x0, y0, x1, y1);
        if !all_fit && self.tile_index(ox, oy).is_none() {
            return endpoints.len();
        }
        let mut dropped = 0;
        for (&(x, y), &is_hit) in endpoints.iter().zip(hit) {
            let (cx, cy) = self.world_to_cell(x, y);
            if !all_fit && self.tile_index(cx, cy).is_none() {
                dropped += 1;
                continue;
            }
            let start = super::clear_start(origin, (x, y), clear_from);
            if let Some(start) = start {
                let (sx, sy) = self.world_to_cell(start.0, start.1);
                super::for_each_cell_on_ray(sx, sy, cx, cy, |fx, fy| self.mark_free(fx, fy));
            }
            if is_hit {
                self.mark_hit(cx, cy, x, y);
            } else if start.is_some() {
                self.mark_free(cx, cy);
            }
        }
        dropped
    }

    /// Number of allocated tiles and how many of them this grid alone holds.
    pub fn tile_counts(&self) -> (usize, usize) {
        let mut all = 0;
        let mut own = 0;
        for t in self.tiles.iter().flatten() {
            all += 1;
            if Arc::strong_count(t) == 1 {
                own += 1;
            }
        }
        (all, own)
    }

    /// Bytes of one tile, for memory accounting.
    pub const TILE_BYTES: usize = std::mem::size_of::<Tile>();

    /// The observed area as a trinary [`OccupancyMap`] like GMapping's ROS node publishes:
    /// 1 where the reflection probability exceeds `occupied_threshold`, 0 where observed and
    /// not, -1 where never observed.
    pub fn to_occupancy_map(&self, occupied_threshold: f32) -> OccupancyMap {
        self.render(|c| match c.occupancy() {
            Some(p) if p > occupied_threshold => 1.0,
            Some(_) => 0.0,
            None => OccupancyMap::UNKNOWN,
        })
    }

    /// The observed area's raw counts: (hits, visits) per cell over the same extent as
    /// [`SlamGrid::to_occupancy_map`] (both 0 where never observed).
    pub fn to_counts(&self) -> (OccupancyMap, OccupancyMap) {
        (
            self.render(|c| c.hits as f32),
            self.render(|c| c.visits as f32),
        )
    }

    /// The bounding box of the written tiles as a map whose cell values are `value(cell)`
    /// (`value(Cell::default())` where nothing was written).
    fn render(&self, value: impl Fn(&Cell) -> f32) -> OccupancyMap {
        let (mut a, mut b, mut c, mut d) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
        for ty in 0..self.nty {
            for tx in 0..self.ntx {
                if self.tiles[(ty * self.ntx + tx) as usize].is_some() {
                    (a, b, c, d) = (a.min(tx), b.min(ty), c.max(tx), d.max(ty));
                }
            }
        }
        let empty = value(&Cell::default());
        if a == i32::MAX {
            return OccupancyMap {
                width: 1,
                height: 1,
                resolution: self.resolution,
                origin: Pose2::IDENTITY,
                data: vec![empty],
            };
        }
        let (cx0, cy0) = ((a + self.tx0) << TILE_SHIFT, (b + self.ty0) << TILE_SHIFT);
        let w = ((c - a + 1) << TILE_SHIFT) as usize;
        let h = ((d - b + 1) << TILE_SHIFT) as usize;
        let mut data = vec![empty; w * h];
        for r in 0..h {
            for col in 0..w {
                if let Some(cell) = self.cell(cx0 + col as i32, cy0 + r as i32) {
                    data[r * w + col] = value(cell);
                }
            }
        }
        OccupancyMap {
            width: w,
            height: h,
            resolution: self.resolution,
            origin: Pose2::new(
                cx0 as f64 * self.resolution,
                cy0 as f64 * self.resolution,
                0.0,
            ),
            data,
        }
    }
}

impl SlamGrid {
    /// Visits the address of every allocated tile (to count shared tiles once).
    pub fn for_each_tile_ptr(&self, mut f: impl FnMut(usize)) {
        for t in self.tiles.iter().flatten() {
            f(Arc::as_ptr(t) as usize);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A table's near edge at x = 1, mapped from 3 m away; then the robot stands 0.5 m from
    /// it, where a camera sees only the top's far part (x = 1.6) over the edge.
    fn edge_after_near_views(clear_from: f64) -> Option<f32> {
        let mut g = SlamGrid::new(0.05, 0.25);
        for _ in 0..3 {
            g.integrate((-2.0, 0.01), &[(1.01, 0.01)], &[true], clear_from);
        }
        for _ in 0..10 {
            g.integrate((0.5, 0.01), &[(1.6, 0.01)], &[true], clear_from);
        }
        let (cx, cy) = g.world_to_cell(1.01, 0.01);
        g.cell(cx, cy).and_then(Cell::occupancy)
    }

    #[test]
    fn a_beam_clears_only_from_clear_from_out() {
        // Clearing from the sensor erases the edge; from 1.3 m out it stays occupied.
        assert!(edge_after_near_views(0.0).expect("observed") < 0.25);
        assert_eq!(edge_after_near_views(1.3), Some(1.0));
        // The far part is a hit either way; a beam shorter than clear_from clears nothing.
        let mut g = SlamGrid::new(0.05, 0.25);
        g.integrate(
            (0.0, 0.01),
            &[(1.0, 0.01), (0.0, 1.01)],
            &[true, false],
            1.3,
        );
        let at = |x: f64, y: f64| {
            let (cx, cy) = g.world_to_cell(x, y);
            g.cell(cx, cy).and_then(Cell::occupancy)
        };
        assert_eq!(at(1.0, 0.01), Some(1.0));
        assert_eq!(at(0.5, 0.01), None);
        assert_eq!(at(0.01, 1.0), None);
    }

    #[test]
    fn clone_shares_tiles_until_written() {
        let mut a = SlamGrid::new(0.05, 0.2);
        a.integrate((0.0, 0.0), &[(1.0, 0.0)], &[true], 0.0);
        let mut b = a.clone();
        assert_eq!(b.tile_counts().1, 0, "all tiles shared after clone");
        b.integrate((0.0, 0.0), &[(0.0, 1.0)], &[true], 0.0);
        let (ca, cb) = (a.world_to_cell(0.0, 1.0), b.world_to_cell(0.0, 1.0));
        assert!(a
            .cell(ca.0, ca.1)
            .and_then(Cell::occupancy)
            .is_none_or(|p| p == 0.0));
        assert_eq!(b.cell(cb.0, cb.1).and_then(Cell::occupancy), Some(1.0));
    }

    #[test]
    fn hit_mean_is_sub_cell_accurate() {
        let mut g = SlamGrid::new(0.05, 0.2);
        g.integrate((0.0, 0.0), &[(1.0123, 0.0311)], &[true], 0.0);
        let (cx, cy) = g.world_to_cell(1.0123, 0.0311);
        let c = *g.cell(cx, cy).expect("cell");
        let (mx, my) = g.hit_mean(cx, cy, &c);
        assert!((mx - 1.0123).abs() < 1e-5 && (my - 0.0311).abs() < 1e-5);
    }

    #[test]
    fn grows_in_every_direction_and_keeps_cells() {
        let mut g = SlamGrid::new(0.1, 0.2);
        g.integrate((0.0, 0.0), &[(5.0, 5.0)], &[true], 0.0);
        g.integrate((0.0, 0.0), &[(-40.0, -30.0)], &[true], 0.0);
        let (cx, cy) = g.world_to_cell(5.0, 5.0);
        assert_eq!(g.cell(cx, cy).and_then(Cell::occupancy), Some(1.0));
        let m = g.to_occupancy_map(0.25);
        assert!(m.width as f64 * 0.1 >= 45.0);
    }

    #[test]
    fn counts_saturate_without_overflow() {
        let mut g = SlamGrid::new(0.1, 0.2);
        for _ in 0..1000 {
            g.integrate((0.0, 0.0), &[(1.0, 0.0)], &[true], 0.0);
        }
        let (cx, cy) = g.world_to_cell(1.0, 0.0);
        assert_eq!(g.cell(cx, cy).and_then(Cell::occupancy), Some(1.0));
    }

    /// A person stands in a cell for 20 scans, leaves, and the cell is then seen free 57
    /// times (what the complex office's walker left on the map): with all counts kept
    /// it stays occupied (20/77 > 0.25); with a visit limit of 32 it turns free.
    #[test]
    fn a_visit_limit_forgets_a_person_who_left() {
        let ratio = |limit: u8| {
            let mut g = SlamGrid::new(0.1, 0.25).with_visit_limit(limit);
            for _ in 0..20 {
                g.integrate((0.0, 0.0), &[(1.0, 0.0)], &[true], 0.0);
            }
            for _ in 0..57 {
                g.integrate((0.0, 0.0), &[(2.0, 0.0)], &[true], 0.0);
            }
            let (cx, cy) = g.world_to_cell(1.0, 0.0);
            g.cell(cx, cy).and_then(Cell::occupancy).expect("observed")
        };
        assert!(ratio(u8::MAX) > 0.25, "{}", ratio(u8::MAX));
        assert!(ratio(32) < 0.15, "{}", ratio(32));
        // A wall seen every time stays a wall.
        let mut g = SlamGrid::new(0.1, 0.25).with_visit_limit(4);
        for _ in 0..100 {
            g.integrate((0.0, 0.0), &[(1.0, 0.0)], &[true], 0.0);
        }
        let (cx, cy) = g.world_to_cell(1.0, 0.0);
        assert_eq!(g.cell(cx, cy).and_then(Cell::occupancy), Some(1.0));
    }

    /// Regression (issue 15): a corrupt pose far away grew the table to gigabytes, and a
    /// larger one overflowed the tile arithmetic (index out of bounds). The table now stays
    /// within its slot bound and the far beams are counted, not mapped.
    #[test]
    fn far_or_absurd_endpoints_do_not_grow_the_table_beyond_its_bound() {
        let mut g = SlamGrid::new(0.05, 0.2).with_max_slots(10_000);
        assert_eq!(g.integrate((0.0, 0.0), &[(1.0, 0.0)], &[true], 0.0), 0);
        for far in [1e5, 1e9, 1e300, f64::MAX, -1e12] {
            let dropped = g.integrate((0.0, 0.0), &[(1.0, 0.5), (far, far)], &[true, true], 0.0);
            assert_eq!(dropped, 1, "{far}");
            assert!(g.ntx as usize * g.nty as usize <= 10_000);
            // The origin far away: nothing can be mapped, nothing panics.
            assert_eq!(g.integrate((far, 0.0), &[(far, 1.0)], &[true], 0.0), 1);
        }
        let (cx, cy) = g.world_to_cell(1.0, 0.5);
        assert_eq!(g.cell(cx, cy).and_then(Cell::occupancy), Some(1.0));
    }
}
