//! The laser's clock against the odometry's. A scan stamped when it reached the computer
//! was taken earlier: a SICK LMS on a serial line needs about 0.1 s to send a scan, and a
//! logger stamps it on arrival, while its odometry lines carry their own times. A scan
//! then takes the odometry from after it was taken, ahead along the motion, and a matcher
//! with an odometry prior is pulled there. On ACES, the odometry at `stamp − 0.1 s` is 1.2
//! mm closer to the benchmark's reference on its sub-second relations and 15 % closer in
//! rotation than the odometry at the stamp.
//!
//! The offset is measured from the log itself, as temporal calibration does with two
//! sensors that both see the rotation: scans about `pair_span` apart are matched against
//! each other (point-to-line ICP, no prior), which gives how
//! far the robot turned between them; the odometry says the same at `stamp + δ` for every
//! δ in ±`max_offset`, and the δ that agrees best (a Huber fit) is the offset. Rotation
//! alone: a scan match fixes it in a corridor too, and it does not depend on the laser's
//! mounting. It is applied only when it is clearly nonzero (`significance` standard errors,
//! and at least `min_offset`).

use super::carmen::{LaserRecord, OdomRecord};
use crate::error::{EgmError, Result};
use crate::geometry::{normalize_angle, Pose2};
use crate::graph::RobustKernel;
use crate::grid::SlamGrid;
use crate::matching::{evaluate, IcpMatcher, PreparedScan, ScanMatcher};
use serde::Serialize;

/// A given offset beyond this (s) is refused: no logger lags a scan by seconds.
pub const MAX_TIME_OFFSET: f64 = 2.0;

/// A given offset must be finite and within ±[`MAX_TIME_OFFSET`].
pub fn check_given(offset: f64) -> Result<()> {
    if offset.is_finite() && offset.abs() <= MAX_TIME_OFFSET {
        return Ok(());
    }
    Err(EgmError::invalid(
        "laser_time_offset",
        format!("{offset} s"),
        format!("must be finite and within ±{MAX_TIME_OFFSET} s"),
    ))
}

/// How the offset is measured (the defaults serve every log).
#[derive(Debug, Clone, PartialEq)]
pub struct TimeOffsetConfig {
    /// Each scan is matched against the first scan at least this much later (s): long
    /// enough that the odometry's turn rate changes between them, short enough that
    /// the two scans see the same walls.
    pub pair_span: f64,
    /// Offsets in ±this (s) are tried, every `step` s.
    pub max_offset: f64,
    pub step: f64,
    /// A match counts only when at least this share of the second scan's points lie on
    /// walls the first scan saw (the two scans see the same place), and its turn is
    /// within `max_mismatch` (rad) of the odometry's.
    pub min_overlap: f64,
    pub max_mismatch: f64,
    /// At least this many matched pairs, or nothing is estimated; at most `max_pairs` are
    /// matched (spread over the log: 2000 pairs give ±1 ms on ACES and FR079, and a long
    /// log is read in bounded time).
    pub min_pairs: usize,
    pub max_pairs: usize,
    /// Applied when |offset| is at least this many standard errors, and at least
    /// `min_offset` s: below 10 ms the odometry moves under 5 mm at 0.5 m/s, not worth
    /// moving a log's poses for (a synthetic log on one clock reads 2 ± 0.7 ms).
    pub significance: f64,
    pub min_offset: f64,
}

impl Default for TimeOffsetConfig {
    fn default() -> Self {
        TimeOffsetConfig {
            pair_span: 0.5,
            max_offset: 0.5,
            step: 0.002,
            min_overlap: 0.5,
            max_mismatch: 0.1,
            min_pairs: 50,
            max_pairs: 4000,
            significance: 3.0,
            min_offset: 0.01,
        }
    }
}

/// One pair of scans matched against each other.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanTurn {
    pub t1: f64,
    pub t2: f64,
    /// How far the robot turned from the first scan to the second (rad), by the scans.
    pub turn: f64,
}

