//! The true world's collision footprint at the robot's height as an [`OccupancyMap`]: what
//! navigation uses for the shortest collision-free path and the evaluation for ground truth.

use crate::footprint::Geom;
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
        let res = opts.resolution;
        let size = self.scenario().size;
        let width = ((size[0] + 2.0 * opts.margin) / res).ceil() as usize;
        let height = ((size[1] + 2.0 * opts.margin) / res).ceil() as usize;
        let origin = Pose2::new(-opts.margin, -opts.margin, 0.0);
        let mut map = OccupancyMap::new(width, height, res, origin)?;
        map.data.iter_mut().for_each(|c| *c = 0.0);
        let reach = opts.inflation + res / 2.0;
        for g in self.selected_footprints(opts)? {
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

impl World {
    /// For each point, the distance (m) to the nearest footprint that `opts` selects (the
    /// same parts as [`World::occupancy_map`]; its resolution, inflation and margin do not
    /// matter): 0 inside one, infinity when none is selected. The exact check for paths
    /// planned on a raster.
    pub fn clearance(&mut self, points: &[[f64; 2]], opts: &RasterOptions) -> Result<Vec<f64>> {
        if let Some(p) = points
            .iter()
            .find(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(EgmError::invalid(
                "point",
                format!("({}, {})", p[0], p[1]),
                "must be finite",
            ));
        }
        let geoms = self.selected_footprints(opts)?;
        Ok(points
            .iter()
            .map(|p| {
                geoms
                    .iter()
                    .map(|g| g.distance(p[0], p[1]))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect())
    }

    /// The footprints in `opts.band` (default: the robot's body), active or (with
    /// `include_pending`) still to appear, people only with `include_moving`.
    fn selected_footprints(&mut self, opts: &RasterOptions) -> Result<Vec<Geom>> {
        if let Some([lo, hi]) = opts.band {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(EgmError::invalid(
                    "band",
                    format!("[{lo}, {hi}]"),
                    "must be finite with z_min <= z_max",
                ));
            }
        }
        let [lo, hi] = opts.band.unwrap_or([0.0, self.config().robot.height]);
        let flags = self.part_flags();
        let geoms = self.geoms();
        Ok(geoms
            .iter()
            .zip(flags)
            .filter(|(g, (moving, appear))| {
                let pending = !g.active && appear.is_some();
                (g.active || pending && opts.include_pending)
                    && (!moving || opts.include_moving)
                    && g.band_overlaps(lo, hi)
            })
            .map(|(g, _)| *g)
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Scenario, SensorSetup, WorldConfig};
    use std::path::Path;

    const ONE_BOX: &str = r#"
name = "t"
size = [6.0, 4.0]
home = [1.0, 1.0, 0.0]
waypoints = [[5.0, 3.0]]

[[objects]]
type = "box"
name = "b"
pose = [3.0, 2.0, 0.0]
size = [1.0, 0.5]
height = 0.5
"#;

    fn world() -> World {
        let sc =
            Scenario::from_toml_str(ONE_BOX, Path::new("one_box.toml"), 0.27).expect("scenario");
        World::new(sc, SensorSetup::none(), WorldConfig::default(), 0).expect("world")
    }

    #[test]
    fn clearance_is_the_exact_distance_to_the_nearest_footprint() {
        let mut w = world();
        let opts = RasterOptions::default();
        // The box spans x 2.5..3.5, y 1.75..2.25; the room's walls lie outside 0..6 × 0..4.
        let d = w
            .clearance(&[[3.0, 2.0], [3.0, 2.75], [4.0, 2.25], [3.0, 3.5]], &opts)
            .expect("clearance");
        assert_eq!(d[0], 0.0, "inside the box");
        assert!(
            (d[1] - 0.5).abs() < 1e-9,
            "0.5 m above its top edge: {}",
            d[1]
        );
        assert!(
            (d[2] - 0.5).abs() < 1e-9,
            "0.5 m right of its corner: {}",
            d[2]
        );
        assert!(
            d[3] > 0.0 && d[3] <= 0.5 + 1e-9,
            "the wall at y = 4 or the box: {}",
            d[3]
        );
        // A band above the box leaves only the walls.
        let high = RasterOptions {
            band: Some([0.8, 0.9]),
            ..RasterOptions::default()
        };
        assert!(w.clearance(&[[3.0, 2.0]], &high).expect("clearance")[0] > 1.0);
        let e = w
            .clearance(&[[f64::NAN, 1.0]], &opts)
            .expect_err("NaN")
            .to_string();
        assert!(e.contains("point"), "{e}");
    }
}
