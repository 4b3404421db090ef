//! A 2D costmap in the style of ROS costmap_2d: a static layer from the saved map, an
//! obstacle layer from live scans (marking endpoints, clearing along the ray), and an
//! inflation layer around every lethal cell. Cost values are costmap_2d's.

use crate::check;
use crate::error::{EgmError, Result};
use crate::geometry::{normalize_angle, Pose2};
use crate::grid::DistanceTransform;
use crate::grid::{GridGeometry, OccupancyMap, Ray};
use crate::scan::LaserScan;
use serde::{Deserialize, Serialize};

/// No obstacle near.
pub const FREE_SPACE: u8 = 0;
/// Highest cost of a cell the robot's centre may occupy.
pub const MAX_NON_OBSTACLE: u8 = 252;
/// The robot's centre here puts its footprint on an obstacle.
pub const INSCRIBED_INFLATED_OBSTACLE: u8 = 253;
/// An obstacle.
pub const LETHAL_OBSTACLE: u8 = 254;
/// Unknown space (only with `track_unknown_space`).
pub const NO_INFORMATION: u8 = 255;

/// Costmap parameters (costmap_2d names where they exist).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CostmapConfig {
    /// Inscribed radius of the (circular) robot, m. costmap_2d's default is 0.46; 0.3 fits
    /// the Tiago-like base (0.27 m) with a small margin.
    pub robot_radius: f64,
    /// Cells within this distance of an obstacle get an inflated cost (m) (costmap_2d 0.55).
    pub inflation_radius: f64,
    /// Decay of the inflated cost beyond the inscribed radius, 1/m (costmap_2d 10).
    pub cost_scaling_factor: f64,
    /// Map occupancy at or above which the static layer is lethal (map_server 0.65).
    pub occupied_thresh: f32,
    /// Unknown map cells stay `NO_INFORMATION` instead of free (costmap_2d false).
    pub track_unknown_space: bool,
    /// Scan endpoints nearer than this mark obstacles (m) (costmap_2d 2.5).
    pub obstacle_range: f64,
    /// Rays clear free space up to this distance (m) (costmap_2d 3.0).
    pub raytrace_range: f64,
    /// A `+inf` reading (REP 117: nothing within range) clears its whole ray up to
    /// `raytrace_range`. costmap_2d drops such readings unless `inf_is_valid`.
    pub clear_on_no_return: bool,
}

impl Default for CostmapConfig {
    fn default() -> Self {
        CostmapConfig {
            robot_radius: 0.3,
            inflation_radius: 0.55,
            cost_scaling_factor: 10.0,
            occupied_thresh: 0.65,
            track_unknown_space: false,
            obstacle_range: 2.5,
            raytrace_range: 3.0,
            clear_on_no_return: true,
        }
    }
}

impl CostmapConfig {
    pub fn validate(&self) -> Result<()> {
        check::positive("robot_radius", self.robot_radius)?;
        if !(self.inflation_radius.is_finite() && self.inflation_radius >= self.robot_radius) {
            return Err(EgmError::invalid(
                "inflation_radius",
                self.inflation_radius,
                format!("must be finite and >= robot_radius ({})", self.robot_radius),
            ));
        }
        check::non_negative("cost_scaling_factor", self.cost_scaling_factor)?;
        if !(self.occupied_thresh > 0.0 && self.occupied_thresh <= 1.0) {
            return Err(EgmError::invalid(
                "occupied_thresh",
                self.occupied_thresh,
                "must be in (0, 1]",
            ));
        }
        check::positive("obstacle_range", self.obstacle_range)?;
        check::positive("raytrace_range", self.raytrace_range)?;
        Ok(())
    }
}

/// How many observation sources the obstacle layer keeps apart (one bit each).
pub const OBSTACLE_SOURCES: usize = 8;

fn check_source(source: usize) -> Result<()> {
    if source >= OBSTACLE_SOURCES {
        return Err(EgmError::invalid(
            "costmap observation source",
            source,
            format!("must be < {OBSTACLE_SOURCES}"),
        ));
    }
    Ok(())
}

/// The costmap. Cell (0, 0) is the lower-left one, as in [`OccupancyMap`].
#[derive(Debug, Clone)]
pub struct Costmap {
    cfg: CostmapConfig,
    pub width: usize,
    pub height: usize,
    pub resolution: f64,
    pub origin: Pose2,
    static_layer: Vec<u8>,
    /// Per cell, one bit per observation source that marked an obstacle there. A source
    /// clears only its own bit, as ROS gives each source its own obstacle layer: a LiDAR ray
    /// passing over a low lamp base must not erase what a camera saw of that base.
    obstacle_layer: Vec<u8>,
    /// The saved map's low layer ([`Self::set_low_layer`]): obstacles under the mapping
    /// band (a lamp's 3 cm base) that the mapping run's low band saw.
    low_layer: Vec<bool>,
    /// Whether [`Self::set_low_layer`] laid any cell.
    has_low_layer: bool,
    master: Vec<u8>,
    // inflation machinery, kept across updates
    edt: DistanceTransform,
    lethal: Vec<bool>,
    sqdist: Vec<f32>,
    /// Cost by squared distance in cells.
    lut: Vec<u8>,
    /// Bounding box (col0, row0, col1, row1) of obstacle-layer cells changed since the last
    /// inflation: only the neighbourhood of this box is re-inflated.
    dirty: Option<(usize, usize, usize, usize)>,
    win_seed: Vec<bool>,
    win_sq: Vec<f32>,
    #[cfg(test)]
    windowed_runs: usize,
    geometry: GridGeometry,
    /// The time stamped on marks ([`Self::set_clock`]).
    clock: f64,
    /// Per cell and source, when it last marked the cell (empty until a clock is set).
    stamps: Vec<f32>,
}