/// What was measured (kept beside the odometry checks in run.json).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TimeOffset {
    /// Pairs of scans whose match counted.
    pub pairs: usize,
    /// The best offset (s; negative: the scans were taken before their stamps), and its
    /// standard error; `None` when too few pairs matched.
    pub estimate: Option<f64>,
    pub std_error: Option<f64>,
    /// RMS of the odometry's turn against the scans' (deg) at no offset and at the estimate.
    pub rms_turn_at_zero_deg: Option<f64>,
    pub rms_turn_at_estimate_deg: Option<f64>,
    /// The offset the scans' odometry was taken at (s; 0: at their stamps).
    pub applied: f64,
    /// Scans whose odometry was taken again at `stamp + applied`.
    pub scans_shifted: usize,
    /// The offset was given, not measured.
    pub given: bool,
}

impl std::fmt::Display for TimeOffset {
    /// One line for a user: what was found and done.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.given {
            return write!(
                f,
                "laser time offset {:+.3} s (given): {} scans took the odometry there",
                self.applied, self.scans_shifted
            );
        }
        match (self.estimate, self.std_error) {
            (Some(e), Some(s)) => {
                write!(
                    f,
                    "laser time offset {e:+.3} ± {s:.3} s from {} scan pairs (turn RMS {:.3}° → {:.3}°)",
                    self.pairs,
                    self.rms_turn_at_zero_deg.unwrap_or(f64::NAN),
                    self.rms_turn_at_estimate_deg.unwrap_or(f64::NAN),
                )?;
                if self.scans_shifted > 0 {
                    write!(f, "; {} scans took the odometry there", self.scans_shifted)
                } else {
                    write!(f, "; not significant, odometry kept at the stamps")
                }
            }
            _ => write!(
                f,
                "laser time offset not measured ({} scan pairs matched)",
                self.pairs
            ),
        }
    }
}

/// Matches scans about `cfg.pair_span` apart (in stamp order, each pair starting where the
/// last ended): point-to-line ICP of the second scan's points against the first scan's
/// (a one-scan map of hit means, so no grid pattern pulls the match), from the odometry
/// chain's motion at their stamps.
pub fn scan_turns(
    chain: &[OdomRecord],
    lasers: &[LaserRecord],
    cfg: &TimeOffsetConfig,
) -> Vec<ScanTurn> {
    const RESOLUTION: f64 = 0.05;
    const USABLE_RANGE: f64 = 20.0;
    let icp = IcpMatcher {
        max_iterations: 30,
        ..IcpMatcher::default()
    };
    // Pairs (i, j): j the first scan `pair_span` after i, the next pair starting at j (at
    // least one scan on, whatever order the stamps run in); at most `max_pairs`, spread
    // evenly over the log.
    let mut pairs = Vec::new();
    let mut i = 0;
    while i < lasers.len() {
        let t1 = lasers[i].scan.stamp;
        let j = i + lasers[i..]
            .partition_point(|r| r.scan.stamp < t1 + cfg.pair_span)
            .max(1);
        if j >= lasers.len() {
            break;
        }
        pairs.push((i, j));
        i = j;
    }
    let keep = pairs.len().div_ceil(cfg.max_pairs.max(1));
    let mut turns = Vec::new();
    for &(i, j) in pairs.iter().step_by(keep.max(1)) {
        let (a, b, t1) = (&lasers[i], &lasers[j], lasers[i].scan.stamp);
        let (Some(oa), Some(ob)) = (
            OdomRecord::chain_at(chain, t1),
            OdomRecord::chain_at(chain, b.scan.stamp),
        ) else {
            continue;
        };
        let first = PreparedScan::new(&a.scan, &a.laser_mount, USABLE_RANGE, RESOLUTION, 0, 0.0);
        let second = PreparedScan::new(&b.scan, &b.laser_mount, USABLE_RANGE, RESOLUTION, 0, 0.0);
        if first.hits.is_empty() || second.hits.is_empty() {
            continue;
        }
        let mut grid = SlamGrid::new(RESOLUTION, icp.score.occupied_threshold);
        grid.integrate(first.origin, &first.rays, &first.ray_hit, 0.0);
        let guess = ob.relative_to(&oa);
        let m = icp.refine(&grid, &second, guess);
        let overlap =
            evaluate(&grid, &second, &m.pose, &icp.score).matched as f64 / second.hits.len() as f64;
        if m.pose.is_finite()
            && overlap >= cfg.min_overlap
            && normalize_angle(m.pose.theta - guess.theta).abs() <= cfg.max_mismatch
        {
            turns.push(ScanTurn {
                t1,
                t2: b.scan.stamp,
                turn: m.pose.theta,
            });
        }
    }
    turns
}

