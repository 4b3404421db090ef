//! What a camera saw near the robot and can no longer see, kept in the odometry frame for
//! the local planner's clearance check.
//!
//! A camera looking down from the body (1.0 m high, tilted 20° down) loses the lower part
//! of a thing as the robot comes near: a coffee table's top leaves the view at about 0.6 m,
//! a lamp's base at 1.3 m. The costmap remembers those marks in the map frame, where they
//! move with every localization correction (0.2 m with cameras only); DWA's raw-point check
//! reads only this period's scan. This memory keeps the returns in `odom`, where seconds of
//! driving drift by millimetres, and hands them to DWA beside the scan's.
//!
//! A remembered cell is forgotten when the camera should see it and does not: the scan's
//! beam on its bearing reaches past it while the robot is at least as far from it as when
//! it was last seen (the distance at which the camera did see it). Nearer than that the
//! camera may simply be looking over it, so it is kept, while it lies within `reach` (at
//! most `memory` seconds after it was last seen). A person who walks away is therefore
//! forgotten at the next period; what the robot drives up to is kept. Bearings no camera
//! covers (NaN beams) do not clear.

use crate::check;
use crate::error::Result;
use crate::geometry::Pose2;
use crate::scan::LaserScan;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::f64::consts::TAU;

/// The near-field memory's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NearFieldConfig {
    /// How long (s) a cell is kept at most after it was last seen: a bound on the
    /// odometry's drift while the robot dwells beside a thing, not a forgetting of what
    /// moves (the camera's view does that, once the robot is as far from the cell as when
    /// it saw it); 60 s measured best of 4 s and 60 s (4 s let a lamp's base go while the
    /// robot still stood beside it). The navigator empties it with the costmap's clears
    /// (the clear-costmap recovery, the wait at an occupied goal), which are for ghosts.
    /// `None` = off, the default; the mission sets 60 s in phase 2 of the cameras-only setup,
    /// where AMCL's error exceeds the margins (docs/concepts.md).
    pub memory: Option<f64>,
    /// Only returns this near (m, from base_link) are kept (1.5): the cameras see the
    /// whole obstacle band from 1.3 m out, and DWA looks 1.24 m ahead at full speed.
    pub reach: f64,
    /// Cell size of the memory (m) (0.02): a return seen again lands in its old cell.
    pub resolution: f64,
    /// A beam that ends this much (m) beyond a cell sees past it (0.1, about the
    /// cameras' depth noise at 1.5 m plus a cell).
    pub see_through: f64,
}

impl Default for NearFieldConfig {
    fn default() -> Self {
        NearFieldConfig {
            memory: None,
            reach: 1.5,
            resolution: 0.02,
            see_through: 0.1,
        }
    }
}

impl NearFieldConfig {
    pub fn validate(&self) -> Result<()> {
        if let Some(m) = self.memory {
            check::non_negative("near_field.memory", m)?;
        }
        check::positive("near_field.reach", self.reach)?;
        check::positive("near_field.resolution", self.resolution)?;
        check::non_negative("near_field.see_through", self.see_through)?;
        Ok(())
    }
}

#[derive(Debug, Clone, Copy)]
struct Seen {
    /// When it was last seen (s).
    at: f64,
    /// Its distance from base_link then (m): from this far out the camera does see it.
    from: f64,
}

/// The memory of one camera scan stream (see the module's description).
#[derive(Debug, Clone)]
pub struct NearField {
    config: NearFieldConfig,
    cells: HashMap<(i32, i32), Seen>,
}

impl NearField {
    pub fn new(config: NearFieldConfig) -> Result<Self> {
        config.validate()?;
        Ok(NearField {
            config,
            cells: HashMap::new(),
        })
    }

    pub fn config(&self) -> &NearFieldConfig {
        &self.config
    }

