//! Occupancy grids: the SLAM's copy-on-write per-particle [`SlamGrid`], ray casting,
//! and the plain [`OccupancyMap`] that is saved, loaded, localized on and planned on.

mod map;
mod raycast;
mod slam_grid;

pub use map::OccupancyMap;
pub use raycast::for_each_cell_on_ray;
pub use slam_grid::{Cell, SlamGrid, TILE_CELLS, TILE_MARGIN};
