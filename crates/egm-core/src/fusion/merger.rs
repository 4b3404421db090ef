//! The fault-tolerant 360° merger (paper eq. 8, "m_scan"): every sensor's latest good,
//! filtered scan is put into `base_link`, moved to the output time with odometry, and
//! united into one scan with uniform spacing that keeps the nearest return per bin.
//!
//! Output semantics per bin: the nearest hit of any used sensor; else `+inf` (or
//! `range_max + inf_epsilon`) when a used sensor of the longest range looked that way and
//! saw nothing; else NaN ("nothing known this far", REP 117 invalid). A shorter sensor's
//! "no return" (a camera seeing nothing within 4.5 m beside a 25 m LiDAR whose beam dropped
//! out) only says "free to 4.5 m", which one float cannot hold: as +inf it would let a
//! mapper clear free space through walls, so it reads NaN unless `short_no_return_inf`.
//! Bins no sensor covers read NaN unless `uncovered_no_return`. Input `-inf` (too close)
//! and NaN readings carry no range and are skipped.
//!
//! Health: a sensor is used only while its newest good input is at most `timeout` old at
//! merge time. Inputs that are all NaN, have the wrong size, are stamped in the future or
//! have a broken header are refused and the sensor reported as garbage until a good
//! input arrives; the merge always goes on with the rest.

use super::bins::AngleBins;
use super::filters::{FilterChain, FilterConfig, ScanFilter};
use super::odometry::{delta_between, Odometry};
use super::projection::{
    check_mount, empty_scan, CloudProjector, CloudScalar, ProjectionConfig, ProjectionStats,
};
use super::status::{GarbageReason, InputVerdict, MergeStatus, SensorState, SensorStatus};
use crate::error::{EgmError, Result};
use crate::geometry::{Pose2, Pose3};
use crate::scan::LaserScan;
use serde::{Deserialize, Serialize};

/// The merged scan's layout and the health rules shared by all sensors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MergerConfig {
    /// Angle of the first output beam (rad, base_link).
    pub angle_min: f64,
    /// Output spacing (rad); rounded so that a whole number of beams closes the circle.
    pub angle_increment: f64,
    /// Returns nearer than this to the base_link origin are dropped (the robot itself).
    pub range_min: f32,
    /// Returns farther than this count as "no return".
    pub range_max: f32,
    /// "No return" bins read +inf (true) or `range_max + inf_epsilon` (false).
    pub use_inf: bool,
    /// See `use_inf` (m).
    pub inf_epsilon: f32,
    /// Bins no sensor covers read +inf instead of NaN.
    pub uncovered_no_return: bool,
    /// Bins where only sensors of a shorter range than the longest used one saw nothing read
    /// +inf (as ROS mergers do) instead of NaN.
    pub short_no_return_inf: bool,
    /// How far (s) an input's stamp may lie ahead of the merge time `now` before the input
    /// is refused as "in the future" (sensor clocks are never perfectly in step).
    pub future_tolerance: f64,
}

impl Default for MergerConfig {
    fn default() -> Self {
        MergerConfig {
            angle_min: -std::f64::consts::PI,
            angle_increment: std::f64::consts::PI / 360.0,
            range_min: 0.05,
            range_max: 30.0,
            use_inf: true,
            inf_epsilon: 1.0,
            uncovered_no_return: false,
            short_no_return_inf: false,
            future_tolerance: 0.1,
        }
    }
}

/// A 2D LiDAR (ranges in its own frame) or a point-cloud sensor (projected to base_link).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    Laser,
    Cloud(ProjectionConfig),
}

/// One sensor of the merger.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Unique name, used in status and to hand in data.
    pub id: String,
    pub kind: SensorKind,
    /// Sensor frame in base_link. A laser's beams lie in its x-y plane (an upside-down
    /// LiDAR has roll = π); a cloud's points are in its REP 103 frame.
    pub mount: Pose3,
    /// Data older than this (s) at merge time is not used.
    #[serde(default = "default_timeout")]
    pub timeout: f64,
    /// Laser: beam count (None = the first good scan's). Cloud: point count (None = any).
    #[serde(default)]
    pub expected_size: Option<usize>,
    /// Applied in order to every good input (after projection for clouds).
    #[serde(default)]
    pub filters: Vec<FilterConfig>,
}

fn default_timeout() -> f64 {
    0.5
}

