//! CARMEN log reader: `FLASER`, `ROBOTLASER1` and `ODOM` lines; `#` comments; gzip.
//!
//! FLASER carries no field of view: its `n` beams cover [`CarmenOptions::flaser_fov`]
//! (180° unless told otherwise) as the lasers that write such logs lay them out (see
//! [`flaser_layout`]): an even count is centred (180 beams at −89.5° + i·1°, 360 at
//! −89.75° + i·0.5°), an odd count includes both ends (181 at −90° + i·1°, 361 at
//! −90° + i·0.5°). ROBOTLASER1 lines carry their own start angle, angular resolution and
//! laser pose, and every scan keeps its own layout: beam counts may change within a log.
//! No-return readings are the sensor's maximum: unless the caller gives `range_max`, it is
//! derived robustly (see [`RangeMaxChoice`]): readings beyond twice the 99th percentile of
//! the scans' maxima are spikes; below that, the largest value that is the maximum of at
//! least 1% of the scans is the sensor's no-return value and becomes `range_max` (REP 117:
//! such readings are "no hit"); without one, `range_max` lies just above the largest
//! non-spike reading (every reading up to it is a hit). Spikes lie beyond `range_max`, so
//! they are never hits. The choice is kept in [`CarmenLog::range_max_choice`].

use super::held_odometry::{self, HeldOdometry};
use super::time_offset::{self, TimeOffset, TimeOffsetConfig};
use super::unsigned_odometry::{self, OdometryCheck};
use crate::error::{EgmError, Result};
use crate::geometry::Pose2;
use crate::scan::LaserScan;
use std::path::{Path, PathBuf};

/// One laser reading with the odometry at its time, in file order (the acquisition order:
/// some logs have timestamps that run backwards).
#[derive(Debug, Clone)]
pub struct LaserRecord {
    pub scan: LaserScan,
    /// Raw odometry pose of the robot at the scan's time.
    pub odom: Pose2,
    /// The laser's mounting in `base_link`.
    pub laser_mount: Pose2,
}

#[cfg(test)]
impl LaserRecord {
    /// A one-beam scan at `t` with odometry `odom` (the odometry modules' tests).
    pub(crate) fn one_beam(t: f64, odom: Pose2) -> LaserRecord {
        LaserRecord {
            scan: LaserScan {
                stamp: t,
                angle_min: 0.0,
                angle_increment: 0.1,
                range_min: 0.0,
                range_max: 10.0,
                ranges: vec![1.0],
            },
            odom,
            laser_mount: Pose2::IDENTITY,
        }
    }
}

#[derive(Debug, Clone)]
pub struct OdomRecord {
    pub stamp: f64,
    pub pose: Pose2,
    pub tv: f64,
    pub rv: f64,
}

impl OdomRecord {
    /// The pose of an ODOM chain (stamps in increasing order) at `t`, interpolated
    /// between the last line at or before it and the first after it; `None` outside the
    /// chain's span.
    pub fn chain_at(chain: &[OdomRecord], t: f64) -> Option<Pose2> {
        let k = chain.partition_point(|r| r.stamp <= t);
        (k > 0 && k < chain.len()).then(|| {
            let (a, b) = (&chain[k - 1], &chain[k]);
            // b.stamp > t >= a.stamp: the interval is never empty
            a.pose
                .interpolate(&b.pose, (t - a.stamp) / (b.stamp - a.stamp))
        })
    }
}

#[derive(Debug, Clone, Default)]
pub struct CarmenLog {
    pub lasers: Vec<LaserRecord>,
    pub odometry: Vec<OdomRecord>,
    /// Lines of kinds this reader skips (e.g. `PARAM`, `TRUEPOS`), counted by kind.
    pub skipped: Vec<(String, usize)>,
    /// How the FLASER scans' `range_max` was chosen (`None`: no FLASER scans).
    pub range_max_choice: Option<RangeMaxChoice>,
    /// The ODOM poses checked against their velocities (and repaired when they integrated
    /// the unsigned speed): see [`super::unsigned_odometry`].
    pub odometry_check: OdometryCheck,
    /// Whether the scans carried held odometry samples (and took the odometry at their
    /// stamp instead): see [`super::held_odometry`]. Not checked when the odometry was
    /// rebuilt above (that gives every scan the chain at its stamp already).
    pub held_odometry: HeldOdometry,
    /// The laser's clock against the odometry's, measured (or given) when the scans took
    /// the ODOM chain at their stamps above: see [`super::time_offset`]. `None` when they
    /// kept the odometry they were written with.
    pub time_offset: Option<TimeOffset>,
}