impl Costmap {
    /// Builds the static layer from `map` and inflates it.
    pub fn from_map(map: &OccupancyMap, cfg: CostmapConfig) -> Result<Self> {
        cfg.validate()?;
        let geometry = map.checked_geometry()?;
        let static_layer = map
            .data
            .iter()
            .map(|&p| {
                if p < 0.0 || !p.is_finite() {
                    if cfg.track_unknown_space {
                        NO_INFORMATION
                    } else {
                        FREE_SPACE
                    }
                } else if p >= cfg.occupied_thresh {
                    LETHAL_OBSTACLE
                } else {
                    FREE_SPACE
                }
            })
            .collect();
        let n = map.width * map.height;
        let mut cm = Costmap {
            width: map.width,
            height: map.height,
            resolution: map.resolution,
            origin: map.origin,
            static_layer,
            obstacle_layer: vec![0; n],
            low_layer: vec![false; n],
            has_low_layer: false,
            master: vec![FREE_SPACE; n],
            edt: DistanceTransform::new(),
            lethal: vec![false; n],
            sqdist: Vec::new(),
            lut: Vec::new(),
            dirty: None,
            win_seed: Vec::new(),
            win_sq: Vec::new(),
            #[cfg(test)]
            windowed_runs: 0,
            geometry,
            clock: 0.0,
            stamps: Vec::new(),
            cfg,
        };
        cm.build_lut();
        cm.inflate();
        Ok(cm)
    }

    pub fn config(&self) -> &CostmapConfig {
        &self.cfg
    }

    fn build_lut(&mut self) {
        let res = self.resolution;
        let r_cells = (self.cfg.inflation_radius / res).ceil() as usize;
        self.lut.clear();
        for k in 0..=(r_cells * r_cells) {
            let d = (k as f64).sqrt() * res;
            let c = if k == 0 {
                LETHAL_OBSTACLE
            } else if d <= self.cfg.robot_radius + 1e-9 {
                INSCRIBED_INFLATED_OBSTACLE
            } else if d <= self.cfg.inflation_radius + 1e-9 {
                let f = (-self.cfg.cost_scaling_factor * (d - self.cfg.robot_radius)).exp();
                ((MAX_NON_OBSTACLE as f64) * f) as u8
            } else {
                FREE_SPACE
            };
            self.lut.push(c);
        }
    }

    #[inline]
    fn cost_of_sqdist(&self, i: usize, k: f32) -> u8 {
        let c = if (k as usize) < self.lut.len() {
            self.lut[k as usize]
        } else {
            FREE_SPACE
        };
        // Inflation only overrides unknown space where the robot would touch an obstacle.
        if self.static_layer[i] == NO_INFORMATION && c < INSCRIBED_INFLATED_OBSTACLE {
            NO_INFORMATION
        } else {
            c
        }
    }

    #[inline]
    fn is_lethal(&self, i: usize) -> bool {
        self.static_layer[i] == LETHAL_OBSTACLE || self.obstacle_layer[i] != 0 || self.low_layer[i]
    }

    /// Recomputes the whole master grid: lethal cells of both layers, inflation around them.
    fn inflate(&mut self) {
        self.dirty = None;
        for i in 0..self.lethal.len() {
            self.lethal[i] = self.is_lethal(i);
        }
        self.edt
            .squared(self.width, self.height, &self.lethal, &mut self.sqdist);
        for i in 0..self.master.len() {
            self.master[i] = self.cost_of_sqdist(i, self.sqdist[i]);
        }
    }

    /// Sets or clears one source's bit of an obstacle-layer cell, growing the dirty box if
    /// the cell changes.
    #[inline]
    fn set_obstacle(&mut self, col: usize, row: usize, bit: u8, on: bool) {
        let i = row * self.width + col;
        let v = if on {
            self.obstacle_layer[i] | bit
        } else {
            self.obstacle_layer[i] & !bit
        };
        if self.obstacle_layer[i] != v {
            self.obstacle_layer[i] = v;
            self.grow_dirty(col, row);
        }
    }

    /// Frees a static-layer cell (lethal or unknown), growing the dirty box if it changes.
    #[inline]
    fn free_static(&mut self, col: usize, row: usize) -> bool {
        let i = row * self.width + col;
        let changed = self.static_layer[i] != FREE_SPACE;
        if changed {
            self.static_layer[i] = FREE_SPACE;
            self.grow_dirty(col, row);
        }
        changed
    }

    /// Frees a low-layer cell, growing the dirty box if it changes.
    #[inline]
    fn free_low(&mut self, col: usize, row: usize) -> bool {
        let i = row * self.width + col;
        let changed = self.low_layer[i];
        if changed {
            self.low_layer[i] = false;
            self.grow_dirty(col, row);
        }
        changed
    }

    #[inline]
    fn grow_dirty(&mut self, col: usize, row: usize) {
        self.dirty = Some(match self.dirty {
            None => (col, row, col, row),
            Some((c0, r0, c1, r1)) => (c0.min(col), r0.min(row), c1.max(col), r1.max(row)),
        });
    }

    /// Re-inflates around the dirty box only. A cell's cost depends on the lethal cells within
    /// `inflation_radius`, so the cells within that radius of the box are rewritten from a
    /// distance transform over the box grown by twice the radius — exact, not approximate.
    fn inflate_dirty(&mut self) {
        let Some((c0, r0, c1, r1)) = self.dirty.take() else {
            return;
        };
        let m = (self.cfg.inflation_radius / self.resolution).ceil() as usize + 1;
        // Written window W (box ⊕ m) and seed region R (box ⊕ 2m), clipped to the map.
        let (wc0, wr0) = (c0.saturating_sub(m), r0.saturating_sub(m));
        let (wc1, wr1) = ((c1 + m).min(self.width - 1), (r1 + m).min(self.height - 1));
        let (sc0, sr0) = (c0.saturating_sub(2 * m), r0.saturating_sub(2 * m));
        let (sc1, sr1) = (
            (c1 + 2 * m).min(self.width - 1),
            (r1 + 2 * m).min(self.height - 1),
        );
        let (sw, sh) = (sc1 - sc0 + 1, sr1 - sr0 + 1);
        if sw * sh * 2 >= self.width * self.height {
            self.inflate(); // the window is most of the map anyway
            return;
        }
        #[cfg(test)]
        {
            self.windowed_runs += 1;
        }
        self.win_seed.clear();
        self.win_seed.resize(sw * sh, false);
        for r in 0..sh {
            for c in 0..sw {
                self.win_seed[r * sw + c] = self.is_lethal((sr0 + r) * self.width + sc0 + c);
            }
        }
        let mut sq = std::mem::take(&mut self.win_sq);
        self.edt.squared(sw, sh, &self.win_seed, &mut sq);
        for row in wr0..=wr1 {
            for col in wc0..=wc1 {
                let i = row * self.width + col;
                let k = sq[(row - sr0) * sw + (col - sc0)];
                self.master[i] = self.cost_of_sqdist(i, k);
            }
        }
        self.win_sq = sq;
    }