    /// Cells remembered now.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    pub fn clear(&mut self) {
        self.cells.clear();
    }

    /// One period: `scan` (base_link) taken at `odom` (base_link in odom) at `now` (s).
    /// Forgets what the scan shows gone or what is too old or too far, then remembers the
    /// scan's returns within `reach`.
    pub fn update(&mut self, odom: &Pose2, scan: &LaserScan, now: f64) {
        let Some(memory) = self.config.memory else {
            self.cells.clear();
            return;
        };
        let c = &self.config;
        let to_base = odom.inverse();
        let (amin, inc) = (scan.angle_min as f64, scan.angle_increment as f64);
        self.cells.retain(|&key, seen| {
            if now - seen.at > memory {
                return false;
            }
            let (x, y) = centre(key, c.resolution);
            let (bx, by) = to_base.transform_point(x, y);
            let d = bx.hypot(by);
            if d > c.reach {
                return false;
            }
            if d < seen.from {
                return true; // nearer than it was seen from: the camera may look over it
            }
            let Some(r) = beam_at(scan, by.atan2(bx)) else {
                return true; // outside the scan's span
            };
            // NaN: no camera covers the bearing; a return short of it: hidden.
            !(r == f32::INFINITY || (r.is_finite() && r as f64 > d + c.see_through))
        });
        for (i, &r) in scan.ranges.iter().enumerate() {
            if !(scan.is_hit(r) && (r as f64) <= c.reach) {
                continue;
            }
            let a = amin + inc * i as f64;
            let (bx, by) = (r as f64 * a.cos(), r as f64 * a.sin());
            let (x, y) = odom.transform_point(bx, by);
            let key = (
                (x / c.resolution).floor() as i32,
                (y / c.resolution).floor() as i32,
            );
            let (cx, cy) = centre(key, c.resolution);
            let (ux, uy) = to_base.transform_point(cx, cy);
            self.cells.insert(
                key,
                Seen {
                    at: now,
                    from: ux.hypot(uy),
                },
            );
        }
    }

    /// The remembered cells not seen at `now` (those are in the scan already), as points
    /// in the frame of `pose` = base_link in map, given `odom` = base_link in odom at the
    /// same instant; appended to `out`.
    pub fn points_in(&self, pose: &Pose2, odom: &Pose2, now: f64, out: &mut Vec<(f64, f64)>) {
        let odom_to_map = pose.compose(&odom.inverse());
        for (&key, seen) in &self.cells {
            if seen.at < now {
                let (x, y) = centre(key, self.config.resolution);
                out.push(odom_to_map.transform_point(x, y));
            }
        }
    }
}

/// The centre of cell `(i, j)` of a `resolution` grid (odom frame).
fn centre((i, j): (i32, i32), resolution: f64) -> (f64, f64) {
    ((i as f64 + 0.5) * resolution, (j as f64 + 0.5) * resolution)
}

