//! Where a grid lies in the `map` frame: its size, its cell edge and the pose of its
//! lower-left corner (which may be rotated, as map_server's `origin` yaw allows). One type
//! for the saved map, the costmap and the likelihood field, so every world ↔ cell
//! conversion honours the origin's yaw the same way.

use crate::error::{EgmError, Result};
use crate::geometry::Pose2;

/// The shape and placement of a row-major grid: cell (col, row) is `data[row * width + col]`,
/// cell (0, 0) is the lower-left one and `origin` is the pose of its lower-left corner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridGeometry {
    pub width: usize,
    pub height: usize,
    /// Cell edge (m).
    pub resolution: f64,
    pub origin: Pose2,
    // map → grid rotation and scale, cached for the per-point lookups.
    cos_o: f64,
    sin_o: f64,
    inv_res: f64,
}

impl GridGeometry {
    /// The most cells a grid may have (1 GiB of f32): a map file, a world raster or a
    /// costmap beyond it is refused with its estimate before anything is allocated.
    pub const MAX_CELLS: usize = 1 << 28;

    /// Checks the resolution, the size (at least one cell, at most [`Self::MAX_CELLS`]) and
    /// the origin; the error names the bad one.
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
        let (sin_o, cos_o) = origin.theta.sin_cos();
        Ok(GridGeometry {
            width,
            height,
            resolution,
            origin,
            cos_o,
            sin_o,
            inv_res: 1.0 / resolution,
        })
    }

    pub fn cells(&self) -> usize {
        self.width * self.height
    }

    /// A per-cell array of `len` values fits this grid; the error names `what`.
    pub fn check_len(&self, what: &str, len: usize) -> Result<()> {
        if len == self.cells() {
            Ok(())
        } else {
            Err(EgmError::ShapeMismatch {
                what: what.into(),
                expected: self.cells(),
                got: len,
            })
        }
    }

    /// Continuous grid coordinates (in cells, from the lower-left corner) of a map point.
    #[inline]
    pub fn world_to_grid(&self, x: f64, y: f64) -> (f64, f64) {
        let dx = x - self.origin.x;
        let dy = y - self.origin.y;
        (
            (self.cos_o * dx + self.sin_o * dy) * self.inv_res,
            (-self.sin_o * dx + self.cos_o * dy) * self.inv_res,
        )
    }

    /// The cell holding the map point (x, y), if inside.
    #[inline]
    pub fn world_to_cell(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let (gx, gy) = self.world_to_grid(x, y);
        if gx >= 0.0 && gy >= 0.0 && gx < self.width as f64 && gy < self.height as f64 {
            Some((gx as usize, gy as usize))
        } else {
            None
        }
    }

    /// Row-major index of the cell holding the map point (x, y), if inside.
    #[inline]
    pub fn index(&self, x: f64, y: f64) -> Option<usize> {
        self.world_to_cell(x, y).map(|(c, r)| r * self.width + c)
    }

    /// The map point at the centre of cell (col, row).
    #[inline]
    pub fn cell_to_world(&self, col: usize, row: usize) -> (f64, f64) {
        self.origin.transform_point(
            (col as f64 + 0.5) * self.resolution,
            (row as f64 + 0.5) * self.resolution,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_centres_round_trip_under_a_rotated_origin() {
        let g = GridGeometry::new(40, 30, 0.05, Pose2::new(1.0, -2.0, 0.7)).expect("valid");
        for (c, r) in [(0, 0), (39, 0), (0, 29), (17, 11), (39, 29)] {
            let (x, y) = g.cell_to_world(c, r);
            assert_eq!(g.world_to_cell(x, y), Some((c, r)));
            assert_eq!(g.index(x, y), Some(r * 40 + c));
        }
        // Just outside each edge.
        let (x, y) = g.origin.transform_point(-0.001, 0.5);
        assert_eq!(g.world_to_cell(x, y), None);
        let (x, y) = g.origin.transform_point(2.001, 0.5);
        assert_eq!(g.world_to_cell(x, y), None);
    }

    #[test]
    fn bad_shapes_are_refused_by_name() {
        let o = Pose2::IDENTITY;
        let msg = |r: Result<GridGeometry>| r.expect_err("must be refused").to_string();
        assert!(msg(GridGeometry::new(10, 10, 0.0, o)).contains("resolution"));
        assert!(msg(GridGeometry::new(0, 10, 0.05, o)).contains("width x height"));
        assert!(msg(GridGeometry::new(1 << 20, 1 << 20, 0.05, o)).contains("MiB"));
        let nan = Pose2::new(f64::NAN, 0.0, 0.0);
        assert!(msg(GridGeometry::new(10, 10, 0.05, nan)).contains("origin"));
        let g = GridGeometry::new(4, 3, 0.05, o).expect("valid");
        assert!(g.check_len("map.data", 12).is_ok());
        let e = g
            .check_len("map.data", 11)
            .expect_err("must be refused")
            .to_string();
        assert!(e.contains("expected 12, got 11"), "{e}");
    }
}