    /// Where the costmap lies in `map`.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Cell of the map point (x, y), if inside.
    #[inline]
    pub fn world_to_cell(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        self.geometry.world_to_cell(x, y)
    }

    /// Continuous grid coordinates (cells) of a map point.
    #[inline]
    fn world_to_grid(&self, x: f64, y: f64) -> (f64, f64) {
        self.geometry.world_to_grid(x, y)
    }

    /// Map point at the centre of cell (col, row).
    #[inline]
    pub fn cell_to_world(&self, col: usize, row: usize) -> (f64, f64) {
        self.geometry.cell_to_world(col, row)
    }

    #[inline]
    pub fn cost(&self, col: usize, row: usize) -> u8 {
        self.master[row * self.width + col]
    }

    /// Cost at a map point; `None` outside the map.
    #[inline]
    pub fn cost_at(&self, x: f64, y: f64) -> Option<u8> {
        self.world_to_cell(x, y).map(|(c, r)| self.cost(c, r))
    }

    /// The distance (m) from the map point (x, y) to the nearest centre of a lethal cell (of
    /// any layer) if one lies within `max` (m); cells outside the map do not count.
    pub fn nearest_lethal(&self, x: f64, y: f64, max: f64) -> Option<f64> {
        let (gx, gy) = self.world_to_grid(x, y);
        let rc = max / self.resolution;
        if !(gx.is_finite() && gy.is_finite() && rc.is_finite() && rc >= 0.0) {
            return None;
        }
        let (c1, r1) = ((gx + rc).floor(), (gy + rc).floor());
        if c1 < 0.0 || r1 < 0.0 {
            return None;
        }
        let c0 = (gx - rc - 0.5).floor().max(0.0) as usize;
        let r0 = (gy - rc - 0.5).floor().max(0.0) as usize;
        let c1 = (c1 as usize).min(self.width - 1);
        let r1 = (r1 as usize).min(self.height - 1);
        let mut best = rc * rc;
        let mut found = false;
        for row in r0..=r1 {
            let dy = row as f64 + 0.5 - gy;
            for col in c0..=c1 {
                let dx = col as f64 + 0.5 - gx;
                let d2 = dx * dx + dy * dy;
                if d2 <= best && self.is_lethal(row * self.width + col) {
                    best = d2;
                    found = true;
                }
            }
        }
        found.then(|| best.sqrt() * self.resolution)
    }

    /// The combined, inflated grid, row-major.
    pub fn costs(&self) -> &[u8] {
        &self.master
    }

    /// The time (s) stamped on the marks from now on, for [`Self::expire`]. Marks made
    /// before the first call count as made at that time.
    pub fn set_clock(&mut self, now: f64) -> Result<()> {
        if !now.is_finite() {
            return Err(EgmError::invalid("costmap clock", now, "must be finite"));
        }
        if self.stamps.is_empty() {
            self.stamps = vec![now as f32; self.width * self.height * OBSTACLE_SOURCES];
        }
        self.clock = now;
        Ok(())
    }

    #[inline]
    fn stamp(&mut self, col: usize, row: usize, source: usize) {
        if !self.stamps.is_empty() {
            self.stamps[(row * self.width + col) * OBSTACLE_SOURCES + source] = self.clock as f32;
        }
    }

    /// Forgets the marks of `source` that it has not renewed for more than `max_age` (s)
    /// by the clock ([`Self::set_clock`]; without one nothing expires), and re-inflates.
    /// For a source whose rays cannot clear all it marked (a camera that no longer sees
    /// an obstacle beside or under it): what it saw stays for `max_age`, then goes. Returns
    /// the number of cells forgotten.
    pub fn expire(&mut self, source: usize, max_age: f64) -> Result<usize> {
        check_source(source)?;
        if !(max_age.is_finite() && max_age >= 0.0) {
            return Err(EgmError::invalid(
                "costmap max_age",
                max_age,
                "must be finite and >= 0",
            ));
        }
        if self.stamps.is_empty() {
            return Ok(0);
        }
        let bit = 1u8 << source;
        let oldest = (self.clock - max_age) as f32;
        let mut n = 0;
        for i in 0..self.width * self.height {
            if self.obstacle_layer[i] & bit != 0
                && self.stamps[i * OBSTACLE_SOURCES + source] < oldest
            {
                self.set_obstacle(i % self.width, i / self.width, bit, false);
                n += 1;
            }
        }
        if n > 0 {
            self.inflate_dirty();
        }
        Ok(n)
    }

    /// Lays a saved map's low layer on the costmap: the cells holding the centres of
    /// `low`'s occupied cells (at or above `occupied_thresh`; any geometry) become lethal.
    /// Like the static layer the low layer survives [`Self::clear_obstacles`] and the
    /// sources' rays; [`Self::clear_static`] leaves it alone (its scan sees the robot's
    /// height band, not the floor under it), and only [`Self::clear_low`] frees its cells.
    /// Replaces an earlier low layer; returns the number of cells laid.
    pub fn set_low_layer(&mut self, low: &OccupancyMap) -> Result<usize> {
        let g = low.checked_geometry()?;
        self.low_layer.fill(false);
        let mut n = 0;
        for row in 0..low.height {
            for col in 0..low.width {
                let p = low.data[row * low.width + col];
                if !(p.is_finite() && p >= self.cfg.occupied_thresh) {
                    continue;
                }
                let (x, y) = g.cell_to_world(col, row);
                if let Some((c, r)) = self.world_to_cell(x, y) {
                    let i = r * self.width + c;
                    n += usize::from(!self.low_layer[i]);
                    self.low_layer[i] = true;
                }
            }
        }
        self.has_low_layer = n > 0;
        self.inflate();
        Ok(n)
    }

