//! The named views of one robot's sensors (issue 17): every LiDAR scan and camera cloud
//! becomes, per control period, the scans the navigation stack reads by name.
//!
//! ```text
//! LiDAR scans ─────────────────────────────────────────────┐
//! camera clouds ─► project once in the camera band ─────────┼─► `full`: 360°, all sensors
//!                                   └───────────────────────┼─► `cameras`: the cameras alone
//!                                                           │     └─► `full_view`: masked to the fans
//!               ─► project once in the low band ─► `low` minus what `full` sees
//! ```
//! - `full` (the paper's m_scan, eq. 8): SLAM, AMCL, the costmap's source 0 and DWA.
//! - `cameras`: the cameras' main band alone, the costmap's source 2, whose marks (a torso
//!   over legs, a desk top) the LiDARs' rays below them cannot clear.
//! - `full_view`: `cameras` with NaN outside [`FusionViewsConfig::full_view_half_angle`]
//!   of every camera's axis, where a camera's image spans every height from the floor to
//!   its top row; beyond it a bin holds only the floor nearby and reads "nothing in the
//!   band" (+inf) without having looked at the band. The only scan that may free
//!   saved-map cells. Where fields of view overlap a bin holds the nearest return of all
//!   cameras, never farther than the one whose full view it lies in.
//! - `low`: the cameras' low band (lamp bases, 3 cm), NaN where `full` has a return within
//!   [`FusionViewsConfig::low_seen_by_main`] in the same bin (a leg, a wall: the main source
//!   has it). The low source cannot clear near the robot, so marks there would outlive
//!   people who walk on.
//!
//! A camera's "nothing within 4.5 m" where a LiDAR beam dropped out reads NaN in `full`
//! (the merger's default, `short_no_return_inf` false), not +inf: SLAM must not clear
//! through walls.

use super::merger::{MergerConfig, ScanHeader, ScanMerger, SensorConfig};
use super::odometry::{NoMotion, OdometryBuffer};
use super::projection::{empty_scan, CloudProjector, CloudScalar, ProjectionConfig};
use super::status::InputVerdict;
use crate::check;
use crate::error::{EgmError, Result};
use crate::geometry::{Pose2, Pose3};
use crate::scan::LaserScan;
use serde::{Deserialize, Serialize};

/// Settings of [`FusionViews`] (the mission's defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FusionViewsConfig {
    /// Returns nearer than this (m) to base_link are the robot itself (0.05).
    pub range_min: f32,
    /// Range limit of the merged 360° scan `full` (m, 25).
    pub range_max: f32,
    /// Height band [min, max] (m, base_link) in which camera points become readings: the
    /// robot's height band ([0.05, 1.15] for the 1.1 m base).
    pub camera_band: [f64; 2],
    /// Camera points farther than this (m) are ignored (depth noise grows with d²) (4.5).
    pub camera_range: f64,
    /// Height band [min, max] (m) below the main band in which camera points mark low
    /// obstacles (lamp bases) in `low`; `None` = no `low` view ([0.02, 0.05]).
    pub low_band: Option<[f64; 2]>,
    /// Range (m) of the low band: near, where the depth noise is small (1.6).
    pub low_range: f64,
    /// A low-band return within this distance (m) of `full`'s return in its bin is seen by
    /// the main scan too (0.08).
    pub low_seen_by_main: f32,
    /// Bearing (rad) off a camera's axis within which its image spans every height, from
    /// the floor to its top row: that row (2.3° up; pitch 20°, 58° × 45° view) reaches 27.2°
    /// off the axis. 24° leaves a bin and the 0.2 m between the camera and base_link.
    pub full_view_half_angle: f64,
    /// Data older than this (s) at merge time is not used (0.5).
    pub sensor_timeout: f64,
}

impl Default for FusionViewsConfig {
    fn default() -> Self {
        FusionViewsConfig {
            range_min: 0.05,
            range_max: 25.0,
            camera_band: [0.05, 1.15],
            camera_range: 4.5,
            low_band: Some([0.02, 0.05]),
            low_range: 1.6,
            low_seen_by_main: 0.08,
            full_view_half_angle: 24f64.to_radians(),
            sensor_timeout: 0.5,
        }
    }
}