impl SensorConfig {
    pub fn laser(id: impl Into<String>, mount: Pose3) -> Self {
        SensorConfig {
            id: id.into(),
            kind: SensorKind::Laser,
            mount,
            timeout: default_timeout(),
            expected_size: None,
            filters: Vec::new(),
        }
    }

    /// A level LiDAR at a planar mounting (x, y, yaw) in base_link.
    pub fn laser_2d(id: impl Into<String>, mount: Pose2) -> Self {
        let m = Pose3 {
            x: mount.x,
            y: mount.y,
            yaw: mount.theta,
            ..Pose3::default()
        };
        Self::laser(id, m)
    }

    pub fn cloud(id: impl Into<String>, mount: Pose3, projection: ProjectionConfig) -> Self {
        SensorConfig {
            kind: SensorKind::Cloud(projection),
            ..Self::laser(id, mount)
        }
    }
}

/// The header of a scan handed in as parts (e.g. from numpy without building a LaserScan).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanHeader {
    pub stamp: f64,
    pub angle_min: f32,
    pub angle_increment: f32,
    pub range_min: f32,
    pub range_max: f32,
}

impl ScanHeader {
    pub fn of(scan: &LaserScan) -> Self {
        ScanHeader {
            stamp: scan.stamp,
            angle_min: scan.angle_min,
            angle_increment: scan.angle_increment,
            range_min: scan.range_min,
            range_max: scan.range_max,
        }
    }
}

/// Per-beam geometry of a slot's current layout, in base_link: the sensor origin and, per
/// beam, the unit direction projected to the plane (precomputed once per layout).
#[derive(Debug, Default)]
struct BeamGeometry {
    key: (usize, u32, u32),
    origin: (f64, f64),
    dirs: Vec<(f64, f64)>,
}

#[derive(Debug)]
struct Slot {
    cfg: SensorConfig,
    filters: FilterChain,
    projector: Option<CloudProjector>,
    /// Laser rotation rows (sensor → base_link) for x and y, and translation.
    rot_xy: [[f64; 3]; 2],
    trans: (f64, f64),
    /// Newest good input (filtered).
    scan: LaserScan,
    has_data: bool,
    garbage: Option<GarbageReason>,
    declared: Option<usize>,
    messages: u64,
    rejected: u64,
    geom: BeamGeometry,
}

impl Slot {
    fn refuse(&mut self, reason: GarbageReason) -> InputVerdict {
        self.rejected += 1;
        self.has_data = false;
        self.filters.reset();
        self.garbage = Some(reason.clone());
        InputVerdict::Garbage(reason)
    }

    fn accept(&mut self) -> InputVerdict {
        self.filters.apply(&mut self.scan);
        self.has_data = true;
        self.garbage = None;
        InputVerdict::Accepted
    }

    /// Recomputes beam directions when the layout changed (allocates only then).
    fn update_geometry(&mut self) {
        let s = &self.scan;
        let key = (
            s.ranges.len(),
            s.angle_min.to_bits(),
            s.angle_increment.to_bits(),
        );
        if self.geom.key == key && !self.geom.dirs.is_empty() {
            return;
        }
        self.geom.key = key;
        self.geom.dirs.clear();
        if self.projector.is_some() {
            // Projected clouds are already in base_link.
            self.geom.origin = (0.0, 0.0);
            self.geom.dirs.extend((0..s.ranges.len()).map(|i| {
                let (sn, cs) = (s.angle(i) as f64).sin_cos();
                (cs, sn)
            }));
        } else {
            let r = self.rot_xy;
            self.geom.origin = self.trans;
            self.geom.dirs.extend((0..s.ranges.len()).map(|i| {
                let (sn, cs) = (s.angle(i) as f64).sin_cos();
                (r[0][0] * cs + r[0][1] * sn, r[1][0] * cs + r[1][1] * sn)
            }));
        }
    }
}

/// What the sensors said about one output bin beyond their hits, weakest first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Seen {
    /// No used sensor looks this way.
    Nothing,
    /// Only sensors of a shorter range than the longest saw nothing.
    ShortNoReturn,
    /// A sensor of the longest range saw nothing (or a hit is in the bin).
    NoReturn,
}

/// See the module docs. Holds all buffers, so a merge cycle allocates nothing once every
/// sensor's layout is known.
#[derive(Debug)]
pub struct ScanMerger {
    config: MergerConfig,
    bins: AngleBins,
    slots: Vec<Slot>,
    out: LaserScan,
    /// Per output bin, what the sensors said beyond their hits (see `Seen`).
    seen: Vec<Seen>,
    status: MergeStatus,
}