/// The `range_max` given to scans whose lines do not declare one, and why.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RangeMaxChoice {
    pub value: f32,
    /// "given" (by the caller), "saturation" (the no-return value found in the log) or
    /// "above_largest" (no such value: every reading is a hit).
    pub source: &'static str,
    /// Scans whose maximum is `value` (for "saturation").
    pub scans_at_value: usize,
    pub scans: usize,
    /// Readings beyond `value` (spikes; read as no return).
    pub readings_above: usize,
}

#[derive(Debug, Clone)]
pub struct CarmenOptions {
    /// The sensor's no-return value; `None` derives it from the log (see module docs).
    pub range_max: Option<f32>,
    /// Field of view of FLASER/RLASER scans (rad), which the lines do not record; in
    /// (0, 2π]. ROBOTLASER1 lines use their own.
    pub flaser_fov: f64,
    /// The most memory (MiB) the parsed log may take; a longer log is refused at the line
    /// that crosses it, with the estimate, before it takes the machine.
    pub memory_limit_mib: f64,
    /// Rebuild the odometry when its poses integrated the unsigned speed (reversals
    /// written as forward travel; see [`super::unsigned_odometry`]), and give scans that
    /// carry held odometry samples the odometry at their stamp (see
    /// [`super::held_odometry`]). Off: only checked.
    pub repair_odometry: bool,
    /// The laser's clock against the odometry's (s): scans that take the ODOM chain at
    /// their stamps (see `repair_odometry`) take it at `stamp + offset`. `None` measures it
    /// from the log and applies it when it is clearly nonzero ([`super::time_offset`]);
    /// `Some(0.0)` keeps the stamps.
    pub laser_time_offset: Option<f64>,
}

impl Default for CarmenOptions {
    fn default() -> Self {
        CarmenOptions {
            range_max: None,
            flaser_fov: std::f64::consts::PI,
            memory_limit_mib: 4096.0,
            repair_odometry: true,
            laser_time_offset: None,
        }
    }
}

impl CarmenOptions {
    pub fn validate(&self) -> Result<()> {
        let fov = self.flaser_fov;
        if !(fov.is_finite() && fov > 0.0 && fov <= std::f64::consts::TAU + 1e-9) {
            return Err(EgmError::invalid(
                "flaser_fov",
                format!("{fov} rad ({} deg)", fov.to_degrees()),
                "the field of view must be finite, > 0 and <= 360 degrees",
            ));
        }
        if let Some(r) = self.range_max {
            crate::check::positive("range_max", r)?;
        }
        if let Some(t) = self.laser_time_offset {
            time_offset::check_given(t)?;
        }
        crate::check::positive("memory_limit_mib", self.memory_limit_mib)
    }
}

/// `(angle_min, angle_increment)` of `n` beams over a field of view `fov` (rad), centred on
/// the laser's x axis: an even count is centred in the field (beam i at
/// −fov/2 + (i + ½)·fov/n, as 180- and 360-beam lasers lay out their readings), an odd
/// count includes both ends (beam i at −fov/2 + i·fov/(n − 1), as 181- and 361-beam
/// lasers do). One beam looks straight ahead.
pub fn flaser_layout(n: usize, fov: f64) -> (f32, f32) {
    if n <= 1 {
        return (0.0, fov as f32);
    }
    if n.is_multiple_of(2) {
        let inc = fov / n as f64;
        ((-0.5 * fov + 0.5 * inc) as f32, inc as f32)
    } else {
        let inc = fov / (n - 1) as f64;
        ((-0.5 * fov) as f32, inc as f32)
    }
}

/// Reads a CARMEN log file line by line (see [`super::for_each_line`]): the file is never
/// held whole, only the parsed log, within [`CarmenOptions::memory_limit_mib`].
pub fn read_carmen(path: &Path, options: &CarmenOptions) -> Result<CarmenLog> {
    let mut parser = Parser::new(path, options)?;
    super::for_each_line(path, super::MAX_LINE_BYTES, |n, line| parser.line(n, line))?;
    parser.finish()
}

