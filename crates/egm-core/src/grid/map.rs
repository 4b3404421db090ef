//! A finished occupancy map, as map_server and nav_msgs/OccupancyGrid know it.

use super::GridGeometry;
use crate::error::Result;
use crate::geometry::Pose2;
use serde::{Deserialize, Serialize};

/// Cell (0, 0) is the lower-left cell; `origin` is the pose of its lower-left corner in `map`.
/// `data[row * width + col]` is the occupancy probability in [0, 1], or a negative value
/// (-1) for unknown.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OccupancyMap {
    pub width: usize,
    pub height: usize,
    /// Cell edge (m).
    pub resolution: f64,
    pub origin: Pose2,
    pub data: Vec<f32>,
}

impl OccupancyMap {
    pub const UNKNOWN: f32 = -1.0;
    /// The most cells a map may have: [`GridGeometry::MAX_CELLS`].
    pub const MAX_CELLS: usize = GridGeometry::MAX_CELLS;

    pub fn new(width: usize, height: usize, resolution: f64, origin: Pose2) -> Result<Self> {
        GridGeometry::new(width, height, resolution, origin)?;
        Ok(OccupancyMap {
            width,
            height,
            resolution,
            origin,
            data: vec![Self::UNKNOWN; width * height],
        })
    }

    /// Where the map lies, with its fields checked; the error names the bad one.
    pub fn geometry(&self) -> Result<GridGeometry> {
        GridGeometry::new(self.width, self.height, self.resolution, self.origin)
    }

    /// [`Self::geometry`], and `data` holds one value per cell.
    pub fn checked_geometry(&self) -> Result<GridGeometry> {
        let g = self.geometry()?;
        g.check_len("map.data", self.data.len())?;
        Ok(g)
    }

    /// The cell holding the world point (x, y) in `map`, if inside (`None` too for a map
    /// whose fields are invalid).
    pub fn world_to_cell(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        self.geometry().ok()?.world_to_cell(x, y)
    }

    /// The world point at the centre of cell (col, row).
    pub fn cell_to_world(&self, col: usize, row: usize) -> (f64, f64) {
        self.origin.transform_point(
            (col as f64 + 0.5) * self.resolution,
            (row as f64 + 0.5) * self.resolution,
        )
    }

    pub fn get(&self, col: usize, row: usize) -> f32 {
        self.data[row * self.width + col]
    }

    pub fn is_occupied(&self, col: usize, row: usize, occupied_thresh: f32) -> bool {
        self.get(col, row) >= occupied_thresh
    }
}
