//! What a top view of the world needs: every part's outline in `map` with its band, plus the
//! route. The PNG itself is drawn by `egm world` (python/egm_py/cli_sim.py, matplotlib).

use crate::world::World;
use serde::{Deserialize, Serialize};

/// One part as seen from above.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FootprintView {
    pub object: String,
    pub kind: String,
    pub part: String,
    pub z_min: f64,
    pub z_max: f64,
    /// Outline vertices in `map` (circles as 24-gons).
    pub outline: Vec<[f64; 2]>,
    /// Whether the object walks along a path (drawn at its current place).
    pub moving: bool,
    /// When the object appears (None: from the start).
    pub appear_at: Option<f64>,
    /// Whether it collides with the robot's body.
    pub solid: bool,
}

impl World {
    /// All parts, current poses, lowest band first (so that tops are drawn over legs' tops).
    pub fn footprints(&mut self) -> Vec<FootprintView> {
        let names = self.part_names();
        let flags = self.part_flags();
        let h = self.config().robot.height;
        let geoms = self.geoms().to_vec();
        let mut out: Vec<FootprintView> = geoms
            .iter()
            .zip(names)
            .zip(flags)
            .map(
                |((g, (object, kind, part)), (moving, appear_at))| FootprintView {
                    object,
                    kind,
                    part,
                    z_min: g.z_min,
                    z_max: g.z_max,
                    outline: g.outline(),
                    moving,
                    appear_at,
                    solid: g.band_overlaps(0.0, h),
                },
            )
            .collect();
        out.sort_by(|a, b| a.z_max.total_cmp(&b.z_max));
        out
    }
}