/// [`read_carmen`] on a log already in memory (`path` names it in errors).
pub fn parse_carmen(text: &str, path: &Path, options: &CarmenOptions) -> Result<CarmenLog> {
    let mut parser = Parser::new(path, options)?;
    for (i, line) in text.lines().enumerate() {
        parser.line(i + 1, line)?;
    }
    parser.finish()
}

struct Tokens<'a> {
    path: &'a Path,
    line: usize,
    it: std::str::SplitAsciiWhitespace<'a>,
}

impl<'a> Tokens<'a> {
    fn err(&self, token: &str, reason: impl Into<String>) -> EgmError {
        EgmError::Parse {
            path: self.path.to_path_buf(),
            line: self.line,
            token: token.to_string(),
            reason: reason.into(),
        }
    }
    fn next_str(&mut self, what: &str) -> Result<&'a str> {
        let line = self.line;
        let path: PathBuf = self.path.to_path_buf();
        self.it.next().ok_or_else(|| EgmError::Parse {
            path,
            line,
            token: String::new(),
            reason: format!("line ends before {what}"),
        })
    }
    fn f64(&mut self, what: &str) -> Result<f64> {
        let t = self.next_str(what)?;
        let v: f64 = t
            .parse()
            .map_err(|_| self.err(t, format!("{what} is not a number")))?;
        Ok(v)
    }
    fn finite(&mut self, what: &str) -> Result<f64> {
        let t = self.next_str(what)?;
        match t.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.err(t, format!("{what} must be a finite number"))),
        }
    }
    fn count(&mut self, what: &str) -> Result<usize> {
        let t = self.next_str(what)?;
        t.parse::<usize>()
            .map_err(|_| self.err(t, format!("{what} must be a non-negative integer")))
    }
    fn ranges(&mut self, n: usize) -> Result<Vec<f32>> {
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            // NaN/inf are legal readings (REP 117); anything unparsable is not. The field
            // name is only formatted on error: this loop reads millions of tokens.
            let t = self
                .it
                .next()
                .ok_or_else(|| self.err("", format!("line ends before range {i}")))?;
            let v: f64 = t
                .parse()
                .map_err(|_| self.err(t, format!("range {i} is not a number")))?;
            out.push(v as f32);
        }
        Ok(out)
    }
}

/// Memory of one parsed scan of `n` readings.
fn laser_bytes(n: usize) -> usize {
    n * std::mem::size_of::<f32>() + std::mem::size_of::<LaserRecord>()
}

fn check_count(t: &Tokens, n: usize, what: &str) -> Result<()> {
    if n == 0 || n > 100_000 {
        return Err(t.err(
            &n.to_string(),
            format!("{what} must be between 1 and 100000"),
        ));
    }
    Ok(())
}

/// The log as it is read, one line at a time.
struct Parser<'p> {
    path: &'p Path,
    options: &'p CarmenOptions,
    log: CarmenLog,
    skipped: std::collections::BTreeMap<String, usize>,
    /// Per scan, the range_max its line declares (ROBOTLASER1) or `None` (FLASER: set once
    /// the whole log has been read).
    fov_of_scan: Vec<Option<f32>>,
    /// Estimated bytes of the parsed log so far.
    bytes: f64,
}

impl<'p> Parser<'p> {
    fn new(path: &'p Path, options: &'p CarmenOptions) -> Result<Self> {
        options.validate()?;
        Ok(Parser {
            path,
            options,
            log: CarmenLog::default(),
            skipped: Default::default(),
            fov_of_scan: Vec::new(),
            bytes: 0.0,
        })
    }

    /// Counts a record of `bytes` against the memory bound.
    fn account(&mut self, line: usize, bytes: usize) -> Result<()> {
        self.bytes += bytes as f64;
        let limit = self.options.memory_limit_mib * 1048576.0;
        if self.bytes > limit {
            return Err(EgmError::BadFile {
                path: self.path.to_path_buf(),
                reason: format!(
                    "line {line}: the log read so far needs about {:.0} MiB, more than \
                     memory_limit_mib {:.0} (EGM_MEMORY_LIMIT_MIB raises it)",
                    self.bytes / 1048576.0,
                    self.options.memory_limit_mib
                ),
            });
        }
        Ok(())
    }