impl ScanMerger {
    pub fn new(config: MergerConfig) -> Result<Self> {
        let bins = AngleBins::full(config.angle_min, config.angle_increment, "merger")?;
        if !(config.range_min.is_finite() && config.range_min >= 0.0) {
            return Err(EgmError::invalid(
                "merger.range_min",
                config.range_min,
                "must be finite and ≥ 0",
            ));
        }
        if config.range_max.is_nan() || config.range_max <= config.range_min {
            return Err(EgmError::invalid(
                "merger.range_max",
                config.range_max,
                format!("must be > range_min ({})", config.range_min),
            ));
        }
        if !(config.inf_epsilon.is_finite() && config.inf_epsilon >= 0.0) {
            return Err(EgmError::invalid(
                "merger.inf_epsilon",
                config.inf_epsilon,
                "must be finite and ≥ 0",
            ));
        }
        if !(config.future_tolerance.is_finite() && config.future_tolerance >= 0.0) {
            return Err(EgmError::invalid(
                "merger.future_tolerance",
                config.future_tolerance,
                "must be finite and ≥ 0",
            ));
        }
        let mut out = empty_scan();
        out.angle_min = bins.angle_min as f32;
        out.angle_increment = bins.increment as f32;
        out.range_min = config.range_min;
        out.range_max = config.range_max;
        out.ranges = vec![f32::NAN; bins.n];
        Ok(ScanMerger {
            config,
            bins,
            slots: Vec::new(),
            out,
            seen: vec![Seen::Nothing; bins.n],
            status: MergeStatus::default(),
        })
    }

    pub fn config(&self) -> &MergerConfig {
        &self.config
    }

    /// Number of output beams.
    pub fn beams(&self) -> usize {
        self.bins.n
    }