impl FusionViewsConfig {
    pub fn validate(&self) -> Result<()> {
        check::positive("camera_range", self.camera_range)?;
        check::positive("low_range", self.low_range)?;
        check::positive("full_view_half_angle", self.full_view_half_angle)?;
        check::positive("sensor_timeout", self.sensor_timeout)?;
        check::non_negative("low_seen_by_main", self.low_seen_by_main)?;
        let band = |name: &str, b: [f64; 2], floor: f64| -> Result<()> {
            if b[0].is_finite() && b[1].is_finite() && floor <= b[0] && b[0] < b[1] {
                Ok(())
            } else {
                Err(EgmError::invalid(
                    name,
                    format!("{b:?}"),
                    "must be finite [min, max] with min < max",
                ))
            }
        };
        band("camera_band", self.camera_band, f64::NEG_INFINITY)?;
        if let Some(b) = self.low_band {
            band("low_band", b, 0.0)?;
        }
        Ok(())
    }

    fn merger(&self, range_max: f32) -> MergerConfig {
        MergerConfig {
            range_min: self.range_min,
            range_max,
            ..MergerConfig::default()
        }
    }

    fn projection(band: [f64; 2], range_max: f64) -> ProjectionConfig {
        ProjectionConfig {
            min_height: band[0],
            max_height: band[1],
            range_max,
            ..ProjectionConfig::default()
        }
    }
}

/// One camera: its projector per band and the kept projected scans.
#[derive(Debug)]
struct Camera {
    id: String,
    yaw: f64,
    main: CloudProjector,
    low: Option<CloudProjector>,
}

/// The views of the last [`FusionViews::merge`] (kept buffers).
#[derive(Debug)]
pub struct FusedViews {
    full: LaserScan,
    cameras: LaserScan,
    low: LaserScan,
    full_view: LaserScan,
    has_camera: bool,
    has_low: bool,
    has_lidar: bool,
}

impl FusedViews {
    /// The 360° scan of every sensor.
    pub fn full(&self) -> &LaserScan {
        &self.full
    }

    /// The cameras' main band alone (None without cameras).
    pub fn cameras(&self) -> Option<&LaserScan> {
        self.has_camera.then_some(&self.cameras)
    }

    /// The cameras' low band minus what `full` sees (None without cameras or low band).
    pub fn low(&self) -> Option<&LaserScan> {
        self.has_low.then_some(&self.low)
    }

    /// `cameras` masked to the full-view fans (None without cameras).
    pub fn full_view(&self) -> Option<&LaserScan> {
        self.has_camera.then_some(&self.full_view)
    }

    /// Whether a LiDAR is registered (else `full` is the cameras' scan).
    pub fn has_lidar(&self) -> bool {
        self.has_lidar
    }
}

/// The fusion front end of a mission: three mergers (all sensors; the cameras' main band;
/// their low band) that share one odometry buffer, with every cloud projected once per band.
#[derive(Debug)]
pub struct FusionViews {
    config: FusionViewsConfig,
    full: ScanMerger,
    cams: ScanMerger,
    low: ScanMerger,
    odom: OdometryBuffer,
    last_odom: f64,
    cameras: Vec<Camera>,
    lidars: Vec<String>,
    /// Scratch scan of one projection.
    projected: LaserScan,
    /// Full-view bins of the cameras' layout (beams, angle_min, increment bits).
    fan: Option<((usize, u32, u32), Vec<bool>)>,
    out: FusedViews,
}

impl FusionViews {
    pub fn new(config: FusionViewsConfig) -> Result<Self> {
        config.validate()?;
        let full = ScanMerger::new(config.merger(config.range_max))?;
        let cams = ScanMerger::new(config.merger(config.camera_range as f32))?;
        let low = ScanMerger::new(config.merger(config.low_range as f32))?;
        Ok(FusionViews {
            full,
            cams,
            low,
            odom: OdometryBuffer::new(2000, 0.2)?,
            last_odom: f64::NEG_INFINITY,
            cameras: Vec::new(),
            lidars: Vec::new(),
            projected: empty_scan(),
            fan: None,
            out: FusedViews {
                full: empty_scan(),
                cameras: empty_scan(),
                low: empty_scan(),
                full_view: empty_scan(),
                has_camera: false,
                has_low: false,
                has_lidar: false,
            },
            config,
        })
    }

    pub fn config(&self) -> &FusionViewsConfig {
        &self.config
    }

    /// The merger of every sensor (its status says who is in and why not).
    pub fn merger(&self) -> &ScanMerger {
        &self.full
    }

    /// Whether a sensor with this id is registered.
    pub fn knows(&self, id: &str) -> bool {
        self.lidars.iter().any(|l| l == id) || self.cameras.iter().any(|c| c.id == id)
    }