/// The odometry's turn from `t1 + offset` to `t2 + offset` minus the scans', per pair
/// (`None` where the chain does not reach).
fn residuals(chain: &[OdomRecord], turns: &[ScanTurn], offset: f64) -> Vec<Option<f64>> {
    let heading = |t: f64| OdomRecord::chain_at(chain, t).map(|p: Pose2| p.theta);
    turns
        .iter()
        .map(|p| {
            let (a, b) = (heading(p.t1 + offset)?, heading(p.t2 + offset)?);
            Some(normalize_angle(normalize_angle(b - a) - p.turn))
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The offset at which the odometry's turns agree best with the scans' (Huber fit, its
/// scale the residuals' MAD at no offset), with its standard error. Pairs the chain does
/// not reach at every offset tried are left out, so every offset is scored on the same.
pub fn fit(chain: &[OdomRecord], turns: &[ScanTurn], cfg: &TimeOffsetConfig) -> TimeOffset {
    let mut out = TimeOffset::default();
    let steps = (cfg.max_offset / cfg.step).round() as i64;
    let offsets: Vec<f64> = (-steps..=steps).map(|k| k as f64 * cfg.step).collect();
    let per_offset: Vec<Vec<Option<f64>>> = offsets
        .iter()
        .map(|&d| residuals(chain, turns, d))
        .collect();
    let usable: Vec<usize> = (0..turns.len())
        .filter(|&k| per_offset.iter().all(|r| r[k].is_some()))
        .collect();
    out.pairs = usable.len();
    if usable.len() < cfg.min_pairs.max(3) {
        return out;
    }
    let at = |oi: usize| -> Vec<f64> { usable.iter().filter_map(|&k| per_offset[oi][k]).collect() };
    let zero = steps as usize;
    let r0 = at(zero);
    let scale = 1.4826 * median(r0.iter().map(|r| r.abs()).collect());
    if !(scale > 0.0) {
        return out;
    }
    // Huber at 1.345 scales: 95 % of least squares' efficiency on Gaussian residuals.
    let kernel = RobustKernel::Huber { delta: 1.345 };
    let huber = |r: &[f64]| -> f64 { r.iter().map(|e| kernel.cost(e.abs() / scale)).sum() };
    let costs: Vec<f64> = (0..offsets.len()).map(|oi| huber(&at(oi))).collect();
    let best = (0..offsets.len())
        .min_by(|&a, &b| costs[a].total_cmp(&costs[b]))
        .unwrap_or(zero);
    let rb = at(best);
    // Standard error from the fit's curvature: the residuals' slope in the offset (the
    // odometry's turn-rate change across the pair), over the inliers at the best offset.
    let (lo, hi) = (best.saturating_sub(1), (best + 1).min(offsets.len() - 1));
    let (rl, rh) = (at(lo), at(hi));
    let scale_b = 1.4826 * median(rb.iter().map(|r| r.abs()).collect());
    let mut info = 0.0;
    for k in 0..rb.len() {
        if rb[k].abs() <= 3.0 * scale_b {
            let slope = (rh[k] - rl[k]) / (offsets[hi] - offsets[lo]);
            info += slope * slope;
        }
    }
    let rms = |r: &[f64]| (r.iter().map(|e| e * e).sum::<f64>() / r.len() as f64).sqrt();
    out.estimate = Some(offsets[best]);
    out.std_error = (info > 0.0).then(|| scale_b / info.sqrt());
    out.rms_turn_at_zero_deg = Some(rms(&r0).to_degrees());
    out.rms_turn_at_estimate_deg = Some(rms(&rb).to_degrees());
    out
}

impl TimeOffset {
    /// The estimate, when it is clearly nonzero, at least `min_offset`, and not at the edge
    /// of the range tried.
    pub fn significant(&self, cfg: &TimeOffsetConfig) -> Option<f64> {
        let (e, s) = (self.estimate?, self.std_error?);
        (e.abs() >= (cfg.significance * s).max(cfg.min_offset)
            && e.abs() < cfg.max_offset - 0.5 * cfg.step)
            .then_some(e)
    }
}

/// Every scan within the chain's span takes the chain at `stamp + offset`; returns how
/// many did.
pub fn shift(chain: &[OdomRecord], lasers: &mut [LaserRecord], offset: f64) -> usize {
    let mut n = 0;
    for rec in lasers.iter_mut() {
        if let Some(pose) = OdomRecord::chain_at(chain, rec.scan.stamp + offset) {
            rec.odom = pose;
            n += 1;
        }
    }
    n
}

/// For scans that took the odometry chain at their stamps: `given` applies that offset;
/// `None` measures it ([`scan_turns`], [`fit`]) and applies it when significant.
pub fn measure_and_apply(
    chain: &[OdomRecord],
    lasers: &mut [LaserRecord],
    given: Option<f64>,
    cfg: &TimeOffsetConfig,
) -> TimeOffset {
    if let Some(offset) = given {
        let scans_shifted = if offset != 0.0 {
            shift(chain, lasers, offset)
        } else {
            0
        };
        return TimeOffset {
            applied: offset,
            scans_shifted,
            given: true,
            ..TimeOffset::default()
        };
    }
    let mut out = fit(chain, &scan_turns(chain, lasers, cfg), cfg);
    if let Some(offset) = out.significant(cfg) {
        out.applied = offset;
        out.scans_shifted = shift(chain, lasers, offset);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{laser_scan, world};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// A robot on an ellipse through the synthetic room (clear of its pillars) that yaws
    /// ±0.25 rad about its path every 4 s, as a robot correcting its course does: the
    /// pose at time `t`.
    fn truth(t: f64) -> Pose2 {
        let w = std::f64::consts::TAU / 60.0;
        let (s, c) = (w * t).sin_cos();
        let yaw = 0.25 * (std::f64::consts::TAU * t / 4.0).sin();
        Pose2::new(
            5.0 + 4.0 * c,
            3.0 + 2.0 * s,
            (2.0 * c).atan2(-4.0 * s) + yaw,
        )
    }

    /// The odometry at 10 Hz (exact), and scans taken at 5 Hz but stamped `latency` s later.
    fn log(latency: f64) -> (Vec<OdomRecord>, Vec<LaserRecord>) {
        let chain = (0..1300)
            .map(|k| {
                let t = k as f64 * 0.1;
                OdomRecord {
                    stamp: t,
                    pose: truth(t),
                    tv: 0.0,
                    rv: 0.0,
                }
            })
            .collect::<Vec<_>>();
        let (w, mut rng) = (world(), ChaCha8Rng::seed_from_u64(3));
        let lasers = (0..600)
            .map(|k| {
                let taken = 1.03 + k as f64 * 0.2;
                let stamp = taken + latency;
                LaserRecord {
                    scan: laser_scan(&w, &truth(taken), stamp, &mut rng),
                    odom: OdomRecord::chain_at(&chain, stamp).expect("inside the chain"),
                    laser_mount: Pose2::IDENTITY,
                }
            })
            .collect::<Vec<_>>();
        (chain, lasers)
    }

    fn position_error(lasers: &[LaserRecord], latency: f64) -> f64 {
        let sum: f64 = lasers
            .iter()
            .map(|r| {
                let t = truth(r.scan.stamp - latency);
                (r.odom.x - t.x).hypot(r.odom.y - t.y)
            })
            .sum();
        sum / lasers.len() as f64
    }

    #[test]
    fn a_laser_that_lags_the_odometry_is_measured_and_its_scans_take_the_earlier_odometry() {
        let latency = 0.09;
        let (chain, mut lasers) = log(latency);
        let before = position_error(&lasers, latency);
        let found = measure_and_apply(&chain, &mut lasers, None, &TimeOffsetConfig::default());
        let e = found.estimate.expect("enough pairs");
        assert!((e + latency).abs() < 0.01, "{found:?}");
        assert_eq!(found.applied, e);
        assert_eq!(found.scans_shifted, lasers.len());
        assert!(found.rms_turn_at_estimate_deg < found.rms_turn_at_zero_deg);
        let after = position_error(&lasers, latency);
        assert!(
            after < 0.25 * before,
            "odometry error {before} -> {after} m"
        );
    }

    #[test]
    fn a_laser_on_the_odometry_clock_keeps_its_stamps() {
        let (chain, mut lasers) = log(0.0);
        let kept: Vec<Pose2> = lasers.iter().map(|r| r.odom).collect();
        let found = measure_and_apply(&chain, &mut lasers, None, &TimeOffsetConfig::default());
        assert!(
            found.estimate.expect("enough pairs").abs() < 0.01,
            "{found:?}"
        );
        assert_eq!(found.applied, 0.0, "{found:?}");
        assert_eq!(lasers.iter().map(|r| r.odom).collect::<Vec<_>>(), kept);
    }

    #[test]
    fn a_given_offset_is_applied_without_measuring() {
        let (chain, mut lasers) = log(0.0);
        let found = measure_and_apply(
            &chain,
            &mut lasers,
            Some(-0.1),
            &TimeOffsetConfig::default(),
        );
        assert!(found.given && found.estimate.is_none() && found.applied == -0.1);
        let r = &lasers[10];
        let want = OdomRecord::chain_at(&chain, r.scan.stamp - 0.1).expect("inside");
        assert_eq!(r.odom, want);
    }

    #[test]
    fn pairs_are_capped_and_stamps_out_of_order_end_the_walk() {
        let (chain, mut lasers) = log(0.09);
        let cfg = TimeOffsetConfig {
            max_pairs: 10,
            ..TimeOffsetConfig::default()
        };
        let capped = scan_turns(&chain, &lasers, &cfg);
        assert!(!capped.is_empty() && capped.len() <= 10, "{}", capped.len());
        // Spread over the log, not its first 10 pairs.
        assert!(capped.last().expect("pairs").t1 > 60.0, "{capped:?}");
        lasers.reverse();
        let backwards = scan_turns(&chain, &lasers, &TimeOffsetConfig::default());
        assert!(backwards.len() <= 1, "{}", backwards.len());
    }

    #[test]
    fn too_few_pairs_estimate_nothing() {
        let (chain, mut lasers) = log(0.09);
        lasers.truncate(20);
        let kept: Vec<Pose2> = lasers.iter().map(|r| r.odom).collect();
        let found = measure_and_apply(&chain, &mut lasers, None, &TimeOffsetConfig::default());
        assert!(
            found.estimate.is_none() && found.applied == 0.0,
            "{found:?}"
        );
        assert_eq!(lasers.iter().map(|r| r.odom).collect::<Vec<_>>(), kept);
        assert!(found.to_string().contains("not measured"));
    }
}
