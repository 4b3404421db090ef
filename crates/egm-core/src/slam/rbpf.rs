//! The particle filter (the paper's Algorithm 1 over GMapping's structure).

use super::config::{ResamplingPolicy, SlamConfig};
use super::loop_search::{search_loop, KeyframeScan, Pending};
use super::plausibility::{Admission, InputReport, OdometryGate};
use super::resampling::{effective_sample_size, normalize_log_weights, resample};
use super::trajectory::TrajectoryNode;
use crate::error::Result;
use crate::geometry::{normalize_angle, Pose2};
use crate::grid::{OccupancyMap, SlamGrid};
use crate::io::tum::StampedPose;
use crate::matching::{MatchResult, MatcherConfig, PreparedScan};
use crate::scan::LaserScan;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;
use std::sync::Arc;

#[derive(Clone)]
pub struct Particle {
    pub pose: Pose2,
    /// Log-likelihood accumulated since the last resampling.
    pub log_weight: f64,
    pub map: SlamGrid,
    node: Arc<TrajectoryNode>,
}

/// What one filter update did (written to run.json).
#[derive(Debug, Clone, Serialize)]
pub struct UpdateStats {
    pub scan_index: usize,
    pub stamp: f64,
    pub n_eff: f64,
    pub resampled: bool,
    pub best_score: f64,
    pub mean_score: f64,
    /// Particles whose match scored below `minimum_score` and kept the odometry pose.
    pub fallbacks: usize,
    pub jittered: usize,
    /// Mean score evaluations per particle spent by the matcher.
    pub mean_evaluations: f64,
    /// Spread of the particles before matching (the proposal's prior): RMS distance of
    /// the positions from their mean (m) and RMS heading deviation (rad).
    pub spread_xy: f64,
    pub spread_theta: f64,
    /// The same after matching.
    pub matched_spread_xy: f64,
    pub matched_spread_theta: f64,
    /// Mean over particles of the fraction of matched beams that found a map point.
    pub matched_fraction: f64,
    /// The filter had lost the scan and the update was matched again with the heading
    /// search ([`crate::slam::RescueConfig`]); `best_score` is then the rescued one.
    pub rescued: bool,
    /// The filter had lost the scan, but the heading search did not explain the loss (its
    /// best stayed below the bound), so the climbs' matches were kept.
    pub rescue_declined: bool,
    /// The best particle was back where its path passed long ago and its scan fitted the
    /// old keyframes elsewhere ([`crate::slam::LoopSearchConfig`]); the filter moved there
    /// when `moved` (the finding confirmed by the updates before).
    pub loop_closure: Option<LoopClosure>,
    pub seconds: f64,
}

/// A loop the filter's loop search closed in one update.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct LoopClosure {
    /// The correction that moved the best particle, in its frame (m, rad).
    pub shift_xy: f64,
    pub shift_theta: f64,
    /// Mean cell probability of the scan on the old keyframes' grid where it was found,
    /// and the best of it near the best particle's pose before.
    pub score: f64,
    pub score_near: f64,
    /// The part of the shift (m) left out along a direction the fit runs on in.
    pub left_along: f64,
    /// The share of the scan's points in space the old keyframes saw free, at the best
    /// particle's pose and where it was found; a place with more of them than `max_free_excess`
    /// allows is not taken (`moved` false, `confirmations` 0).
    pub free_here: f64,
    pub free_there: f64,
    /// How many consecutive updates have found this loop (with agreeing corrections),
    /// this one included, and whether that was enough to move the filter.
    pub confirmations: usize,
    pub moved: bool,
}

/// What [`Slam::rescue`] did in one update.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Rescue {
    NotNeeded,
    /// Lost, but the heading search did not bring the score back: the climbs stood.
    Declined,
    Taken,
}

/// RMS distance of the poses from their mean position, and RMS heading deviation from
/// their circular mean.
fn spread(poses: impl Iterator<Item = Pose2> + Clone) -> (f64, f64) {
    let n = poses.clone().count().max(1) as f64;
    let (mut sx, mut sy, mut ss, mut sc) = (0.0, 0.0, 0.0, 0.0);
    for p in poses.clone() {
        sx += p.x;
        sy += p.y;
        ss += p.theta.sin();
        sc += p.theta.cos();
    }
    let (mx, my, mt) = (sx / n, sy / n, ss.atan2(sc));
    let (mut dxy, mut dt) = (0.0, 0.0);
    for p in poses {
        dxy += (p.x - mx).powi(2) + (p.y - my).powi(2);
        dt += normalize_angle(p.theta - mt).powi(2);
    }
    ((dxy / n).sqrt(), (dt / n).sqrt())
}