    /// Forgets every obstacle seen by scans (the "clear costmap" recovery).
    pub fn clear_obstacles(&mut self) {
        self.obstacle_layer.fill(0);
        self.inflate();
    }

    /// Marks map points as obstacles in the obstacle layer (e.g. a detected person) and re-inflates.
    pub fn mark_points(&mut self, points: &[(f64, f64)]) {
        for &(x, y) in points {
            if let Some((c, r)) = self.world_to_cell(x, y) {
                self.set_obstacle(c, r, 1, true);
                self.stamp(c, r, 0);
            }
        }
        self.inflate_dirty();
    }

    /// Obstacle layer update from one scan: every ray first clears the cells it crosses
    /// (up to `raytrace_range`, endpoint excluded), then every endpoint within
    /// `obstacle_range` is marked; then the inflation is recomputed around the changed cells.
    /// `robot` is `base_link` in `map`, `sensor` the scan frame in `base_link`.
    /// This is observation source 0; see [`Self::update_obstacles_from`].
    pub fn update_obstacles(
        &mut self,
        scan: &LaserScan,
        robot: &Pose2,
        sensor: &Pose2,
    ) -> Result<()> {
        self.update_obstacles_from(0, scan, robot, sensor, 0.0)
    }

    /// [`Self::update_obstacles`] for observation source `source` (0..8): its rays clear
    /// only what this source marked (e.g. a camera band below the LiDAR's plane), and only
    /// beyond `clear_from` (m): a tilted camera sees nothing nearer than where its view meets
    /// the floor, so its rays must not clear the low obstacles it saw on the way in.
    pub fn update_obstacles_from(
        &mut self,
        source: usize,
        scan: &LaserScan,
        robot: &Pose2,
        sensor: &Pose2,
        clear_from: f64,
    ) -> Result<()> {
        if !(clear_from.is_finite() && clear_from >= 0.0) {
            return Err(EgmError::invalid(
                "costmap clear_from",
                clear_from,
                "must be finite and ≥ 0",
            ));
        }
        check_source(source)?;
        let bit = 1u8 << source;
        scan.validate()?;
        if !robot.is_finite() {
            return Err(EgmError::invalid(
                "robot pose",
                format!("{robot:?}"),
                "must be finite",
            ));
        }
        if !sensor.is_finite() {
            return Err(EgmError::invalid(
                "sensor pose",
                format!("{sensor:?}"),
                "must be finite",
            ));
        }
        let s = robot.compose(sensor);
        let (gx0, gy0) = self.world_to_grid(s.x, s.y);
        for i in 0..scan.ranges.len() {
            let r = scan.ranges[i] as f64;
            let hit = scan.is_hit(scan.ranges[i]);
            let len = if hit {
                r.min(self.cfg.raytrace_range)
            } else if r == f64::INFINITY && self.cfg.clear_on_no_return {
                self.cfg.raytrace_range.min(scan.range_max as f64)
            } else {
                continue; // NaN, -inf, or a dropped max-range reading
            };
            if len <= clear_from {
                continue;
            }
            let a = s.theta + scan.angle(i) as f64;
            let (ca, sa) = (a.cos(), a.sin());
            let (gx0, gy0) = if clear_from > 0.0 {
                self.world_to_grid(s.x + clear_from * ca, s.y + clear_from * sa)
            } else {
                (gx0, gy0)
            };
            let (gx1, gy1) = self.world_to_grid(s.x + len * ca, s.y + len * sa);
            // A hit's own cell is left for marking.
            self.clear_ray(gx0, gy0, gx1, gy1, hit && r <= self.cfg.raytrace_range, bit);
        }
        for i in 0..scan.ranges.len() {
            let r = scan.ranges[i] as f64;
            if scan.is_hit(scan.ranges[i]) && r < self.cfg.obstacle_range {
                let a = s.theta + scan.angle(i) as f64;
                if let Some((c, rr)) = self.world_to_cell(s.x + r * a.cos(), s.y + r * a.sin()) {
                    self.set_obstacle(c, rr, bit, true);
                    self.stamp(c, rr, source);
                }
            }
        }
        self.inflate_dirty();
        Ok(())
    }

    /// Static-layer clearing from one scan that saw the robot's whole height band free
    /// (a camera far enough out that its view spans the band: see the mission's
    /// `static_clear_from`). A saved map keeps what stood still while it was built (a person
    /// who stopped for the robot); where such a scan now sees nothing from the floor to the
    /// robot's top, nothing is there. A bin vouches for its sector from `clear_from` (m) up
    /// to its return, or to `range_max` on a no-return (+inf) bin, and for nothing when NaN
    /// (no view). A static cell (lethal or unknown) is freed only when the cell grown by
    /// `margin` (m, about the localization error) lies wholly in what the bins vouch for:
    /// every bin it spans reaches past its far side. A ray grazing a wall thus frees none
    /// of the wall's cells, which the wall's own returns in the neighbouring bins keep,
    /// unless the pose is off by more than `margin`. Marks nothing; returns the number of
    /// cells freed. Never give it a scan a LiDAR contributed to: a LiDAR ray passes under a
    /// table top.
    pub fn clear_static(
        &mut self,
        scan: &LaserScan,
        robot: &Pose2,
        sensor: &Pose2,
        clear_from: f64,
        margin: f64,
    ) -> Result<usize> {
        self.clear_vouched(scan, robot, sensor, clear_from, margin, false)
    }

    /// [`Self::clear_static`] for the low layer ([`Self::set_low_layer`]), with a scan of
    /// the band that sees that low (the cameras' low band): a base that was moved away is
    /// freed where the scan vouches for whole grown cells, and rays grazing a base's edge
    /// cells do not erode it.
    pub fn clear_low(
        &mut self,
        scan: &LaserScan,
        robot: &Pose2,
        sensor: &Pose2,
        clear_from: f64,
        margin: f64,
    ) -> Result<usize> {
        self.clear_vouched(scan, robot, sensor, clear_from, margin, true)
    }