    /// Registers a 2D LiDAR mounted at `mount` in base_link.
    pub fn add_lidar(&mut self, id: &str, mount: Pose3) -> Result<()> {
        let mut cfg = SensorConfig::laser(id, mount);
        cfg.timeout = self.config.sensor_timeout;
        self.full.add_sensor(cfg)?;
        self.lidars.push(id.to_string());
        self.out.has_lidar = true;
        Ok(())
    }

    /// Registers an RGB-D camera mounted at `mount` in base_link.
    pub fn add_camera(&mut self, id: &str, mount: Pose3) -> Result<()> {
        let c = &self.config;
        let main = FusionViewsConfig::projection(c.camera_band, c.camera_range);
        let low = c
            .low_band
            .map(|b| FusionViewsConfig::projection(b, c.low_range));
        let sensor = |p: ProjectionConfig| {
            let mut s = SensorConfig::cloud(id, mount, p);
            s.timeout = c.sensor_timeout;
            s
        };
        let camera = Camera {
            id: id.to_string(),
            yaw: mount.yaw,
            main: CloudProjector::new(main, mount)?,
            low: low.map(|p| CloudProjector::new(p, mount)).transpose()?,
        };
        self.full.add_sensor(sensor(main))?;
        self.cams.add_sensor(sensor(main))?;
        if let Some(p) = low {
            self.low.add_sensor(sensor(p))?;
        }
        self.cameras.push(camera);
        self.fan = None;
        self.out.has_camera = true;
        self.out.has_low = low.is_some();
        Ok(())
    }

    /// An odometry sample (base_link in odom) for motion compensation; samples not newer
    /// than the last one are ignored (every reading carries the odometry of its stamp).
    pub fn add_odometry(&mut self, stamp: f64, pose: Pose2) -> Result<()> {
        if stamp > self.last_odom {
            self.odom.push(stamp, pose)?;
            self.last_odom = stamp;
        }
        Ok(())
    }

    /// A LiDAR scan in its own frame.
    pub fn add_scan(&mut self, id: &str, scan: &LaserScan) -> Result<InputVerdict> {
        self.full.add_scan(id, scan)
    }

    /// [`Self::add_scan`] from a header and a range slice.
    pub fn add_ranges(
        &mut self,
        id: &str,
        header: ScanHeader,
        ranges: &[f32],
    ) -> Result<InputVerdict> {
        self.full.add_ranges(id, header, ranges)
    }

    /// A camera cloud in its own frame, projected once per band. The verdict is the main
    /// band's (the low band refuses the same garbage).
    pub fn add_cloud<T: CloudScalar>(
        &mut self,
        id: &str,
        points: &[[T; 3]],
        stamp: f64,
    ) -> Result<InputVerdict> {
        let Some(cam) = self.cameras.iter_mut().find(|c| c.id == id) else {
            return Err(EgmError::invalid(
                "sensor id",
                id,
                "no camera registered with this id",
            ));
        };
        let stats = cam.main.project_into(points, stamp, &mut self.projected);
        let verdict = self.full.add_projected(id, &self.projected, stats)?;
        self.cams.add_projected(id, &self.projected, stats)?;
        if let Some(low) = cam.low.as_mut() {
            let stats = low.project_into(points, stamp, &mut self.projected);
            self.low.add_projected(id, &self.projected, stats)?;
        }
        Ok(verdict)
    }

    /// Merges every view at `now` (the caller's clock, ≥ the sensors' stamps).
    pub fn merge(&mut self, now: f64) -> Result<&FusedViews> {
        fn merge(
            m: &mut ScanMerger,
            odom: &OdometryBuffer,
            now: f64,
            out: &mut LaserScan,
        ) -> Result<()> {
            let s = if odom.is_empty() {
                m.merge(now, &NoMotion)?
            } else {
                m.merge(now, odom)?
            };
            out.clone_from(s);
            Ok(())
        }
        merge(&mut self.full, &self.odom, now, &mut self.out.full)?;
        if self.out.has_camera {
            merge(&mut self.cams, &self.odom, now, &mut self.out.cameras)?;
            self.mask_full_view();
        }
        if self.out.has_low {
            merge(&mut self.low, &self.odom, now, &mut self.out.low)?;
            let tol = self.config.low_seen_by_main;
            let main = &self.out.full.ranges;
            if main.len() != self.out.low.ranges.len() {
                return Err(EgmError::ShapeMismatch {
                    what: "low-band scan (beams of the merged scan)".into(),
                    expected: main.len(),
                    got: self.out.low.ranges.len(),
                });
            }
            // inf - inf is NaN: no return in both keeps the low bin as it is.
            for (l, &m) in self.out.low.ranges.iter_mut().zip(main) {
                if (*l - m).abs() <= tol {
                    *l = f32::NAN;
                }
            }
        }
        Ok(&self.out)
    }