/// The median of `v` (reordered); `v` is not empty.
fn median(v: &mut [f64]) -> f64 {
    let k = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
    *m
}

#[derive(Clone)]
struct ScanRecord {
    stamp: f64,
    odom: Pose2,
    /// Updates done up to and including this scan (the scan's keyframe is `updates - 1`).
    updates: usize,
    /// Between updates (with `match_every_scan`): the scan's pose matched against the
    /// best particle's map, relative to that particle's pose at the keyframe.
    refined: Option<Pose2>,
}

/// Cloning is cheap: particle maps share their tiles.
#[derive(Clone)]
pub struct Slam {
    cfg: SlamConfig,
    particles: Vec<Particle>,
    rng: ChaCha8Rng,
    /// Travel (m), turn (rad) and the motion model's heading variance (rad²) since the
    /// last update.
    since_update: (f64, f64, f64),
    last_update_stamp: f64,
    scans: Vec<ScanRecord>,
    /// Scan index of each update (keyframe).
    keyframe_scans: Vec<usize>,
    /// Each update's scan, for the loop-closure proposals (empty when they are off).
    keyframes: Vec<Arc<KeyframeScan>>,
    /// The loop the last updates found but have not yet confirmed.
    pending_loop: Option<Pending>,
    stats: Vec<UpdateStats>,
    /// The best match score of the last `rescue.history` updates (the rescue's baseline).
    recent_best: std::collections::VecDeque<f64>,
    weights: Vec<f64>,
    /// Odometry plausibility; holds the last accepted reading.
    gate: OdometryGate,
}

impl Slam {
    pub fn new(cfg: SlamConfig) -> Result<Self> {
        cfg.validate()?;
        let grid = SlamGrid::new(cfg.resolution, score_config(&cfg).occupied_threshold)
            .with_visit_limit(cfg.map_visit_limit)
            .with_max_slots(cfg.max_table_slots());
        let root = TrajectoryNode::new(Pose2::IDENTITY, None);
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let spread = cfg.initial_spread.clone();
        let particles = (0..cfg.particles)
            .map(|_| {
                // All at the start pose unless the config spreads them (Table 5's random
                // initialisation); the spread draws nothing when it is zero, so the
                // filter's random stream is unchanged by default.
                let (pose, node) = if spread.sigma_xy > 0.0 || spread.sigma_theta > 0.0 {
                    let mut g = || rng.sample::<f64, _>(StandardNormal);
                    let p = Pose2::new(
                        spread.sigma_xy * g(),
                        spread.sigma_xy * g(),
                        normalize_angle(spread.sigma_theta * g()),
                    );
                    (p, TrajectoryNode::new(p, None))
                } else {
                    (Pose2::IDENTITY, root.clone())
                };
                Particle {
                    pose,
                    log_weight: 0.0,
                    map: grid.clone(),
                    node,
                }
            })
            .collect();
        Ok(Slam {
            rng,
            weights: vec![1.0 / cfg.particles as f64; cfg.particles],
            gate: OdometryGate::new(cfg.odometry_bounds),
            cfg,
            particles,
            since_update: (0.0, 0.0, 0.0),
            last_update_stamp: f64::NEG_INFINITY,
            scans: Vec::new(),
            keyframe_scans: Vec::new(),
            keyframes: Vec::new(),
            pending_loop: None,
            stats: Vec::new(),
            recent_best: Default::default(),
        })
    }

    pub fn config(&self) -> &SlamConfig {
        &self.cfg
    }