    fn line(&mut self, number: usize, raw: &str) -> Result<()> {
        let (path, options) = (self.path, self.options);
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            return Ok(());
        }
        let mut t = Tokens {
            path,
            line: number,
            it: line.split_ascii_whitespace(),
        };
        let kind = t.next_str("the message kind")?;
        match kind {
            "FLASER" | "RLASER" => {
                let n = t.count("the beam count")?;
                check_count(&t, n, "the beam count")?;
                self.account(number, laser_bytes(n))?;
                let ranges = t.ranges(n)?;
                let _laser = (t.finite("x")?, t.finite("y")?, t.finite("theta")?);
                let odom = Pose2::new(
                    t.finite("odom_x")?,
                    t.finite("odom_y")?,
                    t.finite("odom_theta")?,
                );
                let stamp = t.finite("ipc_timestamp")?;
                let (angle_min, angle_increment) = flaser_layout(n, options.flaser_fov);
                self.log.lasers.push(LaserRecord {
                    scan: LaserScan {
                        stamp,
                        angle_min,
                        angle_increment,
                        range_min: 0.0,
                        range_max: f32::INFINITY,
                        ranges,
                    },
                    odom,
                    laser_mount: Pose2::IDENTITY,
                });
                self.fov_of_scan.push(None);
            }
            "ROBOTLASER1" => {
                let _laser_type = t.f64("laser_type")?;
                let start_angle = t.finite("start_angle")? as f32;
                let fov = t.finite("field_of_view")? as f32;
                let res = t.finite("angular_resolution")? as f32;
                let max_range = t.finite("maximum_range")? as f32;
                let _accuracy = t.f64("accuracy")?;
                let _remission_mode = t.f64("remission_mode")?;
                let n = t.count("num_readings")?;
                check_count(&t, n, "num_readings")?;
                self.account(number, laser_bytes(n))?;
                let ranges = t.ranges(n)?;
                let nrem = t.count("num_remissions")?;
                for k in 0..nrem {
                    t.f64(&format!("remission {k}"))?;
                }
                let laser = Pose2::new(
                    t.finite("laser_x")?,
                    t.finite("laser_y")?,
                    t.finite("laser_theta")?,
                );
                let robot = Pose2::new(
                    t.finite("robot_x")?,
                    t.finite("robot_y")?,
                    t.finite("robot_theta")?,
                );
                for what in [
                    "tv",
                    "rv",
                    "forward_safety_dist",
                    "side_safety_dist",
                    "turn_axis",
                ] {
                    t.f64(what)?;
                }
                let stamp = t.finite("ipc_timestamp")?;
                // The recorded resolution is the beams' spacing (the field of view divided
                // by n − 1 is off when the laser rounds its own fov); a log without one
                // (0) falls back to the field of view.
                let inc = if res > 0.0 {
                    res
                } else if fov > 0.0 && n > 1 {
                    fov / (n - 1) as f32
                } else {
                    return Err(t.err(
                        &res.to_string(),
                        "angular_resolution must be > 0 (or field_of_view > 0 with 2+ beams)",
                    ));
                };
                if inc as f64 * (n - 1) as f64 > std::f64::consts::TAU + 1e-3 {
                    return Err(t.err(
                        &res.to_string(),
                        format!("{n} beams at this angular_resolution span more than 360 degrees"),
                    ));
                }
                self.log.lasers.push(LaserRecord {
                    scan: LaserScan {
                        stamp,
                        angle_min: start_angle,
                        angle_increment: inc,
                        range_min: 0.0,
                        range_max: max_range,
                        ranges,
                    },
                    odom: robot,
                    laser_mount: laser.relative_to(&robot),
                });
                self.fov_of_scan.push(Some(max_range));
            }
            "ODOM" => {
                let pose = Pose2::new(t.finite("x")?, t.finite("y")?, t.finite("theta")?);
                let tv = t.finite("tv")?;
                let rv = t.finite("rv")?;
                let _accel = t.f64("accel")?;
                let stamp = t.finite("ipc_timestamp")?;
                self.account(number, std::mem::size_of::<OdomRecord>())?;
                self.log.odometry.push(OdomRecord {
                    stamp,
                    pose,
                    tv,
                    rv,
                });
            }
            other => *self.skipped.entry(other.to_string()).or_default() += 1,
        }
        Ok(())
    }

    fn finish(self) -> Result<CarmenLog> {
        let Parser {
            path,
            options,
            mut log,
            skipped,
            fov_of_scan,
            ..
        } = self;
        if log.lasers.is_empty() {
            return Err(EgmError::BadFile {
                path: path.to_path_buf(),
                reason: "no laser messages (FLASER, RLASER or ROBOTLASER1) in the log".into(),
            });
        }
        let flaser: Vec<&LaserRecord> = log
            .lasers
            .iter()
            .zip(&fov_of_scan)
            .filter(|(_, own)| own.is_none())
            .map(|(r, _)| r)
            .collect();
        let choice = match options.range_max {
            Some(r) => RangeMaxChoice {
                value: r,
                source: "given",
                scans_at_value: 0,
                scans: flaser.len(),
                readings_above: count_above(&flaser, r),
            },
            None => derive_range_max(&flaser),
        };
        let range_max = choice.value;
        if !flaser.is_empty() {
            log.range_max_choice = Some(choice);
        }
        for (rec, own) in log.lasers.iter_mut().zip(&fov_of_scan) {
            if own.is_none() {
                rec.scan.range_max = range_max;
            }
        }
        log.skipped = skipped.into_iter().collect();
        log.odometry_check = if options.repair_odometry {
            unsigned_odometry::check_and_repair(&mut log.odometry, &mut log.lasers)
        } else {
            unsigned_odometry::check(&log.odometry)
        };
        if !log.odometry_check.repaired {
            log.held_odometry = if options.repair_odometry {
                held_odometry::check_and_interpolate(&log.odometry, &mut log.lasers)
            } else {
                held_odometry::check(&log.odometry, &log.lasers)
            };
        }
        if log.odometry_check.repaired || log.held_odometry.scans_interpolated > 0 {
            log.time_offset = Some(time_offset::measure_and_apply(
                &log.odometry,
                &mut log.lasers,
                options.laser_time_offset,
                &TimeOffsetConfig::default(),
            ));
        }
        Ok(log)
    }
}

