//! The true world's collision footprint at the robot's height as an [`OccupancyMap`]: what
//! navigation uses for the shortest collision-free path and the evaluation for ground truth.

use crate::world::World;
use egm_core::grid::OccupancyMap;
use egm_core::{EgmError, Pose2, Result};
use serde::{Deserialize, Serialize};

/// Which parts to rasterise, and how.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RasterOptions {
    /// Cell edge (m).
    pub resolution: f64,
    /// Extra distance around each footprint that is marked occupied (m); use the robot
    /// radius (+ clearance) for a configuration-space map.
    pub inflation: f64,
    /// Height band of interest; None = the robot's body [0, robot height].
    pub band: Option<[f64; 2]>,
    /// Include objects that have not appeared yet.
    pub include_pending: bool,
    /// Include walking people (at their current place).
    pub include_moving: bool,
    /// Free margin around the room (m).
    pub margin: f64,
}

impl Default for RasterOptions {
    fn default() -> Self {
        RasterOptions {
            resolution: 0.05,
            inflation: 0.0,
            band: None,
            include_pending: false,
            include_moving: false,
            margin: 0.5,
        }
    }
}

impl World {
    /// Cells whose centre lies within `inflation + resolution/2` of a selected footprint are
    /// occupied (1.0), all others free (0.0). Cell (0,0) is at (-margin, -margin).
    pub fn occupancy_map(&mut self, opts: &RasterOptions) -> Result<OccupancyMap> {
        if !(opts.inflation.is_finite() && opts.inflation >= 0.0) {
            return Err(EgmError::invalid(
                "inflation",
                opts.inflation,
                "must be >= 0",
            ));
        }
        if !(opts.margin.is_finite() && opts.margin >= 0.0) {
            return Err(EgmError::invalid("margin", opts.margin, "must be >= 0"));
        }
        if !(opts.resolution.is_finite() && opts.resolution >= 0.005) {
            return Err(EgmError::invalid(
                "resolution",
                opts.resolution,
                "must be >= 0.005 m",
            ));
        }
        if let Some([lo, hi]) = opts.band {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(EgmError::invalid(
                    "band",
                    format!("[{lo}, {hi}]"),
                    "must be finite with z_min <= z_max",
                ));
            }
        }
        let res = opts.resolution;
        let size = self.scenario().size;
        let width = ((size[0] + 2.0 * opts.margin) / res).ceil() as usize;
        let height = ((size[1] + 2.0 * opts.margin) / res).ceil() as usize;
        let origin = Pose2::new(-opts.margin, -opts.margin, 0.0);
        let mut map = OccupancyMap::new(width, height, res, origin)?;
        map.data.iter_mut().for_each(|c| *c = 0.0);
        let [lo, hi] = opts.band.unwrap_or([0.0, self.config().robot.height]);
        let flags = self.part_flags();
        let reach = opts.inflation + res / 2.0;
        let geoms = self.geoms().to_vec();
        for (g, (moving, appear)) in geoms.iter().zip(flags) {
            let pending = !g.active && appear.is_some();
            if !(g.active || pending && opts.include_pending) || (moving && !opts.include_moving) {
                continue;
            }
            if !g.band_overlaps(lo, hi) {
                continue;
            }
            let b = g.aabb();
            let c0 = (((b[0] - reach - origin.x) / res).floor().max(0.0)) as usize;
            let r0 = (((b[1] - reach - origin.y) / res).floor().max(0.0)) as usize;
            let c1 = ((((b[2] + reach - origin.x) / res).ceil()) as usize).min(width);
            let r1 = ((((b[3] + reach - origin.y) / res).ceil()) as usize).min(height);
            for r in r0..r1 {
                for c in c0..c1 {
                    let (x, y) = map.cell_to_world(c, r);
                    if g.distance(x, y) <= reach {
                        map.data[r * width + c] = 1.0;
                    }
                }
            }
        }
        Ok(map)
    }
}
