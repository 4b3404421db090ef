//! Occupancy grids: the SLAM's copy-on-write per-particle grid, and the plain
//! [`OccupancyMap`] that is saved, loaded, localized on and planned on.

mod map;

pub use map::OccupancyMap;