fn count_above(lasers: &[&LaserRecord], v: f32) -> usize {
    lasers
        .iter()
        .map(|l| {
            l.scan
                .ranges
                .iter()
                .filter(|&&r| r.is_finite() && r > v)
                .count()
        })
        .sum()
}

/// The log's no-return value, robust to rare corrupt spikes (see the module docs).
fn derive_range_max(lasers: &[&LaserRecord]) -> RangeMaxChoice {
    let n = lasers.len();
    let scan_max = |l: &LaserRecord, cap: f32| {
        l.scan
            .ranges
            .iter()
            .copied()
            .filter(|r| r.is_finite() && *r <= cap)
            .fold(0.0f32, f32::max)
    };
    let mut maxima: Vec<f32> = lasers.iter().map(|l| scan_max(l, f32::MAX)).collect();
    maxima.sort_by(f32::total_cmp);
    let p99 = maxima
        .get(((n.saturating_sub(1)) as f64 * 0.99) as usize)
        .copied()
        .unwrap_or(0.0);
    let cutoff = 2.0 * p99.max(0.5);
    // The scans' maxima without the spikes, and how many scans end at each.
    let mut kept: Vec<f32> = lasers.iter().map(|l| scan_max(l, cutoff)).collect();
    kept.sort_by(f32::total_cmp);
    let mut saturation = None;
    let mut i = 0;
    while i < kept.len() {
        let mut j = i;
        while j < kept.len() && kept[j] == kept[i] {
            j += 1;
        }
        if kept[i] > 0.0 && (j - i) * 100 >= n {
            saturation = Some((kept[i], j - i));
        }
        i = j;
    }
    match saturation {
        Some((v, k)) => RangeMaxChoice {
            value: v,
            source: "saturation",
            scans_at_value: k,
            scans: n,
            readings_above: count_above(lasers, v),
        },
        None => {
            let top = kept.last().copied().unwrap_or(0.0);
            let v = top.max(1.0) * 1.0001;
            RangeMaxChoice {
                value: v,
                source: "above_largest",
                scans_at_value: 0,
                scans: n,
                readings_above: count_above(lasers, v),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<CarmenLog> {
        parse_carmen(s, Path::new("t.clf"), &CarmenOptions::default())
    }

    #[test]
    fn flaser_layout_is_centred_180_degrees() {
        let log = parse("FLASER 4 1 2 3 4 0 0 0 1 2 0.5 10.0 h 10.0\n").expect("parses");
        let s = &log.lasers[0].scan;
        let deg = |a: f32| a.to_degrees();
        assert!((deg(s.angle_min) + 67.5).abs() < 1e-4);
        assert!((deg(s.angle_max()) - 67.5).abs() < 1e-4);
        assert_eq!(log.lasers[0].odom, Pose2::new(1.0, 2.0, 0.5));
        assert_eq!(s.stamp, 10.0);
    }

    #[test]
    fn bad_token_names_file_line_and_token() {
        let e = parse("# c\nFLASER 2 1.0 x2 0 0 0 0 0 0 1 h 1\n").expect_err("must fail");
        let msg = e.to_string();
        assert!(msg.contains("t.clf:2"), "{msg}");
        assert!(msg.contains("\"x2\""), "{msg}");
    }

    #[test]
    fn truncated_line_is_an_error() {
        let e = parse("FLASER 3 1.0 2.0\n").expect_err("must fail");
        assert!(e.to_string().contains("line ends before"), "{e}");
    }

    #[test]
    fn empty_log_is_an_error() {
        let e = parse("# nothing\nODOM 0 0 0 0 0 0 1 h 1\n").expect_err("must fail");
        assert!(e.to_string().contains("no laser messages"), "{e}");
    }

    #[test]
    fn max_reading_becomes_no_return() {
        let mut s = String::new();
        for k in 0..10 {
            s += &format!("FLASER 3 1.0 81.9 2.0 0 0 0 0 0 0 {k} h {k}\n");
        }
        let log = parse(&s).expect("parses");
        let scan = &log.lasers[0].scan;
        assert_eq!(scan.range_max, 81.9);
        assert!(!scan.is_hit(81.9) && scan.is_hit(2.0));
    }

    #[test]
    fn robotlaser1_reads_mount_start_angle_and_recorded_resolution() {
        // fov 3.0 over 3 beams would give 1.5 rad; the line records 0.01 rad per beam.
        let line = "ROBOTLASER1 0 -1.5 3.0 0.01 30 0.01 0 3 1 2 3 0 0.1 0 0 0 0 0 0 0 0.5 0.5 0 7.0 h 7.0\n";
        let log = parse(line).expect("parses");
        let r = &log.lasers[0];
        assert!((r.scan.angle_increment - 0.01).abs() < 1e-7);
        assert!((r.scan.angle_min + 1.5).abs() < 1e-7);
        assert!((r.laser_mount.x - 0.1).abs() < 1e-9);
        assert_eq!(r.scan.range_max, 30.0);
    }

    #[test]
    fn robotlaser1_without_resolution_falls_back_to_its_fov() {
        let line =
            "ROBOTLASER1 0 -1.5 3.0 0 30 0.01 0 3 1 2 3 0 0 0 0 0 0 0 0 0 0.5 0.5 0 7.0 h 7.0\n";
        let log = parse(line).expect("parses");
        assert!((log.lasers[0].scan.angle_increment - 1.5).abs() < 1e-6);
        let bad =
            "ROBOTLASER1 0 -1.5 0 0 30 0.01 0 3 1 2 3 0 0 0 0 0 0 0 0 0 0.5 0.5 0 7.0 h 7.0\n";
        let e = parse(bad).expect_err("no resolution, no fov");
        assert!(e.to_string().contains("angular_resolution"), "{e}");
        let wide =
            "ROBOTLASER1 0 -1.5 3.0 4.0 30 0.01 0 3 1 2 3 0 0 0 0 0 0 0 0 0 0.5 0.5 0 7.0 h 7.0\n";
        let e = parse(wide).expect_err("3 beams 4 rad apart");
        assert!(e.to_string().contains("360 degrees"), "{e}");
    }

    fn deg_layout(n: usize, fov_deg: f64) -> (f64, f64) {
        let (a, i) = flaser_layout(n, fov_deg.to_radians());
        ((a as f64).to_degrees(), (i as f64).to_degrees())
    }

    #[test]
    fn flaser_layouts_even_centred_odd_with_both_ends() {
        for (n, first, inc) in [
            (180, -89.5, 1.0),
            (360, -89.75, 0.5),
            (181, -90.0, 1.0),
            (361, -90.0, 0.5),
            (720, -89.875, 0.25),
        ] {
            let (a, i) = deg_layout(n, 180.0);
            assert!(
                (a - first).abs() < 1e-4 && (i - inc).abs() < 1e-5,
                "{n}: {a} {i}"
            );
            // Symmetric about the x axis.
            let last = a + i * (n - 1) as f64;
            assert!((last + a).abs() < 1e-3, "{n}: last beam {last}");
        }
        let (a, i) = deg_layout(270, 270.0);
        assert!((a + 134.5).abs() < 1e-4 && (i - 1.0).abs() < 1e-5);
        assert_eq!(deg_layout(1, 180.0).0, 0.0);
    }

    #[test]
    fn mixed_layouts_keep_their_own_geometry() {
        let flaser = |n: usize, k: usize| {
            let r = vec!["2.0"; n].join(" ");
            format!("FLASER {n} {r} 0 0 0 0 0 0 {k} h {k}\n")
        };
        let mut s = flaser(180, 1) + &flaser(181, 2) + &flaser(361, 3);
        let r = vec!["2.0"; 91].join(" ");
        s += &format!(
            "ROBOTLASER1 0 -0.75 1.5708 0.0174533 30 0.01 0 91 {r} 0 0.2 0 0 0 0 0 0 0 0 0 0 4 h 4\n"
        );
        let log = parse(&s).expect("mixed layouts parse");
        let got: Vec<(usize, f32, f32)> = log
            .lasers
            .iter()
            .map(|l| (l.scan.len(), l.scan.angle_min, l.scan.angle_increment))
            .collect();
        let d = |x: f64| x.to_radians() as f32;
        let want = [
            (180, d(-89.5), d(1.0)),
            (181, d(-90.0), d(1.0)),
            (361, d(-90.0), d(0.5)),
            (91, -0.75, 0.0174533),
        ];
        for (g, w) in got.iter().zip(&want) {
            assert_eq!(g.0, w.0);
            assert!(
                (g.1 - w.1).abs() < 1e-6 && (g.2 - w.2).abs() < 1e-7,
                "{g:?} vs {w:?}"
            );
        }
        assert!((log.lasers[3].laser_mount.x - 0.2).abs() < 1e-9);
    }

    #[test]
    fn fov_override_applies_to_flaser_and_bad_values_are_errors() {
        let line = "FLASER 3 1 2 3 0 0 0 0 0 0 1 h 1\n";
        let opts = CarmenOptions {
            flaser_fov: 100f64.to_radians(),
            ..Default::default()
        };
        let log = parse_carmen(line, Path::new("t.clf"), &opts).expect("parses");
        let s = &log.lasers[0].scan;
        assert!((s.angle_min.to_degrees() + 50.0).abs() < 1e-4);
        assert!((s.angle_max().to_degrees() - 50.0).abs() < 1e-4);
        for fov in [0.0, -1.0, f64::NAN, f64::INFINITY, 7.0] {
            let opts = CarmenOptions {
                flaser_fov: fov,
                ..Default::default()
            };
            let e = parse_carmen(line, Path::new("t.clf"), &opts).expect_err("bad fov");
            assert!(e.to_string().contains("flaser_fov"), "{e}");
        }
    }

    #[test]
    fn a_laser_time_offset_must_be_finite_and_within_two_seconds() {
        let line = "FLASER 3 1 2 3 0 0 0 0 0 0 1 h 1\n";
        for t in [f64::NAN, f64::INFINITY, 2.5, -3.0] {
            let opts = CarmenOptions {
                laser_time_offset: Some(t),
                ..Default::default()
            };
            let e = parse_carmen(line, Path::new("t.clf"), &opts).expect_err("bad offset");
            assert!(e.to_string().contains("laser_time_offset"), "{e}");
        }
        let opts = CarmenOptions {
            laser_time_offset: Some(-0.1),
            ..Default::default()
        };
        assert!(parse_carmen(line, Path::new("t.clf"), &opts).is_ok());
    }

    /// Regression (issue 15): a few corrupt spikes made the largest reading the no-return
    /// value's stand-in, so every real no-return became a far hit.
    #[test]
    fn rare_spikes_do_not_move_range_max() {
        let mut s = String::new();
        for k in 0..300 {
            let spike = if k % 100 == 7 { 500.0 } else { 2.5 };
            s += &format!("FLASER 4 1.0 81.9 {spike} 3.0 0 0 0 0 0 0 {k} h {k}\n");
        }
        let log = parse(&s).expect("parses");
        let c = log.range_max_choice.clone().expect("choice");
        assert_eq!(
            (c.value, c.source, c.readings_above),
            (81.9, "saturation", 3)
        );
        let scan = &log.lasers[7].scan;
        assert!(!scan.is_hit(81.9) && !scan.is_hit(500.0) && scan.is_hit(3.0));
        // Without a saturation value, spikes still stay beyond range_max.
        let mut s = String::new();
        for k in 0..300 {
            let far = if k == 5 { 1e6 } else { 4.0 + k as f64 * 0.001 };
            s += &format!("FLASER 3 1.0 {far} 2.0 0 0 0 0 0 0 {k} h {k}\n");
        }
        let c = parse(&s).expect("parses").range_max_choice.expect("choice");
        assert_eq!(c.source, "above_largest");
        assert!(
            c.value > 4.29 && c.value < 4.31 && c.readings_above == 1,
            "{c:?}"
        );
    }

    fn temp_log(name: &str, bytes: &[u8]) -> PathBuf {
        let p = std::env::temp_dir().join(format!("egm-carmen-{}-{name}", std::process::id()));
        std::fs::write(&p, bytes).expect("write temp log");
        p
    }

    #[test]
    fn streamed_file_reads_as_the_text_does_plain_and_gzipped() {
        let text = "# c\nODOM 0 0 0 0 0 0 1.0 h 1.0\nFLASER 3 1 2 3 0 0 0 0.1 0 0 1.5 h 1.5\n\
                    PARAM x 1\nFLASER 3 2 2 2 0 0 0 0.2 0 0 2.0 h 2.0";
        let want = parse(text).expect("parses");
        let plain = temp_log("plain.clf", text.as_bytes());
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        std::io::Write::write_all(&mut gz, text.as_bytes()).expect("gzip");
        let gzipped = temp_log("gz.clf", &gz.finish().expect("gzip"));
        for p in [plain, gzipped] {
            let got = read_carmen(&p, &CarmenOptions::default()).expect("reads");
            assert_eq!(got.lasers.len(), 2);
            assert_eq!(got.odometry.len(), 1);
            assert_eq!(got.skipped, want.skipped);
            for (a, b) in got.lasers.iter().zip(&want.lasers) {
                assert_eq!(a.scan.ranges, b.scan.ranges);
                assert_eq!(a.scan.range_max, b.scan.range_max);
                assert_eq!(a.odom, b.odom);
            }
            std::fs::remove_file(&p).ok();
        }
    }

    #[test]
    fn a_log_beyond_the_memory_bound_stops_at_the_line_that_crosses_it() {
        let line = format!(
            "FLASER 1000 {} 0 0 0 0 0 0 1.0 h 1.0\n",
            "1.0 ".repeat(1000)
        );
        let p = temp_log("big.clf", line.repeat(300).as_bytes());
        let opts = CarmenOptions {
            memory_limit_mib: 1.0, // ~4 kB a scan: the bound falls in line 250 or so
            ..Default::default()
        };
        let e = read_carmen(&p, &opts)
            .expect_err("over the bound")
            .to_string();
        assert!(
            e.contains("memory_limit_mib 1") && e.contains("line 2"),
            "{e}"
        );
        assert!(read_carmen(&p, &CarmenOptions::default()).is_ok());
        std::fs::remove_file(&p).ok();
    }

    #[test]
    fn binary_and_endless_lines_are_refused_with_their_line_number() {
        let p = temp_log("nul.clf", b"ODOM 0 0 0 0 0 0 1 h 1\nFLA\0SER\n");
        let e = read_carmen(&p, &CarmenOptions::default())
            .expect_err("binary")
            .to_string();
        assert!(e.contains("line 2") && e.contains("NUL"), "{e}");
        std::fs::remove_file(&p).ok();
        let mut seen = 0;
        let p = temp_log("long.clf", &vec![b'1'; 5000]);
        let e = crate::io::for_each_line(&p, 4096, |_, _| {
            seen += 1;
            Ok(())
        })
        .expect_err("too long")
        .to_string();
        assert!(e.contains("line 1") && e.contains("longer than"), "{e}");
        assert_eq!(seen, 0);
        std::fs::remove_file(&p).ok();
    }
}
