//! Occupancy grids: the SLAM's copy-on-write per-particle [`SlamGrid`], ray casting,
//! the plain [`OccupancyMap`] that is saved, loaded, localized on and planned on, the
//! [`GridGeometry`] every fixed grid shares, and the distance transform over a grid.

mod distance_transform;
mod geometry;
mod map;
mod probability_grid;
mod raycast;
mod slam_grid;

pub use distance_transform::DistanceTransform;
pub use geometry::GridGeometry;
pub use map::OccupancyMap;
pub use probability_grid::{CellModel, ProbabilityGrid};
pub use raycast::{clear_start, for_each_cell_on_ray, Ray};
pub use slam_grid::{Cell, SlamGrid, TILE_CELLS, TILE_MARGIN};