    /// Feeds one scan with the odometry pose at its time and the laser's mounting in
    /// `base_link`. Each scan brings its own layout: beam count, start angle and
    /// increment (and the mount) may change from one scan to the next. Returns whether the
    /// filter updated (matched and mapped) on it.
    pub fn process(&mut self, odom: Pose2, scan: &LaserScan, mount: &Pose2) -> Result<bool> {
        let index = self.scans.len();
        let first = match self.gate.admit_scan(index, odom, scan, mount)? {
            Admission::First => true,
            Admission::Moved { prev } => {
                let delta = odom.relative_to(&prev);
                let motion = self.cfg.motion;
                for p in &mut self.particles {
                    p.pose = motion.sample(&p.pose, &delta, &mut self.rng);
                }
                self.since_update.0 += delta.translation_norm();
                self.since_update.1 += delta.theta.abs();
                self.since_update.2 += motion.heading_sigma(&delta).powi(2);
                false
            }
            Admission::Reanchored { prev } => {
                // Continue from the new frame as if the robot had not moved over the jump:
                // the recorded odometry of the earlier scans is moved into the new frame.
                let shift = odom.compose(&prev.inverse());
                for s in &mut self.scans {
                    s.odom = shift.compose(&s.odom);
                }
                self.pending_loop = None;
                false
            }
            Admission::Skipped { kept } => {
                // Not mapped; the scan keeps the pose of the last accepted odometry.
                self.scans.push(ScanRecord {
                    stamp: scan.stamp,
                    odom: kept,
                    updates: self.keyframe_scans.len(),
                    refined: None,
                });
                return Ok(false);
            }
        };
        let due = first
            || self.since_update.0 >= self.cfg.linear_update
            || self.since_update.1 >= self.cfg.angular_update
            || (self.cfg.temporal_update >= 0.0
                && scan.stamp - self.last_update_stamp >= self.cfg.temporal_update);
        let mut refined = None;
        if due {
            self.update(odom, scan, mount, first);
            self.since_update = (0.0, 0.0, 0.0);
            self.last_update_stamp = scan.stamp;
            self.keyframe_scans.push(self.scans.len());
        } else if self.cfg.match_every_scan {
            refined = self.match_between_updates(odom, scan, mount);
        }
        self.scans.push(ScanRecord {
            stamp: scan.stamp,
            odom,
            updates: self.keyframe_scans.len(),
            refined,
        });
        Ok(due)
    }

    /// The pose of a scan between updates, matched against the best particle's map from
    /// that particle's keyframe pose moved by odometry, relative to the keyframe pose (so
    /// that [`Slam::trajectory`] can hang it on whichever particle is best at the end).
    /// `None` when the match scores below `minimum_score`.
    fn match_between_updates(&self, odom: Pose2, scan: &LaserScan, mount: &Pose2) -> Option<Pose2> {
        let kf_odom = self.scans.get(*self.keyframe_scans.last()?)?.odom;
        let best = &self.particles[self.best_index()];
        let kf_pose = best.node.pose;
        let guess = kf_pose.compose(&odom.relative_to(&kf_odom));
        let cfg = &self.cfg;
        let prepared = PreparedScan::new(
            scan,
            mount,
            cfg.usable_range,
            cfg.resolution,
            cfg.beam_skip,
            cfg.no_return_range.min(cfg.usable_range),
        );
        let m = cfg.matcher.matcher().refine(&best.map, &prepared, guess);
        (m.score >= cfg.minimum_score && m.score > 0.0).then(|| m.pose.relative_to(&kf_pose))
    }