    fn clear_vouched(
        &mut self,
        scan: &LaserScan,
        robot: &Pose2,
        sensor: &Pose2,
        clear_from: f64,
        margin: f64,
        low: bool,
    ) -> Result<usize> {
        for (name, v) in [("clear_from", clear_from), ("margin", margin)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(EgmError::invalid(
                    format!("costmap static clearing {name}"),
                    v,
                    "must be finite and ≥ 0",
                ));
            }
        }
        scan.validate()?;
        for (name, p) in [("robot pose", robot), ("sensor pose", sensor)] {
            if !p.is_finite() {
                return Err(EgmError::invalid(name, format!("{p:?}"), "must be finite"));
            }
        }
        if low && !self.has_low_layer {
            return Ok(0); // nothing to free: skip the scan of the window every period
        }
        let n = scan.ranges.len();
        // How far each bin vouches for free space (-inf: not at all).
        let reach: Vec<f64> = scan
            .ranges
            .iter()
            .map(|&r| {
                if scan.is_hit(r) {
                    r as f64
                } else if r == f32::INFINITY {
                    scan.range_max as f64
                } else {
                    f64::NEG_INFINITY
                }
            })
            .collect();
        let far = reach.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if n == 0 || far <= clear_from {
            return Ok(0);
        }
        let (amin, inc) = (scan.angle_min as f64, scan.angle_increment as f64);
        let full_circle = n as f64 * inc >= std::f64::consts::TAU - 0.5 * inc;
        // The bin of a bearing relative to the scan frame, if the scan covers it.
        let bin = |b: f64| -> Option<usize> {
            let k = ((b - amin) / inc).round();
            if full_circle {
                Some(k.rem_euclid(n as f64) as usize)
            } else if (0.0..n as f64).contains(&k) {
                Some(k as usize)
            } else {
                None
            }
        };
        let s = robot.compose(sensor);
        let res = self.resolution;
        let half_diag = res * std::f64::consts::FRAC_1_SQRT_2;
        let (gx, gy) = self.world_to_grid(s.x, s.y);
        let m = (far / res).ceil() + 1.0;
        let clip = |v: f64, hi: usize| v.clamp(0.0, hi as f64 - 1.0) as usize;
        let (c0, c1) = (clip(gx - m, self.width), clip(gx + m, self.width));
        let (r0, r1) = (clip(gy - m, self.height), clip(gy + m, self.height));
        let mut freed = 0;
        for row in r0..=r1 {
            for col in c0..=c1 {
                let i = row * self.width + col;
                if (low && !self.low_layer[i]) || (!low && self.static_layer[i] == FREE_SPACE) {
                    continue;
                }
                let (cx, cy) = self.cell_to_world(col, row);
                let d = (cx - s.x).hypot(cy - s.y);
                let grown = half_diag + margin;
                let (near, beyond) = (d - half_diag, d + grown);
                if near < clear_from || beyond > far || grown >= d {
                    continue;
                }
                // The grown cell's bearings, relative to the scan frame: centre ± asin(grown/d).
                let centre = normalize_angle((cy - s.y).atan2(cx - s.x) - s.theta);
                let spread = (grown / d).asin();
                let (Some(k0), Some(k1)) = (bin(centre - spread), bin(centre + spread)) else {
                    continue;
                };
                let bins = if k0 <= k1 {
                    k1 - k0 + 1
                } else {
                    k1 + n - k0 + 1 // across the seam
                };
                if (0..bins).all(|j| reach[(k0 + j) % n] >= beyond) {
                    freed += usize::from(if low {
                        self.free_low(col, row)
                    } else {
                        self.free_static(col, row)
                    });
                }
            }
        }
        self.inflate_dirty();
        Ok(freed)
    }

    /// Clears the obstacle layer along the ray from grid point 0 to 1; stops at the map edge.
    fn clear_ray(&mut self, gx0: f64, gy0: f64, gx1: f64, gy1: f64, skip_last: bool, bit: u8) {
        let ray = Ray::new(
            gx0.floor() as i64,
            gy0.floor() as i64,
            gx1.floor() as i64,
            gy1.floor() as i64,
            !skip_last,
        );
        let (sx, sy) = (ray.sx, ray.sy);
        let (w, h) = (self.width as i64, self.height as i64);
        for (x, y) in ray {
            if x >= 0 && y >= 0 && x < w && y < h {
                self.set_obstacle(x as usize, y as usize, bit, false);
            } else if (sx > 0 && x >= w)
                || (sx < 0 && x < 0)
                || (sy > 0 && y >= h)
                || (sy < 0 && y < 0)
            {
                break; // left the map moving away from it
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn room() -> OccupancyMap {
        let mut m = OccupancyMap::new(60, 40, 0.05, Pose2::IDENTITY).expect("map");
        m.data.iter_mut().for_each(|v| *v = 0.0);
        m.data[20 * 60 + 30] = 1.0; // one obstacle cell at (1.525, 1.025)
        m
    }

    #[test]
    fn inflation_follows_costmap_2d_values() {
        let cm = Costmap::from_map(&room(), CostmapConfig::default()).expect("costmap");
        assert_eq!(cm.cost(30, 20), LETHAL_OBSTACLE);
        assert_eq!(
            cm.cost(33, 20),
            INSCRIBED_INFLATED_OBSTACLE,
            "0.15 m < robot_radius"
        );
        assert_eq!(
            cm.cost(36, 20),
            INSCRIBED_INFLATED_OBSTACLE,
            "0.30 m = robot_radius"
        );
        let c40 = cm.cost(40, 20); // 0.5 m: 252·exp(−10·0.2) = 34
        assert_eq!(c40, 34);
        assert!(cm.cost(37, 20) > c40 && cm.cost(37, 20) < INSCRIBED_INFLATED_OBSTACLE);
        assert_eq!(cm.cost(42, 20), FREE_SPACE, "0.6 m > inflation_radius");
    }

    #[test]
    fn windowed_inflation_equals_full_inflation() {
        let mut m = OccupancyMap::new(400, 300, 0.05, Pose2::new(-1.0, 0.5, 0.0)).expect("map");
        m.data
            .iter_mut()
            .enumerate()
            .for_each(|(i, v)| *v = if i % 997 == 0 { 1.0 } else { 0.0 });
        let mut cm = Costmap::from_map(&m, CostmapConfig::default()).expect("costmap");
        let ranges: Vec<f32> = (0..90)
            .map(|i| 0.4 + ((i * 37) % 23) as f32 * 0.1)
            .collect();
        let scan = LaserScan {
            stamp: 0.0,
            angle_min: -3.1,
            angle_increment: 0.069,
            range_min: 0.05,
            range_max: 5.0,
            ranges,
        };
        for k in 0..6 {
            let robot = Pose2::new(0.5 + 0.6 * k as f64, 1.5 + 0.3 * k as f64, 0.4 * k as f64);
            cm.update_obstacles(&scan, &robot, &Pose2::IDENTITY)
                .expect("update");
            let windowed = cm.master.clone();
            cm.inflate();
            assert_eq!(windowed, cm.master, "update {k}");
        }
        assert_eq!(cm.windowed_runs, 6, "the windowed path ran");
    }

    /// One beam along +x (range_max 10 m).
    fn beam(r: f32) -> LaserScan {
        LaserScan {
            stamp: 0.0,
            angle_min: 0.0,
            angle_increment: 0.1,
            range_min: 0.05,
            range_max: 10.0,
            ranges: vec![r],
        }
    }

    /// A low box seen only by a camera band (source 1): the LiDAR's rays (source 0) pass
    /// over it and must not clear it; the camera's own free-space ray does.
    #[test]
    fn a_source_clears_only_its_own_marks() {
        let mut cm = Costmap::from_map(&room(), CostmapConfig::default()).expect("costmap");
        let robot = Pose2::new(0.5, 0.3, 0.0);
        let id = Pose2::IDENTITY;
        cm.update_obstacles_from(1, &beam(1.0), &robot, &id, 0.0)
            .expect("camera");
        assert_eq!(cm.cost_at(1.5, 0.3), Some(LETHAL_OBSTACLE));
        // Nearer than the camera's blind range: its rays do not clear there.
        cm.update_obstacles_from(1, &beam(f32::INFINITY), &robot, &id, 1.2)
            .expect("camera");
        assert_eq!(cm.cost_at(1.5, 0.3), Some(LETHAL_OBSTACLE), "blind");
        cm.update_obstacles(&beam(2.0), &robot, &id).expect("lidar");
        assert_eq!(cm.cost_at(1.5, 0.3), Some(LETHAL_OBSTACLE), "kept");
        assert_eq!(cm.cost_at(2.5, 0.3), Some(LETHAL_OBSTACLE), "lidar hit");
        cm.update_obstacles_from(1, &beam(f32::INFINITY), &robot, &id, 0.5)
            .expect("camera");
        assert_eq!(
            cm.cost_at(1.5, 0.3),
            Some(FREE_SPACE),
            "the camera clears its own"
        );
        assert_eq!(
            cm.cost_at(2.5, 0.3),
            Some(LETHAL_OBSTACLE),
            "not the lidar's"
        );
        let e = cm.update_obstacles_from(8, &beam(1.0), &robot, &id, 0.0);
        assert!(e
            .expect_err("an unknown source index")
            .to_string()
            .contains("source"));
    }

    #[test]
    fn scan_marks_and_clears() {
        let mut cm = Costmap::from_map(&room(), CostmapConfig::default()).expect("costmap");
        let scan = LaserScan {
            stamp: 0.0,
            angle_min: 0.0,
            angle_increment: 0.1,
            range_min: 0.05,
            range_max: 10.0,
            ranges: vec![1.0],
        };
        let robot = Pose2::new(0.5, 0.3, 0.0);
        cm.update_obstacles(&scan, &robot, &Pose2::IDENTITY)
            .expect("update");
        assert_eq!(cm.cost_at(1.5, 0.3), Some(LETHAL_OBSTACLE));
        assert_eq!(cm.cost_at(1.4, 0.3), Some(INSCRIBED_INFLATED_OBSTACLE));
        // The obstacle moves away: the next, longer ray passes through its cell and clears it.
        let far = LaserScan {
            ranges: vec![2.0],
            ..scan.clone()
        };
        cm.update_obstacles(&far, &robot, &Pose2::IDENTITY)
            .expect("update");
        assert_eq!(cm.cost_at(1.5, 0.3), Some(FREE_SPACE));
        assert_eq!(cm.cost_at(2.5, 0.3), Some(LETHAL_OBSTACLE));
        // Static obstacles survive clearing rays.
        let through = LaserScan {
            ranges: vec![f32::INFINITY],
            ..scan
        };
        cm.update_obstacles(&through, &Pose2::new(0.5, 1.025, 0.0), &Pose2::IDENTITY)
            .expect("update");
        assert_eq!(cm.cost(30, 20), LETHAL_OBSTACLE);
        cm.mark_points(&[(0.5, 1.8)]);
        assert_eq!(cm.cost_at(0.5, 1.8), Some(LETHAL_OBSTACLE));
        cm.clear_obstacles();
        assert_eq!(cm.cost(30, 20), LETHAL_OBSTACLE);
        assert_eq!(cm.cost_at(2.5, 0.3), Some(FREE_SPACE));
        assert_eq!(cm.cost_at(0.5, 1.8), Some(FREE_SPACE));
    }

    /// A 360° scan (0.5° bins) whose every bin reads `r`.
    /// The near-field memory: a source's marks that its rays cannot clear go once it has
    /// not renewed them for `max_age`; renewed marks and other sources' marks stay.
    #[test]
    fn expire_forgets_only_a_sources_marks_it_has_not_renewed() {
        let mut cm = Costmap::from_map(&room(), CostmapConfig::default()).expect("costmap");
        let beam = |r: f32, a: f32| LaserScan {
            stamp: 0.0,
            angle_min: a,
            angle_increment: 0.1,
            range_min: 0.05,
            range_max: 10.0,
            ranges: vec![r],
        };
        let robot = Pose2::new(0.5, 0.3, 0.0);
        let id = Pose2::IDENTITY;
        assert_eq!(
            cm.expire(2, 1.0).expect("no clock"),
            0,
            "no clock: nothing expires"
        );
        cm.set_clock(10.0).expect("clock");
        cm.update_obstacles_from(2, &beam(1.0, 0.0), &robot, &id, 1.3)
            .expect("camera, ahead");
        cm.update_obstacles_from(2, &beam(0.8, 1.2), &robot, &id, 1.3)
            .expect("camera, to the left");
        cm.update_obstacles_from(0, &beam(2.0, 0.0), &robot, &id, 0.0)
            .expect("lidar");
        let left = (0.5 + 0.8 * 1.2f64.cos(), 0.3 + 0.8 * 1.2f64.sin());
        cm.set_clock(12.0).expect("clock");
        // Only the mark ahead is seen again; its ray and the one to the left clear only
        // beyond 1.3 m, so neither erases the near marks.
        cm.update_obstacles_from(2, &beam(1.0, 0.0), &robot, &id, 1.3)
            .expect("camera, ahead again");
        cm.update_obstacles_from(2, &beam(f32::INFINITY, 1.2), &robot, &id, 1.3)
            .expect("camera, nothing to the left");
        assert_eq!(cm.cost_at(left.0, left.1), Some(LETHAL_OBSTACLE), "kept");
        assert_eq!(
            cm.expire(2, 3.0).expect("expire"),
            0,
            "all younger than 3 s"
        );
        cm.set_clock(14.5).expect("clock");
        assert_eq!(
            cm.expire(2, 3.0).expect("expire"),
            1,
            "the left mark is 4.5 s old"
        );
        assert_eq!(cm.cost_at(left.0, left.1), Some(FREE_SPACE), "forgotten");
        assert_eq!(
            cm.cost_at(1.5, 0.3),
            Some(LETHAL_OBSTACLE),
            "renewed at 12 s"
        );
        cm.set_clock(30.0).expect("clock");
        assert_eq!(cm.expire(2, 3.0).expect("expire"), 1);
        assert_eq!(
            cm.cost_at(2.5, 0.3),
            Some(LETHAL_OBSTACLE),
            "the lidar's stays"
        );
        assert!(cm.expire(8, 1.0).is_err());
        assert!(cm.expire(2, f64::NAN).is_err());
        assert!(cm.set_clock(f64::INFINITY).is_err());
    }

    /// A saved low layer (a lamp base under the mapping band): lethal and inflated; kept by
    /// a clear-costmap, by static clearing and by every source's rays; freed by
    /// `clear_low` where its scan vouches for the whole cell grown by the margin.
    #[test]
    fn the_low_layer_is_kept_but_where_the_low_band_sees_the_floor_free() {
        let mut cm = Costmap::from_map(&room(), CostmapConfig::default()).expect("costmap");
        // The low map on other cells (2.5 cm, shifted): its occupied cell centre (1.5125,
        // 0.3125) falls in the costmap's cell (30, 6); a cell under the threshold does not.
        let mut low = OccupancyMap::new(100, 40, 0.025, Pose2::new(0.0, 0.3, 0.0)).expect("low");
        low.data.iter_mut().for_each(|v| *v = 0.0);
        low.data[60] = 1.0;
        low.data[90] = 0.5;
        assert_eq!(cm.set_low_layer(&low).expect("low layer"), 1);
        assert_eq!(cm.cost(30, 6), LETHAL_OBSTACLE);
        assert_eq!(cm.cost_at(1.525, 0.475), Some(INSCRIBED_INFLATED_OBSTACLE));
        assert_eq!(
            cm.cost_at(2.275, 0.325),
            Some(FREE_SPACE),
            "under the threshold"
        );
        let robot = Pose2::new(0.5, 0.325, 0.0);
        let id = Pose2::IDENTITY;
        cm.clear_obstacles();
        for source in 0..3 {
            cm.update_obstacles_from(source, &beam(f32::INFINITY), &robot, &id, 0.0)
                .expect("rays");
        }
        cm.clear_static(&ring(f32::INFINITY, 10.0), &robot, &id, 0.0, 0.0)
            .expect("static clearing");
        assert_eq!(cm.cost(30, 6), LETHAL_OBSTACLE, "kept");
        // A return in front of the cell: the scan does not see it.
        assert_eq!(
            cm.clear_low(&ring(1.1, 10.0), &robot, &id, 0.0, 0.05)
                .expect("low clearing"),
            0
        );
        // Nearer than clear_from the low band vouches for nothing.
        assert_eq!(
            cm.clear_low(&ring(f32::INFINITY, 10.0), &robot, &id, 1.2, 0.0)
                .expect("blind"),
            0
        );
        assert_eq!(cm.cost(30, 6), LETHAL_OBSTACLE);
        assert_eq!(
            cm.clear_low(&ring(f32::INFINITY, 10.0), &robot, &id, 0.5, 0.05)
                .expect("low clearing"),
            1
        );
        assert_eq!(cm.cost(30, 6), FREE_SPACE, "freed");
        let windowed = cm.master.clone();
        cm.inflate();
        assert_eq!(windowed, cm.master, "the window re-inflated what changed");
        low.resolution = 0.0;
        assert!(cm.set_low_layer(&low).is_err());
    }

    #[test]
    fn nearest_lethal_finds_the_nearest_cell_centre_within_reach() {
        let cm = Costmap::from_map(&room(), CostmapConfig::default()).expect("costmap");
        // The obstacle cell's centre is (1.525, 1.025).
        let d = cm.nearest_lethal(1.525, 0.725, 0.5).expect("within");
        assert!((d - 0.3).abs() < 1e-9, "{d}");
        assert_eq!(cm.nearest_lethal(1.525, 0.725, 0.29), None);
        assert_eq!(cm.nearest_lethal(-5.0, -5.0, 1.0), None, "off the map");
        assert_eq!(cm.nearest_lethal(f64::NAN, 0.0, 1.0), None);
    }

    fn ring(r: f32, range_max: f32) -> LaserScan {
        LaserScan {
            stamp: 0.0,
            angle_min: -std::f32::consts::PI,
            angle_increment: std::f32::consts::PI / 360.0,
            range_min: 0.05,
            range_max,
            ranges: vec![r; 720],
        }
    }

    #[test]
    fn static_clearing_frees_only_whole_cells_clear_of_the_returns_by_the_margin() {
        // A row of static cells at y = 1.025 from x = 0.5 to 2.5 (a ghost of something that
        // stood there while the map was built), seen along the row from x = 0.
        let mut m = room();
        m.data[20 * 60 + 30] = 0.0;
        for col in 10..50 {
            m.data[20 * 60 + col] = 1.0;
        }
        let mut cm = Costmap::from_map(&m, CostmapConfig::default()).expect("costmap");
        let robot = Pose2::new(0.0, 1.025, 0.0);
        let id = Pose2::IDENTITY;
        let freed = cm.clear_static(&ring(2.0, 10.0), &robot, &id, 1.0, 0.3);
        // Whole cells from 1.0 m out whose far side + 0.3 m stays within 2.0 m: centres
        // 1.075 ... 1.625, cells 21..=32.
        assert_eq!(freed.expect("clear"), 12);
        for col in 10..50 {
            let x = (col as f64 + 0.5) * 0.05;
            let c = cm.cost(col, 20);
            let free = (21..=32).contains(&col);
            assert_eq!(c == LETHAL_OBSTACLE, !free, "x = {x:.3}: cost {c}");
        }
        // Re-inflated: the freed cells take the cost of their distance to cells 20 and 33.
        assert_eq!(
            cm.cost(26, 20),
            INSCRIBED_INFLATED_OBSTACLE,
            "0.30 m from both"
        );
        assert!(
            cm.cost(26, 22) < INSCRIBED_INFLATED_OBSTACLE,
            "0.32 m from cell (26, 20)"
        );
        // No view (NaN) frees nothing; a no-return bin vouches to range_max.
        let none = cm.clear_static(&ring(f32::NAN, 10.0), &robot, &id, 0.0, 0.0);
        assert_eq!(none.expect("clear"), 0);
        // Whole cells whose far side + 0.33 m stays within 2.3 m: the rest of 10..=38.
        let freed = cm.clear_static(&ring(f32::INFINITY, 2.3), &robot, &id, 0.0, 0.33);
        assert_eq!(freed.expect("clear"), 17);
        assert_eq!(cm.cost(39, 20), LETHAL_OBSTACLE);
        // One return beside the row keeps what lies near it or behind it: a bin 1° off the
        // row sees something at 2.4 m (4 cm aside). With a margin of 0.1 m the cells up to
        // 2.25 m go; those whose grown cell reaches past 2.4 m within that bin stay.
        let mut pole = ring(f32::INFINITY, 10.0);
        pole.ranges[360 + 2] = 2.4;
        let freed = cm.clear_static(&pole, &robot, &id, 0.0, 0.1);
        assert_eq!(freed.expect("clear"), 6, "cells 39..=44");
        for col in 45..50 {
            assert_eq!(
                cm.cost(col, 20),
                LETHAL_OBSTACLE,
                "col {col}, near the pole"
            );
        }
        // The obstacle layer is another matter: a scan mark survives static clearing.
        cm.mark_points(&[(2.3, 1.025)]);
        cm.clear_static(&ring(f32::INFINITY, 10.0), &robot, &id, 0.0, 0.0)
            .expect("clear");
        assert_eq!(cm.cost_at(2.3, 1.025), Some(LETHAL_OBSTACLE));
        let e = cm.clear_static(&ring(2.0, 10.0), &robot, &id, -1.0, 0.0);
        assert!(e.expect_err("negative").to_string().contains("clear_from"));
    }

    #[test]
    fn static_clearing_never_frees_a_wall_that_its_rays_graze() {
        // A wall's cells (row 20: y 1.00..1.05, x 1..2.5) whose top surface is at y = 1.04;
        // the sensor 5 mm above it, in the same row of cells, looks along it: the bins just
        // below the horizontal hit the top, those above see nothing. A ray along y = 1.045
        // crosses every cell of the row without a return, but each cell's lower part lies
        // in bins that stop short of it.
        let mut m = room();
        m.data[20 * 60 + 30] = 0.0;
        for col in 20..50 {
            m.data[20 * 60 + col] = 1.0;
        }
        let mut cm = Costmap::from_map(&m, CostmapConfig::default()).expect("costmap");
        let inc = std::f32::consts::PI / 360.0;
        let ranges = (0..720)
            .map(|i| {
                let a = -std::f32::consts::PI + inc * i as f32;
                let (dx, dy) = (a.cos(), a.sin());
                // The wall [1, 2.5] x [1.0, 1.04], 5 mm below: a falling ray enters through
                // the west face or the top.
                if dx <= 0.0 || dy >= 0.0 {
                    return f32::INFINITY;
                }
                let y_west = 1.045 + dy / dx;
                if (1.0..=1.04).contains(&y_west) {
                    return 1.0 / dx;
                }
                let t = 0.005 / -dy;
                if (1.0..=2.5).contains(&(t * dx)) {
                    t
                } else {
                    f32::INFINITY
                }
            })
            .collect();
        let scan = LaserScan {
            stamp: 0.0,
            angle_min: -std::f32::consts::PI,
            angle_increment: inc,
            range_min: 0.05,
            range_max: 4.0,
            ranges,
        };
        let robot = Pose2::new(0.0, 1.045, 0.0);
        let freed = cm.clear_static(&scan, &robot, &Pose2::IDENTITY, 0.5, 0.1);
        assert_eq!(freed.expect("clear"), 0);
        for col in 20..50 {
            assert_eq!(cm.cost(col, 20), LETHAL_OBSTACLE, "col {col}");
        }
    }
}