/// The range of `scan`'s beam nearest `bearing` (rad, in the scan's frame); `None` outside
/// its span (a 360° scan wraps).
fn beam_at(scan: &LaserScan, bearing: f64) -> Option<f32> {
    let n = scan.ranges.len();
    let inc = scan.angle_increment as f64;
    let rel = (bearing - scan.angle_min as f64).rem_euclid(TAU);
    let mut k = (rel / inc).round() as usize;
    if k >= n && n as f64 * inc >= TAU - 1e-6 {
        k %= n;
    }
    scan.ranges.get(k).copied()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const N: usize = 360;

    /// A 360° scan seeing nothing (+inf), with the given (bearing, range) returns.
    fn scan(returns: &[(f64, f32)]) -> LaserScan {
        let inc = 2.0 * PI / N as f64;
        let mut ranges = vec![f32::INFINITY; N];
        for &(b, r) in returns {
            ranges[((b + PI) / inc).round() as usize % N] = r;
        }
        LaserScan {
            stamp: 0.0,
            angle_min: -PI as f32,
            angle_increment: inc as f32,
            range_min: 0.05,
            range_max: 4.5,
            ranges,
        }
    }

    fn memory() -> NearField {
        NearField::new(NearFieldConfig {
            memory: Some(60.0),
            ..NearFieldConfig::default()
        })
        .expect("config")
    }

    fn points(m: &NearField, pose: &Pose2, odom: &Pose2, now: f64) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        m.points_in(pose, odom, now, &mut out);
        out
    }

    #[test]
    fn what_the_robot_drives_up_to_is_kept_where_odometry_puts_it() {
        // A table edge at x = 2 in odom; the camera sees it until the robot is 0.6 m away.
        let mut m = memory();
        let mut t = 0.0;
        for k in 0..30 {
            let x = 0.8 + 0.025 * k as f64;
            let odom = Pose2::new(x, 0.0, 0.0);
            let d = 2.0 - x;
            let seen = if d >= 0.6 {
                vec![(0.0, d as f32)]
            } else {
                vec![]
            };
            m.update(&odom, &scan(&seen), t);
            t += 0.05;
        }
        // The robot is at 1.525 (0.475 m from the edge) and has not seen it for 0.3 s.
        assert!(!m.is_empty());
        // The estimate is 0.2 m off in y (an AMCL error): the remembered edge is where the
        // odometry puts it relative to the robot, 0.475 m straight ahead of the estimate.
        let odom = Pose2::new(0.8 + 0.025 * 29.0, 0.0, 0.0);
        let pose = Pose2::new(odom.x, 0.2, 0.0);
        let pts = points(&m, &pose, &odom, t);
        let ahead = pts
            .iter()
            .map(|&(x, y)| (x - pose.x).hypot(y - pose.y))
            .fold(f64::INFINITY, f64::min);
        assert!(
            (ahead - 0.475).abs() < 0.03,
            "nearest remembered point {ahead} m"
        );
        assert!(pts.iter().all(|p| (p.1 - 0.2).abs() < 0.03), "{pts:?}");
        // ... until it is older than the memory.
        let odom = Pose2::new(1.525, 0.0, 0.0);
        m.update(&odom, &scan(&[]), t + 60.0);
        assert!(m.is_empty());
    }

    #[test]
    fn what_the_camera_sees_gone_is_forgotten() {
        // A person 1.0 m to the left; the next scan sees past the place from as far.
        let mut m = memory();
        let odom = Pose2::new(3.0, 1.0, 0.5);
        m.update(&odom, &scan(&[(PI / 2.0, 1.0)]), 0.0);
        assert_eq!(m.len(), 1);
        m.update(&odom, &scan(&[(PI / 2.0, 2.5)]), 0.05);
        assert!(m.is_empty(), "the beam reaches past it");
        // A return in front of it hides it, no beam on its bearing (NaN) tells nothing.
        m.update(&odom, &scan(&[(PI / 2.0, 1.0)]), 0.1);
        m.update(&odom, &scan(&[(PI / 2.0, 0.7)]), 0.15);
        assert_eq!(m.len(), 2, "hidden behind a nearer return (kept beside it)");
        m.update(&odom, &scan(&[(PI / 2.0, f32::NAN)]), 0.2);
        assert_eq!(m.len(), 2, "not covered");
        // The cell seen this period is in the scan already: only older ones are handed on
        // (the 0.7 m one is seen through now).
        m.update(&odom, &scan(&[(PI / 2.0, 1.0)]), 0.25);
        assert_eq!(m.len(), 1);
        assert!(points(&m, &odom, &odom, 0.25).is_empty());
        assert_eq!(points(&m, &odom, &odom, 0.3).len(), 1);
    }

    #[test]
    fn only_the_near_field_is_kept_and_off_keeps_nothing() {
        let mut m = memory();
        let odom = Pose2::IDENTITY;
        m.update(&odom, &scan(&[(0.0, 1.4), (1.0, 1.6)]), 0.0);
        assert_eq!(m.len(), 1, "1.6 m is beyond the reach");
        // The robot backs 0.2 m away, looking the other way (the scan sees nothing ahead
        // of it, but the point is now behind, at 1.6 m): beyond the reach, forgotten.
        m.update(&Pose2::new(-0.2, 0.0, PI), &scan(&[]), 0.05);
        assert!(m.is_empty());
        let mut off = NearField::new(NearFieldConfig {
            memory: None,
            ..NearFieldConfig::default()
        })
        .expect("config");
        off.update(&odom, &scan(&[(0.0, 1.0)]), 0.0);
        assert!(off.is_empty());
        for bad in [
            NearFieldConfig {
                memory: Some(-1.0),
                ..NearFieldConfig::default()
            },
            NearFieldConfig {
                resolution: 0.0,
                ..NearFieldConfig::default()
            },
            NearFieldConfig {
                reach: f64::NAN,
                ..NearFieldConfig::default()
            },
        ] {
            let e = NearField::new(bad).expect_err("bad config").to_string();
            assert!(e.contains("near_field."), "{e}");
        }
    }
}