    fn update(&mut self, odom: Pose2, scan: &LaserScan, mount: &Pose2, first: bool) {
        let t0 = std::time::Instant::now();
        let cfg = &self.cfg;
        let prepared = PreparedScan::new(
            scan,
            mount,
            cfg.usable_range,
            cfg.resolution,
            cfg.beam_skip,
            cfg.no_return_range.min(cfg.usable_range),
        );
        let matcher = cfg.matcher.matcher();
        let min_score = cfg.minimum_score;
        let prior_spread = spread(self.particles.iter().map(|p| p.pose));
        let n_hits = prepared.hits.len().max(1) as f64;
        // Proposal + weights, one particle per task (no shared mutable state).
        // The climb only follows the score uphill from each guess; when the motion since the
        // last update spread the headings beyond its reach (one odometry step holding a whole
        // turn), the match also searches the headings that prior spans.
        let half_width = (cfg.heading_search_sigmas * self.since_update.2.sqrt()).min(PI);
        let matches: Vec<Option<MatchResult>> = if first {
            vec![None; self.particles.len()]
        } else {
            self.particles
                .par_iter()
                .map(|p| {
                    let m = matcher.refine(&p.map, &prepared, p.pose);
                    Some(match &cfg.matcher {
                        MatcherConfig::HillClimb(hc) if half_width > 0.0 => {
                            hc.refine_turned(&p.map, &prepared, p.pose, half_width, m)
                        }
                        _ => m,
                    })
                })
                .collect()
        };
        let (matches, rescued) = self.rescue(matches, &prepared);
        let cfg = &self.cfg;
        let results: Vec<(f64, bool, u32, f64)> = self
            .particles
            .par_iter_mut()
            .zip(matches)
            .map(|(p, m)| {
                let Some(m) = m else {
                    return (0.0, false, 0, 0.0);
                };
                let fallback = m.score < min_score;
                if !fallback {
                    p.pose = m.pose;
                }
                let ev = crate::matching::evaluate(&p.map, &prepared, &p.pose, &score_config(cfg));
                p.log_weight += ev.log_likelihood;
                (m.score, fallback, m.evaluations, ev.matched as f64 / n_hits)
            })
            .collect();
        let loop_closure = if first {
            None
        } else {
            self.close_loop(odom, &prepared)
        };
        let cfg = &self.cfg;
        let n = self.particles.len();
        let matched_spread = spread(self.particles.iter().map(|p| p.pose));
        let log_w: Vec<f64> = self.particles.iter().map(|p| p.log_weight).collect();
        let gain_n = cfg.obs_gain_particles.unwrap_or(n) as f64;
        normalize_log_weights(&log_w, 1.0 / (cfg.obs_gain * gain_n), &mut self.weights);
        let n_eff = effective_sample_size(&self.weights);
        let resampled = !first
            && match cfg.resampling.policy {
                ResamplingPolicy::Always => true,
                ResamplingPolicy::Ess { threshold } => n_eff < threshold * n as f64,
            };
        let mut jittered = 0;
        if resampled {
            let idx = resample(cfg.resampling.scheme, &self.weights, n, &mut self.rng);
            self.particles = idx.iter().map(|&i| self.particles[i].clone()).collect();
            for p in &mut self.particles {
                p.log_weight = 0.0;
            }
            self.weights.iter_mut().for_each(|w| *w = 1.0 / n as f64);
        } else if !first && cfg.jitter.fraction > 0.0 {
            let k = (cfg.jitter.fraction * n as f64).round() as usize;
            let mut order: Vec<usize> = (0..n).collect();
            order.sort_by(|&a, &b| self.weights[a].total_cmp(&self.weights[b]));
            let j = &cfg.jitter;
            for &i in order.iter().take(k) {
                let p = &mut self.particles[i];
                let g = |rng: &mut ChaCha8Rng| rng.sample::<f64, _>(StandardNormal);
                p.pose.x += j.sigma_xy * g(&mut self.rng);
                p.pose.y += j.sigma_xy * g(&mut self.rng);
                p.pose.theta = normalize_angle(p.pose.theta + j.sigma_theta * g(&mut self.rng));
                jittered += 1;
            }
        }
        // Map update at each particle's pose; shared tiles are copied on write.
        let clear_from = self.cfg.clear_from;
        let dropped: usize = self
            .particles
            .par_iter_mut()
            .map(|p| {
                let (s, c) = p.pose.theta.sin_cos();
                let tf =
                    |q: &(f64, f64)| (p.pose.x + c * q.0 - s * q.1, p.pose.y + s * q.0 + c * q.1);
                let ends: Vec<(f64, f64)> = prepared.rays.iter().map(tf).collect();
                let dropped =
                    p.map
                        .integrate(tf(&prepared.origin), &ends, &prepared.ray_hit, clear_from);
                p.node =
                    TrajectoryNode::new(p.pose, if first { None } else { Some(p.node.clone()) });
                dropped
            })
            .max()
            .unwrap_or(0);
        self.gate.report_mut().beams_outside_map_bound += dropped as u64;
        if cfg.loop_search.enabled {
            self.keyframes
                .push(KeyframeScan::new(&prepared, self.cfg.clear_from));
        }
        let scores: Vec<f64> = results.iter().map(|r| r.0).collect();
        self.stats.push(UpdateStats {
            scan_index: self.scans.len(),
            stamp: scan.stamp,
            n_eff,
            resampled,
            best_score: scores.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            mean_score: scores.iter().sum::<f64>() / n as f64,
            fallbacks: results.iter().filter(|r| r.1).count(),
            jittered,
            mean_evaluations: results.iter().map(|r| r.2 as f64).sum::<f64>() / n as f64,
            spread_xy: prior_spread.0,
            spread_theta: prior_spread.1,
            matched_spread_xy: matched_spread.0,
            matched_spread_theta: matched_spread.1,
            matched_fraction: results.iter().map(|r| r.3).sum::<f64>() / n as f64,
            rescued: rescued == Rescue::Taken,
            rescue_declined: rescued == Rescue::Declined,
            loop_closure,
            seconds: t0.elapsed().as_secs_f64(),
        });
    }

