//! A finished occupancy map, as map_server and nav_msgs/OccupancyGrid know it.

use crate::error::{EgmError, Result};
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
    /// The most cells a map may have (1 GiB of f32): a map file, a world raster or a
    /// costmap beyond it is refused with its estimate before anything is allocated.
    pub const MAX_CELLS: usize = 1 << 28;

    pub fn new(width: usize, height: usize, resolution: f64, origin: Pose2) -> Result<Self> {
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(EgmError::invalid(
                "resolution",
                resolution,
                "must be finite and > 0",
            ));
        }
        let cells = width.saturating_mul(height);
        if cells > Self::MAX_CELLS {
            return Err(EgmError::invalid(
                "map size",
                format!("{width} x {height} cells at {resolution} m"),
                format!(
                    "needs about {:.0} MiB, beyond the bound of {} cells ({} MiB)",
                    cells as f64 * 4.0 / 1048576.0,
                    Self::MAX_CELLS,
                    (Self::MAX_CELLS * 4) >> 20
                ),
            ));
        }
        if width == 0 || height == 0 {
            return Err(EgmError::invalid(
                "width x height",
                format!("{width}x{height}"),
                "a map needs at least one cell",
            ));
        }
        if !origin.is_finite() {
            return Err(EgmError::invalid(
                "origin",
                format!("{origin:?}"),
                "must be finite",
            ));
        }
        Ok(OccupancyMap {
            width,
            height,
            resolution,
            origin,
            data: vec![Self::UNKNOWN; width * height],
        })
    }

    /// The cell holding the world point (x, y) in `map`, if inside.
    pub fn world_to_cell(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let local = Pose2::new(x, y, 0.0).relative_to(&self.origin);
        let c = (local.x / self.resolution).floor();
        let r = (local.y / self.resolution).floor();
        if c < 0.0 || r < 0.0 || c >= self.width as f64 || r >= self.height as f64 {
            return None;
        }
        Some((c as usize, r as usize))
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
