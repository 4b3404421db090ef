//! egm-core: the algorithms of egm, free of Python and of the simulator.
//!
//! Data flows `io`/sensors → [`fusion`] → [`slam`] (on [`grid`] with [`matching`])
//! → maps and trajectories that [`eval`] scores. See `DESIGN.md` in the shared folder.

pub mod check;
pub mod cpu_time;
pub mod error;
pub mod eval;
pub mod fusion;
pub mod geometry;
pub mod graph;
pub mod grid;
pub mod io;
pub mod localization;
pub mod matching;
pub mod overlay;
pub mod planning;
pub mod scan;
pub mod slam;
pub mod synthetic;

pub use error::{EgmError, Result};
pub use geometry::Pose2;
pub use scan::LaserScan;