    /// The loop search ([`super::loop_search`]) for the particle of the highest weight.
    /// A finding is confirmed when `confirmations` consecutive updates find places that
    /// agree with the odometry between them ([`Pending`]); then every particle is moved by
    /// the correction that takes the best one to the place found, climbs again from there
    /// on its own map, and its weight takes the scan's likelihood at its new pose instead
    /// of its old one.
    fn close_loop(&mut self, odom: Pose2, prepared: &PreparedScan) -> Option<LoopClosure> {
        let cfg = &self.cfg;
        if !cfg.loop_search.enabled {
            return None;
        }
        let best = self
            .particles
            .iter()
            .max_by(|a, b| a.log_weight.total_cmp(&b.log_weight))?;
        let best_pose = best.pose;
        let Some(found) = search_loop(
            &cfg.loop_search,
            cfg.resolution,
            &best.node.path(),
            &self.keyframes,
            best_pose,
            prepared,
        ) else {
            self.pending_loop = None;
            return None;
        };
        // In the map frame: correction ∘ best = found.
        let correction = found.pose.compose(&best_pose.inverse());
        let ls = &cfg.loop_search;
        // A place that puts the scan in the old keyframes' free space is no finding.
        let pending = found
            .consistent(ls)
            .then(|| Pending::next(self.pending_loop, found.pose, odom, ls));
        let count = pending.map_or(0, |p| p.count);
        let moved = count >= ls.confirmations.max(1);
        self.pending_loop = pending.filter(|_| !moved);
        if moved {
            let matcher = cfg.matcher.matcher();
            let sc = score_config(cfg);
            self.particles.par_iter_mut().for_each(|p| {
                let m = matcher.refine(&p.map, prepared, correction.compose(&p.pose));
                let ll = |at: &Pose2| {
                    crate::matching::evaluate(&p.map, prepared, at, &sc).log_likelihood
                };
                p.log_weight += ll(&m.pose) - ll(&p.pose);
                p.pose = m.pose;
            });
        }
        let shift = found.pose.relative_to(&best_pose);
        Some(LoopClosure {
            shift_xy: shift.translation_norm(),
            shift_theta: shift.theta,
            score: found.score,
            score_near: found.here,
            left_along: found.along,
            free_here: found.free_here,
            free_there: found.free_there,
            confirmations: count,
            moved,
        })
    }

    /// When every particle's match is poor against the recent history (the best below
    /// `rescue.score_ratio` of the median best of the last `rescue.history` updates), the
    /// filter as a whole may have lost the scan to a heading slip all particles share: each
    /// particle is matched again from its guess with a search over headings. The turned
    /// matches are taken only when they explain the loss, i.e. their best is no longer below
    /// that bound; otherwise the scan is poor for another reason (a loop not yet closed, a
    /// changed room) and turning particles to whatever heading scores a little better
    /// would scatter them, so the climbs stand. The update's best score joins the history
    /// either way.
    fn rescue(
        &mut self,
        matches: Vec<Option<MatchResult>>,
        prepared: &PreparedScan,
    ) -> (Vec<Option<MatchResult>>, Rescue) {
        let best = |ms: &[Option<MatchResult>]| {
            ms.iter()
                .flatten()
                .map(|m| m.score)
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let r = &self.cfg.rescue;
        let mut out = (matches, Rescue::NotNeeded);
        if !best(&out.0).is_finite() {
            return out;
        }
        if let MatcherConfig::HillClimb(hc) = &self.cfg.matcher {
            let mut recent: Vec<f64> = self.recent_best.iter().copied().collect();
            let ready = r.rotation_search > 0.0 && !recent.is_empty() && recent.len() >= r.history;
            let bound = if ready {
                r.score_ratio * median(&mut recent)
            } else {
                f64::NEG_INFINITY
            };
            if best(&out.0) < bound {
                let again: Vec<Option<MatchResult>> = self
                    .particles
                    .par_iter()
                    .zip(&out.0)
                    .map(|(p, m)| {
                        m.map(|m| hc.refine_turned(&p.map, prepared, p.pose, r.rotation_search, m))
                    })
                    .collect();
                out = if best(&again) >= bound {
                    (again, Rescue::Taken)
                } else {
                    (out.0, Rescue::Declined)
                };
            }
        }
        self.recent_best.push_back(best(&out.0));
        while self.recent_best.len() > r.history.max(1) {
            self.recent_best.pop_front();
        }
        out
    }

    pub fn particles(&self) -> &[Particle] {
        &self.particles
    }

    /// Normalised weights as of the last update.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    pub fn best_index(&self) -> usize {
        (0..self.particles.len())
            .max_by(|&a, &b| {
                self.particles[a]
                    .log_weight
                    .total_cmp(&self.particles[b].log_weight)
            })
            .unwrap_or(0)
    }