    /// The views of the last merge.
    pub fn views(&self) -> &FusedViews {
        &self.out
    }

    /// `full_view` from `cameras`: NaN outside the fans (the mask is kept per layout).
    fn mask_full_view(&mut self) {
        let s = &self.out.cameras;
        let key = (
            s.ranges.len(),
            s.angle_min.to_bits(),
            s.angle_increment.to_bits(),
        );
        if self.fan.as_ref().is_none_or(|(k, _)| *k != key) {
            let (amin, inc) = (s.angle_min as f64, s.angle_increment as f64);
            let half = self.config.full_view_half_angle;
            let pi = std::f64::consts::PI;
            let inside = (0..s.ranges.len())
                .map(|i| {
                    let b = amin + inc * i as f64;
                    self.cameras
                        .iter()
                        .any(|c| ((b - c.yaw + pi).rem_euclid(2.0 * pi) - pi).abs() <= half)
                })
                .collect();
            self.fan = Some((key, inside));
        }
        let Some((_, inside)) = self.fan.as_ref() else {
            return;
        };
        let fv = &mut self.out.full_view;
        fv.clone_from(s);
        for (r, &keep) in fv.ranges.iter_mut().zip(inside) {
            if !keep {
                *r = f32::NAN;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera_mount(yaw: f64) -> Pose3 {
        Pose3 {
            x: 0.2 * yaw.cos(),
            y: 0.2 * yaw.sin(),
            z: 1.0,
            pitch: 20f64.to_radians(),
            yaw,
            ..Pose3::default()
        }
    }

    /// Points in the sensor frame (REP 103: x forward, z up) of a camera mounted at
    /// base_link's origin: a wall 2 m ahead from the floor to 1.15 m, and a 3 cm box on the
    /// floor 1 m ahead.
    fn cloud() -> Vec<[f32; 3]> {
        let mut pts = Vec::new();
        for k in 0..60 {
            let y = -0.5 + k as f32 / 60.0;
            for h in 0..24 {
                let z = h as f32 * 0.05; // base_link height from 0 to 1.15
                pts.push([2.0, y, z]);
            }
            pts.push([1.0, y * 0.2, 0.03]);
        }
        pts
    }

    #[test]
    fn a_cloud_is_projected_once_per_band_and_views_are_named() {
        let mut v = FusionViews::new(FusionViewsConfig::default()).expect("views");
        // A level mount at base_link height 0 so the points are in base_link directly.
        let level = Pose3::default();
        v.add_camera("front", level).expect("camera");
        assert!(v.knows("front") && !v.knows("back"));
        let pts = cloud();
        assert_eq!(
            v.add_cloud("front", &pts, 0.0).expect("cloud"),
            InputVerdict::Accepted
        );
        let out = v.merge(0.0).expect("merge");
        assert!(!out.has_lidar());
        let full = out.full();
        let cams = out.cameras().expect("cameras");
        assert_eq!(full.ranges.len(), cams.ranges.len());
        let ahead = full.ranges.len() / 2; // angle_min = -π: bin n/2 looks along +x
        assert!(
            (full.ranges[ahead] - 2.0).abs() < 0.01,
            "{}",
            full.ranges[ahead]
        );
        // The box at 1 m lies below the camera band: only the low band holds it, and the
        // wall (seen by the main scan) is taken out of the low view.
        let low = out.low().expect("low");
        assert!(
            (low.ranges[ahead] - 1.0).abs() < 0.01,
            "{}",
            low.ranges[ahead]
        );
        // Behind the camera: nothing seen, NaN everywhere.
        assert!(full.ranges[0].is_nan() && cams.ranges[0].is_nan());
        // The full view keeps the fan ahead, NaN elsewhere.
        let fv = out.full_view().expect("full view");
        let inc = fv.angle_increment as f64;
        let off = |i: usize| (fv.angle_min as f64 + inc * i as f64).abs();
        for (i, r) in fv.ranges.iter().enumerate() {
            if off(i) > 24f64.to_radians() + inc {
                assert!(r.is_nan(), "bin {i} at {:.3} rad: {r}", off(i));
            } else if off(i) < 24f64.to_radians() - inc {
                assert_eq!(r.to_bits(), cams.ranges[i].to_bits(), "bin {i}");
            }
        }
    }

    #[test]
    fn one_projection_feeds_the_mergers_as_their_own_would() {
        // The full view of a camera and a LiDAR equals a plain merger's, which projects the
        // cloud itself.
        let cfg = FusionViewsConfig::default();
        let mut v = FusionViews::new(cfg.clone()).expect("views");
        let mut plain = ScanMerger::new(cfg.merger(cfg.range_max)).expect("merger");
        let mount = camera_mount(0.4);
        v.add_camera("cam", mount).expect("camera");
        let proj = FusionViewsConfig::projection(cfg.camera_band, cfg.camera_range);
        plain
            .add_sensor(SensorConfig::cloud("cam", mount, proj))
            .expect("sensor");
        let lidar = Pose3::default();
        v.add_lidar("lidar", lidar).expect("lidar");
        plain
            .add_sensor(SensorConfig::laser("lidar", lidar))
            .expect("sensor");
        let scan = LaserScan {
            stamp: 0.0,
            angle_min: -1.0,
            angle_increment: 0.01,
            range_min: 0.05,
            range_max: 20.0,
            ranges: (0..200).map(|i| 1.0 + 0.01 * i as f32).collect(),
        };
        let pts: Vec<[f32; 3]> = (0..400)
            .map(|i| [1.0 + 0.01 * i as f32, -1.0 + 0.005 * i as f32, -0.5])
            .collect();
        for (t, m) in [(0.0, 0.0), (0.1, 0.05)] {
            let mut s = scan.clone();
            s.stamp = t;
            v.add_scan("lidar", &s).expect("scan");
            plain.add_scan("lidar", &s).expect("scan");
            let p: Vec<[f32; 3]> = pts.iter().map(|q| [q[0] + m, q[1], q[2]]).collect();
            assert_eq!(
                v.add_cloud("cam", &p, t).expect("cloud"),
                InputVerdict::Accepted
            );
            plain.add_cloud("cam", &p, t).expect("cloud");
            let ours = v.merge(t).expect("merge").full().clone();
            let theirs = plain.merge(t, &NoMotion).expect("merge");
            let bits = |s: &LaserScan| s.ranges.iter().map(|r| r.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&ours), bits(theirs));
            assert!(ours.ranges.iter().any(|r| r.is_finite()));
        }
        // Garbage is refused by every band (an all-NaN cloud).
        let nan = vec![[f32::NAN; 3]; 10];
        assert!(matches!(
            v.add_cloud("cam", &nan, 0.2).expect("cloud"),
            InputVerdict::Garbage(_)
        ));
    }

    #[test]
    fn low_band_minus_the_main_scan() {
        let mut v = FusionViews::new(FusionViewsConfig::default()).expect("views");
        v.add_camera("front", Pose3::default()).expect("camera");
        // A post from the floor up at 1.2 m: the main band sees it, so the low band's
        // reading of its foot is left to the main source.
        let pts: Vec<[f32; 3]> = (0..30).map(|h| [1.2, 0.0, h as f32 * 0.04]).collect();
        v.add_cloud("front", &pts, 0.0).expect("cloud");
        let out = v.merge(0.0).expect("merge");
        let k = out.full().ranges.len() / 2;
        assert!((out.full().ranges[k] - 1.2).abs() < 0.01);
        assert!(out.low().expect("low").ranges[k].is_nan());
    }

    #[test]
    fn without_a_low_band_there_is_no_low_view_and_bad_configs_are_errors() {
        let cfg = FusionViewsConfig {
            low_band: None,
            ..Default::default()
        };
        let mut v = FusionViews::new(cfg).expect("views");
        v.add_lidar("lidar", Pose3::default()).expect("lidar");
        v.add_camera("cam", camera_mount(0.0)).expect("camera");
        let out = v.merge(0.0).expect("merge");
        assert!(out.low().is_none() && out.cameras().is_some() && out.has_lidar());
        assert!(v.add_cloud("lidar", &cloud(), 0.0).is_err(), "not a camera");
        assert!(v.add_cloud("nobody", &cloud(), 0.0).is_err());
        for bad in [
            FusionViewsConfig {
                camera_band: [1.0, 0.5],
                ..Default::default()
            },
            FusionViewsConfig {
                low_band: Some([-0.1, 0.05]),
                ..Default::default()
            },
            FusionViewsConfig {
                camera_range: f64::NAN,
                ..Default::default()
            },
        ] {
            assert!(FusionViews::new(bad).is_err());
        }
    }
}