    /// Registers a sensor; ids must be unique, mounts finite, configs valid.
    pub fn add_sensor(&mut self, cfg: SensorConfig) -> Result<()> {
        if cfg.id.is_empty() {
            return Err(EgmError::invalid("sensor.id", "\"\"", "must not be empty"));
        }
        if self.slots.iter().any(|s| s.cfg.id == cfg.id) {
            return Err(EgmError::invalid(
                "sensor.id",
                &cfg.id,
                "already registered",
            ));
        }
        check_mount(&cfg.mount, &format!("sensor '{}'.mount", cfg.id))?;
        if !(cfg.timeout.is_finite() && cfg.timeout > 0.0) {
            return Err(EgmError::invalid(
                format!("sensor '{}'.timeout", cfg.id),
                cfg.timeout,
                "must be finite and > 0",
            ));
        }
        if cfg.expected_size == Some(0) {
            return Err(EgmError::invalid(
                format!("sensor '{}'.expected_size", cfg.id),
                0,
                "must be ≥ 1",
            ));
        }
        let filters = FilterChain::from_configs(&cfg.filters)?;
        let projector = match &cfg.kind {
            SensorKind::Laser => None,
            SensorKind::Cloud(p) => Some(CloudProjector::new(*p, cfg.mount)?),
        };
        let iso = cfg.mount.to_isometry();
        let m = iso.rotation.to_rotation_matrix();
        let m = m.matrix();
        let rot_xy = [
            [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
            [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        ];
        let declared = cfg.expected_size;
        self.slots.push(Slot {
            trans: (iso.translation.x, iso.translation.y),
            cfg,
            filters,
            projector,
            rot_xy,
            scan: empty_scan(),
            has_data: false,
            garbage: None,
            declared,
            messages: 0,
            rejected: 0,
            geom: BeamGeometry::default(),
        });
        Ok(())
    }

    pub fn sensor_ids(&self) -> impl Iterator<Item = &str> {
        self.slots.iter().map(|s| s.cfg.id.as_str())
    }

    fn slot_index(&self, id: &str) -> Result<usize> {
        self.slots
            .iter()
            .position(|s| s.cfg.id == id)
            .ok_or_else(|| EgmError::invalid("sensor id", id, "no sensor registered with this id"))
    }

    /// Common stamp checks; `Some(verdict)` means stop here.
    fn check_stamp(&mut self, k: usize, stamp: f64) -> Option<InputVerdict> {
        if !stamp.is_finite() {
            return Some(self.slots[k].refuse(GarbageReason::BadHeader {
                message: format!("stamp {stamp} is not finite"),
            }));
        }
        let slot = &self.slots[k];
        if slot.has_data && stamp < slot.scan.stamp {
            return Some(InputVerdict::OutOfOrder);
        }
        None
    }

    /// Hands in a LiDAR scan (in the sensor's frame). `Err` only for an unknown id or a
    /// cloud sensor; bad data is refused through the verdict and the status.
    pub fn add_scan(&mut self, id: &str, scan: &LaserScan) -> Result<InputVerdict> {
        self.add_ranges(id, ScanHeader::of(scan), &scan.ranges)
    }

    /// [`Self::add_scan`] from a header and a range slice (copied into a kept buffer).
    pub fn add_ranges(
        &mut self,
        id: &str,
        header: ScanHeader,
        ranges: &[f32],
    ) -> Result<InputVerdict> {
        let k = self.slot_index(id)?;
        if self.slots[k].projector.is_some() {
            return Err(EgmError::invalid(
                "sensor id",
                id,
                "is a point-cloud sensor: use add_cloud",
            ));
        }
        self.slots[k].messages += 1;
        if let Some(v) = self.check_stamp(k, header.stamp) {
            return Ok(v);
        }
        let slot = &mut self.slots[k];
        let s = &mut slot.scan;
        s.stamp = header.stamp;
        s.angle_min = header.angle_min;
        s.angle_increment = header.angle_increment;
        s.range_min = header.range_min;
        s.range_max = header.range_max;
        s.ranges.clear();
        s.ranges.extend_from_slice(ranges);
        if let Err(e) = s.validate() {
            return Ok(slot.refuse(GarbageReason::BadHeader {
                message: e.to_string(),
            }));
        }
        let expected = *slot.declared.get_or_insert(ranges.len());
        if ranges.len() != expected {
            return Ok(slot.refuse(GarbageReason::Size {
                expected,
                got: ranges.len(),
            }));
        }
        if ranges.iter().all(|r| r.is_nan()) {
            return Ok(slot.refuse(GarbageReason::AllNan));
        }
        Ok(slot.accept())
    }

    /// Hands in a point cloud (sensor frame, n points); it is projected at once.
    pub fn add_cloud<T: CloudScalar>(
        &mut self,
        id: &str,
        points: &[[T; 3]],
        stamp: f64,
    ) -> Result<InputVerdict> {
        let k = self.slot_index(id)?;
        if self.slots[k].projector.is_none() {
            return Err(EgmError::invalid(
                "sensor id",
                id,
                "is a laser sensor: use add_scan",
            ));
        }
        self.slots[k].messages += 1;
        if let Some(v) = self.check_stamp(k, stamp) {
            return Ok(v);
        }
        let slot = &mut self.slots[k];
        if points.is_empty() {
            return Ok(slot.refuse(GarbageReason::EmptyCloud));
        }
        if let Some(expected) = slot.declared {
            if points.len() != expected {
                return Ok(slot.refuse(GarbageReason::Size {
                    expected,
                    got: points.len(),
                }));
            }
        }
        let Some(projector) = slot.projector.as_mut() else {
            return Err(EgmError::invalid(
                "sensor id",
                id,
                "is a laser sensor: use add_scan",
            ));
        };
        let stats = projector.project_into(points, stamp, &mut slot.scan);
        if stats.invalid == stats.points {
            return Ok(slot.refuse(GarbageReason::AllNan));
        }
        Ok(slot.accept())
    }

    /// [`Self::add_cloud`] for a cloud the caller projected already (`scan` in base_link,
    /// `stats` from [`CloudProjector::project_into`] with this sensor's projection config and
    /// mount): several mergers that share a height band then project each cloud once. The
    /// same checks (stamp order, empty, size, all invalid) decide the verdict; `Err` for an
    /// unknown id, a laser sensor, or a scan whose beam count is not the projection's.
    pub fn add_projected(
        &mut self,
        id: &str,
        scan: &LaserScan,
        stats: ProjectionStats,
    ) -> Result<InputVerdict> {
        let k = self.slot_index(id)?;
        let Some(projector) = self.slots[k].projector.as_ref() else {
            return Err(EgmError::invalid(
                "sensor id",
                id,
                "is a laser sensor: use add_scan",
            ));
        };
        if scan.ranges.len() != projector.bins().n {
            return Err(EgmError::ShapeMismatch {
                what: format!("projected scan of sensor '{id}' (beams of its projection)"),
                expected: projector.bins().n,
                got: scan.ranges.len(),
            });
        }
        self.slots[k].messages += 1;
        if let Some(v) = self.check_stamp(k, scan.stamp) {
            return Ok(v);
        }
        let slot = &mut self.slots[k];
        if stats.points == 0 {
            return Ok(slot.refuse(GarbageReason::EmptyCloud));
        }
        if let Some(expected) = slot.declared {
            if stats.points != expected {
                return Ok(slot.refuse(GarbageReason::Size {
                    expected,
                    got: stats.points,
                }));
            }
        }
        if stats.invalid == stats.points {
            return Ok(slot.refuse(GarbageReason::AllNan));
        }
        slot.scan.clone_from(scan);
        Ok(slot.accept())
    }

    /// [`Self::add_cloud`] from a flat `x y z x y z …` buffer.
    pub fn add_cloud_flat<T: CloudScalar>(
        &mut self,
        id: &str,
        flat: &[T],
        stamp: f64,
    ) -> Result<InputVerdict> {
        let (points, rest) = flat.as_chunks::<3>();
        if !rest.is_empty() {
            return Err(EgmError::ShapeMismatch {
                what: format!("point cloud of sensor '{id}' (buffer length, a multiple of 3)"),
                expected: flat.len() - rest.len(),
                got: flat.len(),
            });
        }
        self.add_cloud(id, points, stamp)
    }

    /// Merges the fresh sensors at time `now` (the caller's clock); each input is moved to
    /// the output stamp with `odom`. Returns the merged scan (a kept buffer).
    pub fn merge(&mut self, now: f64, odom: &dyn Odometry) -> Result<&LaserScan> {
        if !now.is_finite() {
            return Err(EgmError::invalid("merge time", now, "must be finite"));
        }
        let tol = self.config.future_tolerance;
        // Health pass.
        self.status
            .sensors
            .resize_with(self.slots.len(), || SensorStatus {
                id: String::new(),
                state: SensorState::NoData,
                last_stamp: None,
                messages: 0,
                rejected: 0,
                used: false,
                compensated: false,
            });
        let mut t_out = f64::NEG_INFINITY;
        for (slot, st) in self.slots.iter_mut().zip(self.status.sensors.iter_mut()) {
            if slot.has_data && slot.scan.stamp > now + tol {
                let reason = GarbageReason::FutureStamp {
                    stamp: slot.scan.stamp,
                    reference: now,
                };
                slot.refuse(reason);
            }
            let state = if let Some(reason) = &slot.garbage {
                SensorState::Garbage {
                    reason: reason.clone(),
                }
            } else if !slot.has_data {
                SensorState::NoData
            } else {
                let age = now - slot.scan.stamp;
                if age > slot.cfg.timeout {
                    SensorState::Stale { age }
                } else {
                    SensorState::Ok
                }
            };
            if st.id != slot.cfg.id {
                st.id.clone_from(&slot.cfg.id);
            }
            st.used = state.is_ok();
            if st.used {
                t_out = t_out.max(slot.scan.stamp);
            }
            if slot.has_data {
                st.last_stamp = Some(slot.scan.stamp);
            }
            st.state = state;
            st.messages = slot.messages;
            st.rejected = slot.rejected;
            st.compensated = false;
        }
        if t_out == f64::NEG_INFINITY {
            t_out = now;
        }
        // Union pass (eq. 8): nearest return per output bin.
        self.out.ranges.fill(f32::INFINITY);
        self.seen.fill(Seen::Nothing);
        let (rmin, rmax) = (self.config.range_min as f64, self.config.range_max as f64);
        // "No return" of a sensor this far-seeing means free out to the merged range_max.
        let longest = (self.slots.iter().zip(&self.status.sensors))
            .filter(|(_, st)| st.used)
            .map(|(slot, _)| slot.scan.range_max)
            .fold(0.0f32, f32::max);
        let mut used = 0;
        for (slot, st) in self.slots.iter_mut().zip(self.status.sensors.iter_mut()) {
            if !st.used {
                continue;
            }
            used += 1;
            let delta = delta_between(odom, slot.scan.stamp, t_out);
            st.compensated = delta.is_some();
            let d = delta.unwrap_or(Pose2::IDENTITY);
            let (ds, dc) = d.theta.sin_cos();
            slot.update_geometry();
            let (ox, oy) = slot.geom.origin;
            let s = &slot.scan;
            let no_return_seen = if s.range_max >= longest * 0.999 {
                Seen::NoReturn
            } else {
                Seen::ShortNoReturn
            };
            for (&r, &(dx, dy)) in s.ranges.iter().zip(&slot.geom.dirs) {
                if r.is_nan() || r == f32::NEG_INFINITY || (r.is_finite() && r < s.range_min) {
                    continue; // no usable range
                }
                // Direction moved to the output frame (for coverage of "no return" beams).
                let (ux, uy) = (dc * dx - ds * dy, ds * dx + dc * dy);
                if !s.is_hit(r) {
                    if let Some(k) = self.bins.index(uy.atan2(ux)) {
                        self.seen[k] = self.seen[k].max(no_return_seen);
                    }
                    continue;
                }
                let (px, py) = (ox + r as f64 * dx, oy + r as f64 * dy);
                let (qx, qy) = (d.x + dc * px - ds * py, d.y + ds * px + dc * py);
                let range = qx.hypot(qy);
                if range < rmin {
                    continue; // the robot itself
                }
                let Some(k) = self.bins.index(qy.atan2(qx)) else {
                    continue;
                };
                self.seen[k] = Seen::NoReturn; // a hit, or a return beyond range_max
                if range < rmax && (range as f32) < self.out.ranges[k] {
                    self.out.ranges[k] = range as f32;
                }
            }
        }
        let no_return = if self.config.use_inf {
            f32::INFINITY
        } else {
            self.config.range_max + self.config.inf_epsilon
        };
        let uncovered = if self.config.uncovered_no_return {
            no_return
        } else {
            f32::NAN
        };
        let short = if self.config.short_no_return_inf {
            no_return
        } else {
            f32::NAN
        };
        for (r, &seen) in self.out.ranges.iter_mut().zip(&self.seen) {
            if r.is_infinite() {
                *r = match seen {
                    Seen::NoReturn => no_return,
                    Seen::ShortNoReturn => short,
                    Seen::Nothing => uncovered,
                };
            }
        }
        self.out.stamp = t_out;
        self.status.now = now;
        self.status.stamp = t_out;
        self.status.used = used;
        Ok(&self.out)
    }

    /// The last merged scan.
    pub fn output(&self) -> &LaserScan {
        &self.out
    }

    /// Per-sensor health as of the last merge.
    pub fn status(&self) -> &MergeStatus {
        &self.status
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may panic
mod tests {
    use super::super::odometry::NoMotion;
    use super::*;
    use std::f64::consts::PI;

    fn scan(stamp: f64, ranges: Vec<f32>) -> LaserScan {
        LaserScan {
            stamp,
            angle_min: -PI as f32,
            angle_increment: (PI / 360.0) as f32,
            range_min: 0.05,
            range_max: 20.0,
            ranges,
        }
    }

    fn merger_with(ids: &[&str]) -> ScanMerger {
        let mut m = ScanMerger::new(MergerConfig::default()).unwrap();
        for id in ids {
            m.add_sensor(SensorConfig::laser(*id, Pose3::default()))
                .unwrap();
        }
        m
    }

    #[test]
    fn mount_offset_and_yaw_are_applied() {
        let mut m = ScanMerger::new(MergerConfig::default()).unwrap();
        // A rear LiDAR 0.3 m behind base_link, looking backwards.
        let mount = Pose2::new(-0.3, 0.0, PI);
        m.add_sensor(SensorConfig::laser_2d("rear", mount)).unwrap();
        let mut r = vec![f32::INFINITY; 720];
        r[360] = 2.0; // straight ahead of the sensor = straight behind the robot
        assert_eq!(
            m.add_scan("rear", &scan(1.0, r)).unwrap(),
            InputVerdict::Accepted
        );
        let out = m.merge(1.0, &NoMotion).unwrap();
        assert!((out.ranges[0] - 2.3).abs() < 1e-5, "{}", out.ranges[0]);
        assert_eq!(out.stamp, 1.0);
        assert_eq!(out.ranges.iter().filter(|r| r.is_finite()).count(), 1);
    }

    #[test]
    fn motion_compensation_moves_old_scans() {
        let mut m = merger_with(&["a", "b"]);
        let mut ra = vec![f32::INFINITY; 720];
        ra[360] = 3.0; // wall ahead at t = 0
        m.add_scan("a", &scan(0.0, ra)).unwrap();
        m.add_scan("b", &scan(0.1, vec![f32::INFINITY; 720]))
            .unwrap();
        // Robot drives at 1 m/s: by t = 0.1 the wall is 2.9 m ahead.
        let odom = |t: f64| Some(Pose2::new(t, 0.0, 0.0));
        let out = m.merge(0.1, &odom).unwrap();
        assert!((out.stamp - 0.1).abs() < 1e-12);
        assert!((out.ranges[360] - 2.9).abs() < 1e-5, "{}", out.ranges[360]);
        assert!(m.status().sensors.iter().all(|s| s.compensated));
    }

    #[test]
    fn garbage_is_refused_and_recovers() {
        let mut m = merger_with(&["a", "b"]);
        m.add_scan("a", &scan(0.0, vec![1.0; 720])).unwrap();
        m.add_scan("b", &scan(0.0, vec![2.0; 720])).unwrap();
        m.merge(0.0, &NoMotion).unwrap();
        let v = m.add_scan("b", &scan(0.05, vec![f32::NAN; 720])).unwrap();
        assert_eq!(v, InputVerdict::Garbage(GarbageReason::AllNan));
        let v = m.add_scan("b", &scan(0.06, vec![2.0; 100])).unwrap();
        assert_eq!(
            v,
            InputVerdict::Garbage(GarbageReason::Size {
                expected: 720,
                got: 100
            })
        );
        let mut bad = scan(0.07, vec![2.0; 720]);
        bad.angle_increment = f32::NAN;
        assert!(matches!(
            m.add_scan("b", &bad).unwrap(),
            InputVerdict::Garbage(GarbageReason::BadHeader { .. })
        ));
        // A stamp far ahead is taken in, then refused by the merge at `now`.
        let v = m.add_scan("b", &scan(50.0, vec![2.0; 720])).unwrap();
        assert_eq!(v, InputVerdict::Accepted);
        m.merge(0.1, &NoMotion).unwrap();
        assert!(matches!(
            m.status().get("b").unwrap().state,
            SensorState::Garbage {
                reason: GarbageReason::FutureStamp { .. }
            }
        ));
        m.add_scan("a", &scan(0.3, vec![1.0; 720])).unwrap();
        m.merge(0.3, &NoMotion).unwrap();
        let st = m.status();
        assert!(st.get("a").unwrap().state.is_ok());
        assert!(matches!(
            st.get("b").unwrap().state,
            SensorState::Garbage { .. }
        ));
        assert_eq!(st.failed(), vec!["b"]);
        assert_eq!(st.get("b").unwrap().rejected, 4);
        assert_eq!(st.get("b").unwrap().messages, 5);
        // Good data again: taken back.
        m.add_scan("b", &scan(0.4, vec![0.5; 720])).unwrap();
        m.add_scan("a", &scan(0.4, vec![1.0; 720])).unwrap();
        let out = m.merge(0.4, &NoMotion).unwrap();
        assert!((out.ranges[100] - 0.5).abs() < 1e-6);
        assert!(m.status().get("b").unwrap().state.is_ok());
    }

    #[test]
    fn stale_sensor_drops_out_and_uncovered_is_nan() {
        let mut m = merger_with(&["a"]);
        m.add_scan("a", &scan(0.0, vec![1.0; 720])).unwrap();
        let out = m.merge(2.0, &NoMotion).unwrap();
        assert!(out.ranges.iter().all(|r| r.is_nan()));
        assert_eq!(out.stamp, 2.0);
        assert!(matches!(
            m.status().get("a").unwrap().state,
            SensorState::Stale { age } if (age - 2.0).abs() < 1e-12
        ));
    }

    #[test]
    fn bad_registrations_and_ids_are_errors() {
        let mut m = merger_with(&["a"]);
        assert!(m
            .add_sensor(SensorConfig::laser("a", Pose3::default()))
            .is_err());
        let bad = Pose3 {
            yaw: f64::NAN,
            ..Pose3::default()
        };
        let e = m
            .add_sensor(SensorConfig::laser("b", bad))
            .unwrap_err()
            .to_string();
        assert!(e.contains("mount.yaw"), "{e}");
        assert!(m.add_scan("nope", &scan(0.0, vec![1.0; 720])).is_err());
        assert!(m.add_cloud::<f32>("a", &[[1.0, 0.0, 0.0]], 0.0).is_err());
        assert!(m.merge(f64::NAN, &NoMotion).is_err());
        let cfg = MergerConfig {
            angle_increment: 0.0,
            ..MergerConfig::default()
        };
        assert!(ScanMerger::new(cfg).is_err());
    }

    #[test]
    fn cloud_inputs_checked() {
        let mut m = ScanMerger::new(MergerConfig::default()).unwrap();
        let mut cfg = SensorConfig::cloud("cam", Pose3::default(), ProjectionConfig::default());
        cfg.expected_size = Some(2);
        m.add_sensor(cfg).unwrap();
        let e = m
            .add_cloud_flat("cam", &[1.0f32, 0.0, 0.5, 2.0], 0.0)
            .unwrap_err();
        assert!(matches!(e, EgmError::ShapeMismatch { got: 4, .. }), "{e}");
        assert_eq!(
            m.add_cloud::<f32>("cam", &[], 0.0).unwrap(),
            InputVerdict::Garbage(GarbageReason::EmptyCloud)
        );
        assert_eq!(
            m.add_cloud("cam", &[[f32::NAN; 3]; 2], 0.0).unwrap(),
            InputVerdict::Garbage(GarbageReason::AllNan)
        );
        assert_eq!(
            m.add_cloud("cam", &[[1.0f32, 0.0, 0.5]], 0.0).unwrap(),
            InputVerdict::Garbage(GarbageReason::Size {
                expected: 2,
                got: 1
            })
        );
        let v = m.add_cloud_flat("cam", &[1.0f64, 0.0, 0.5, 1.0, 0.01, 0.5], 0.1);
        assert_eq!(v.unwrap(), InputVerdict::Accepted);
        let out = m.merge(0.1, &NoMotion).unwrap();
        assert!((out.ranges[360] - 1.0).abs() < 1e-4);
        assert!(m.add_scan("cam", &scan(0.2, vec![1.0; 720])).is_err());
    }

    /// Regression (mission SLAM cleared free space through walls): a camera's "nothing
    /// within 10 m" where the 20 m LiDAR's beam dropped out is not "free to 20 m".
    #[test]
    fn short_sensor_no_return_is_not_long_free_space() {
        let run = |short_no_return_inf: bool| {
            let cfg = MergerConfig {
                short_no_return_inf,
                ..MergerConfig::default()
            };
            let mut m = ScanMerger::new(cfg).unwrap();
            m.add_sensor(SensorConfig::laser("lidar", Pose3::default()))
                .unwrap();
            let cam = SensorConfig::cloud("cam", Pose3::default(), ProjectionConfig::default());
            m.add_sensor(cam).unwrap();
            let mut ranges = vec![f32::INFINITY; 720];
            ranges[95..106].fill(f32::NAN); // dropped-out beams around -130°
            m.add_scan("lidar", &scan(0.0, ranges)).unwrap();
            // Floor points only (below the height band): the camera looked and saw nothing.
            let floor = |deg: f64| {
                let a = deg.to_radians();
                [2.0 * a.cos() as f32, 2.0 * a.sin() as f32, 0.0]
            };
            m.add_cloud("cam", &[floor(-129.75), floor(0.25)], 0.0)
                .unwrap();
            m.merge(0.0, &NoMotion).unwrap().ranges.clone()
        };
        let out = run(false);
        assert!(out[100].is_nan(), "{}", out[100]);
        assert_eq!(out[360], f32::INFINITY); // the LiDAR's own "no return" stays +inf
        assert_eq!(out[200], f32::INFINITY);
        let with_inf = run(true);
        assert!(
            with_inf[95..106].contains(&f32::INFINITY),
            "{:?}",
            &with_inf[95..106]
        );
        assert!(
            !out[95..106].contains(&f32::INFINITY),
            "{:?}",
            &out[95..106]
        );
    }

    #[test]
    fn out_of_order_is_ignored() {
        let mut m = merger_with(&["a"]);
        m.add_scan("a", &scan(1.0, vec![1.0; 720])).unwrap();
        assert_eq!(
            m.add_scan("a", &scan(0.5, vec![2.0; 720])).unwrap(),
            InputVerdict::OutOfOrder
        );
        let out = m.merge(1.0, &NoMotion).unwrap();
        assert!((out.ranges[0] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn config_json_round_trip() {
        let cfg = SensorConfig {
            filters: vec![FilterConfig::Median(Default::default())],
            ..SensorConfig::cloud("cam", Pose3::default(), ProjectionConfig::default())
        };
        let j = serde_json::to_string(&cfg).unwrap();
        let back: SensorConfig = serde_json::from_str(&j).unwrap();
        assert_eq!(back, cfg);
    }
}