    pub fn best_pose(&self) -> Pose2 {
        self.particles[self.best_index()].pose
    }

    pub fn stats(&self) -> &[UpdateStats] {
        &self.stats
    }

    /// What the filter noticed about its inputs: stamps out of order, odometry jumps it
    /// skipped, beams beyond the map's memory bound.
    pub fn input_report(&self) -> &InputReport {
        self.gate.report()
    }

    pub fn scans_processed(&self) -> usize {
        self.scans.len()
    }

    /// The best particle's map.
    pub fn map(&self) -> OccupancyMap {
        self.particles[self.best_index()]
            .map
            .to_occupancy_map(self.cfg.map_occupied_threshold)
    }

    /// The best particle's raw counts behind [`Slam::map`]: (hits, visits) per cell.
    pub fn map_counts(&self) -> (OccupancyMap, OccupancyMap) {
        self.particles[self.best_index()].map.to_counts()
    }

    /// Tiles alive across all particles (shared ones once) and their bytes.
    pub fn map_memory(&self) -> (usize, usize) {
        let mut seen = std::collections::HashSet::new();
        for p in &self.particles {
            p.map.for_each_tile_ptr(|ptr| {
                seen.insert(ptr);
            });
        }
        (seen.len(), seen.len() * SlamGrid::TILE_BYTES)
    }

    /// The best particle's pose at every scan processed so far. Between two updates the
    /// pose is the scan's own match (with `match_every_scan`, relative to the keyframe
    /// before it); where there is none it follows odometry from the update before (or,
    /// with `interpolate_trajectory`, is blended between the corrections of the updates on
    /// either side).
    pub fn trajectory(&self) -> Vec<StampedPose> {
        self.trajectory_with(self.cfg.match_every_scan)
    }

    /// [`Slam::trajectory`] with or without the matches between updates (to compare both
    /// on one run: the matches do not change the filter).
    pub fn trajectory_with(&self, use_matches: bool) -> Vec<StampedPose> {
        let kf = self.particles[self.best_index()].node.path();
        let kf_odom = |k: usize| self.scans.get(self.keyframe_scans[k]).map(|s| s.odom);
        let mut out = Vec::with_capacity(self.scans.len());
        for (i, s) in self.scans.iter().enumerate() {
            let k = s.updates.saturating_sub(1).min(kf.len() - 1);
            let from_prev = kf[k].compose(&s.odom.relative_to(&kf_odom(k).unwrap_or(s.odom)));
            let pose = match (self.cfg.interpolate_trajectory, kf.get(k + 1)) {
                _ if use_matches && s.refined.is_some() => {
                    kf[k].compose(&s.refined.unwrap_or_default())
                }
                (true, Some(next)) if self.keyframe_scans[k] != i => {
                    let (a, b) = (self.keyframe_scans[k], self.keyframe_scans[k + 1]);
                    let next_odom = kf_odom(k + 1).unwrap_or(s.odom);
                    let from_next = next.compose(&s.odom.relative_to(&next_odom));
                    let t = (i - a) as f64 / (b - a) as f64;
                    from_prev.interpolate(&from_next, t)
                }
                _ => from_prev,
            };
            out.push(StampedPose {
                stamp: s.stamp,
                pose,
            });
        }
        out
    }
}

fn score_config(cfg: &SlamConfig) -> crate::matching::ScoreConfig {
    match &cfg.matcher {
        crate::matching::MatcherConfig::HillClimb(m) => m.score,
        crate::matching::MatcherConfig::Icp(m) => m.score,
    }
}
