//! SLAM configuration: one plain struct per component; presets are JSON data files
//! (`crates/egm-core/presets/*.json`) laid over [`SlamConfig::default`].

use super::motion::MotionModel;
use super::plausibility::OdometryBounds;
use super::resampling::ResamplingScheme;
use crate::check;
use crate::error::{EgmError, Result};
use crate::matching::MatcherConfig;
use crate::overlay;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ResamplingPolicy {
    /// Resample after every update (classic GM as the paper describes it).
    Always,
    /// Resample only when N_eff < `threshold` · N (eq. 9; GMapping `resampleThreshold`).
    Ess { threshold: f64 },
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct ResamplingConfig {
    pub policy: ResamplingPolicy,
    pub scheme: ResamplingScheme,
}

impl Default for ResamplingConfig {
    fn default() -> Self {
        ResamplingConfig {
            policy: ResamplingPolicy::Ess { threshold: 0.5 },
            scheme: ResamplingScheme::Systematic,
        }
    }
}

/// When the whole filter has lost the scan (every particle's match is poor, as after a
/// heading slip of the odometry that all particles share), the update is matched again
/// with a search over headings around each particle's guess
/// ([`crate::matching::HillClimbMatcher::refine_turned`]). Only the hill-climbing matcher
/// does this.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct RescueConfig {
    /// Half-width (rad) of the heading search; 0 switches the rescue off (GMapping).
    pub rotation_search: f64,
    /// The filter is lost when its best match scores below this fraction of the median
    /// best score of the last `history` updates, and the heading search's matches are
    /// taken only when their best is back above it. Since a loss that no heading explains
    /// is declined, the bound can sit close enough to the usual score to see a slip
    /// early, before it outgrows `rotation_search` (FR079 seed 4: the slip's first update
    /// scored 0.51 of the median, and four updates later no heading in the window fit).
    pub score_ratio: f64,
    pub history: usize,
}

impl Default for RescueConfig {
    fn default() -> Self {
        RescueConfig {
            rotation_search: 0.0,
            score_ratio: 0.6,
            history: 20,
        }
    }
}

/// The filter's loop search (see [`crate::slam::loop_search`]): when the best particle
/// is back where its own path passed at least `min_travel` ago, its scan is searched over
/// a window of `linear_window` × `angular_window` against a grid of those old keyframes
/// alone; a place where it fits them (`min_score`) while it fits them at most
/// `max_near_ratio` as well near the particle's pose moves every particle by the
/// correction that takes the best one there.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct LoopSearchConfig {
    /// Off (GMapping) by default; the `egm` preset switches it on.
    pub enabled: bool,
    /// A keyframe is old once the particle's path has travelled this far since it (m):
    /// over a shorter loop the drift stays within the climb's reach.
    pub min_travel: f64,
    /// Old keyframes this close to the particle (m), at most `max_keyframes` of them
    /// (the nearest), make the grid the scan is searched on.
    pub radius: f64,
    pub max_keyframes: usize,
    /// ... and saw at least this fraction of what the particle's scan sees (its points
    /// within the search window of what the keyframe's rays reached): a keyframe beyond a
    /// wall saw another room, where the scan may fit a look-alike.
    pub min_overlap: f64,
    /// Half-widths of the search window (m, rad): the drift a loop may bring back.
    pub linear_window: f64,
    pub angular_window: f64,
    /// The drift grows with the path: against keyframes the particle passed `d` m of
    /// travel ago, the window's half-width (and `radius`) grow by `window_growth` · `d`
    /// (m per m), the half-width up to `max_linear_window` (a window set wider than that
    /// does not grow). A 950 m corridor ring brought the filter back 3.6 m off, beyond a
    /// fixed 2 m window (docs/slam-benchmarks.md).
    pub window_growth: f64,
    pub max_linear_window: f64,
    /// Beams are cut at this range (m), in the old keyframes' grid and in the scan searched:
    /// the rotation step moves the farthest point by one cell, and the grid's size is the
    /// search's cost.
    pub max_range: f64,
    /// The place found must reach this mean cell probability on the old keyframes' grid.
    pub min_score: f64,
    /// ... and near the particle's pose the scan must fit them at most this fraction as
    /// well. Measured on ACES: the loops the filter left open fit 0.09–0.19 near the
    /// particle against 0.55–0.59 at the place found (0.16–0.33 of it); a corridor shifted
    /// along itself fits 0.40–0.47 against 0.55–0.61 (0.7–0.8).
    pub max_near_ratio: f64,
    /// A direction is flat where the scan, moved 0.3 m along it from the place found,
    /// still fits this fraction as well: the shift's part along it is not taken (a
    /// corridor), and a place flat in two directions is no finding.
    pub flat_ratio: f64,
    /// A place is not where the scan was taken when more of the scan's points fall there
    /// in space the old keyframes saw free (a cell and its eight neighbours) than at the
    /// particle's pose, by more than this share (people and doors move). FR079's false
    /// closure at 2018 s fitted 0.55 at the place found, but put 30 % of the scan's
    /// points in the old keyframes' free space, against none where the filter was; the
    /// closure that undid it at 2072 s: 0.0–0.6 % against 1.3–6 %.
    pub max_free_excess: f64,
    /// A loop moves the filter only once this many consecutive updates have found it at
    /// places that agree with the odometry between them (within `agree_xy` m and
    /// `agree_theta` rad): the real place is found again from the next viewpoint, where
    /// odometry says the robot went, while a scan that fits a look-alike place (an office
    /// across the wall) rarely does so twice. 1 (the default) moves on the first finding;
    /// 2 rejected Intel's two false closures but also half of ACES's good ones
    /// (docs/slam-benchmarks.md).
    pub confirmations: usize,
    pub agree_xy: f64,
    pub agree_theta: f64,
}

impl Default for LoopSearchConfig {
    fn default() -> Self {
        LoopSearchConfig {
            enabled: false,
            min_travel: 20.0,
            radius: 4.0,
            max_keyframes: 10,
            min_overlap: 0.5,
            linear_window: 2.0,
            angular_window: 0.2,
            window_growth: 0.005,
            max_linear_window: 8.0,
            max_range: 15.0,
            min_score: 0.55,
            max_near_ratio: 0.5,
            flat_ratio: 0.9,
            max_free_excess: 0.05,
            confirmations: 1,
            agree_xy: 0.2,
            agree_theta: 0.05,
        }
    }
}

/// Degeneracy handling: Gaussian noise added to the poses of the lowest-weight particles
/// after an update that did not resample.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct JitterConfig {
    /// Fraction of particles (lowest weights first) that get noise; 0 disables.
    pub fraction: f64,
    /// Standard deviation of the position noise (m).
    pub sigma_xy: f64,
    /// Standard deviation of the heading noise (rad).
    pub sigma_theta: f64,
}

impl Default for JitterConfig {
    fn default() -> Self {
        JitterConfig {
            fraction: 0.0,
            sigma_xy: 0.02,
            sigma_theta: 0.01,
        }
    }
}

/// Where the particles start: Gaussian around the start pose with these standard
/// deviations (the paper's Table 5 starts its 1000 particles "initialised randomly").
/// Zero (the default) puts them all at the start pose, as GMapping does.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct InitialSpread {
    /// Position (m, each axis).
    pub sigma_xy: f64,
    /// Heading (rad).
    pub sigma_theta: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct SlamConfig {
    /// Number of particles.
    pub particles: usize,
    /// Map cell size (m) (GMapping `delta`).
    pub resolution: f64,
    /// Beams are matched up to this range; longer ones only clear free space up to it (m)
    /// (GMapping `maxUrange`).
    pub usable_range: f64,
    /// No-return beams (≥ range_max or +inf) clear free space up to this range (m);
    /// 0 leaves them out of the map.
    pub no_return_range: f64,
    /// Beams clear free space only from this far (m) from the sensor out; nearer cells are
    /// left as they are (0: from the sensor, as a LiDAR). For a scan projected from a tilted
    /// depth camera, which sees the floor band only from some distance out: nearer, its
    /// first return in a bin can be the far part of a table top whose near edge lies below
    /// its view, and clearing up to it would erase the edge that an earlier, farther view
    /// mapped.
    pub clear_from: f64,
    /// Use every (beam_skip+1)-th beam in matching (GMapping `lskip`).
    pub beam_skip: usize,
    /// Update the filter after this much travel (m) (GMapping `linearUpdate`).
    pub linear_update: f64,
    /// ... or this much rotation (rad) (GMapping `angularUpdate`).
    pub angular_update: f64,
    /// ... or this much time (s) since the last update; negative disables
    /// (GMapping `temporalUpdate`).
    pub temporal_update: f64,
    pub motion: MotionModel,
    pub matcher: MatcherConfig,
    /// A match whose score is below this keeps the odometry pose (GMapping `minimumScore`).
    pub minimum_score: f64,
    /// Likelihood gain: weights are exp((l − l_max) / (obs_gain · N)) (GMapping `ogain`).
    pub obs_gain: f64,
    /// The N of that gain; `None` = the particle count, as GMapping does. GMapping's choice
    /// flattens the weights as particles are added (at 1000 the filter hardly resamples);
    /// a fixed N keeps the weights' sharpness independent of the particle count.
    pub obs_gain_particles: Option<usize>,
    pub resampling: ResamplingConfig,
    pub jitter: JitterConfig,
    pub rescue: RescueConfig,
    /// Each particle's match also searches headings within ± this many standard deviations
    /// of the heading noise the motion model added since the last update
    /// ([`crate::matching::HillClimbMatcher::refine_turned`]); 0 (GMapping) climbs from
    /// the guess only.
    pub heading_search_sigmas: f64,
    pub loop_search: LoopSearchConfig,
    /// The particles' spread at the start (see [`InitialSpread`]).
    pub initial_spread: InitialSpread,
    /// Poses between two updates are blended from both neighbouring corrected poses
    /// (offline smoothing of the output trajectory); else chained from the previous one.
    pub interpolate_trajectory: bool,
    /// Every scan between two updates is matched against the best particle's map (from
    /// its keyframe pose moved by odometry), and that match is the scan's pose in the
    /// trajectory, instead of odometry filled in. Output only: the filter is unchanged.
    /// Off by default: on ACES it lowers the rotation error (0.95° → 0.63°) but raises
    /// the translation error (0.045 → 0.057 m); see docs/slam-benchmarks.md.
    pub match_every_scan: bool,
    pub seed: u64,
    /// Cells whose reflection probability exceeds this are occupied in the saved map
    /// (GMapping ROS `occ_thresh`).
    pub map_occupied_threshold: f32,
    /// A cell's hit and visit counts are halved (keeping their ratio) when its visits
    /// reach this, so only about the last `map_visit_limit` observations decide it (2 to
    /// 255). 255 keeps nearly everything, as GMapping does; a small limit lets the map
    /// forget a person who stood still and left, once the cell has been seen free again
    /// (like OctoMap's clamping).
    pub map_visit_limit: u8,
    /// Odometry jumps beyond these bounds are never mapped (see [`OdometryBounds`]).
    pub odometry_bounds: OdometryBounds,
    /// The memory (MiB) the filter may plan for: a configuration whose estimate
    /// ([`SlamConfig::memory_estimate`]) exceeds it is refused, and each particle map's
    /// tile table may grow to a quarter of it (shared by the particles); beams beyond that
    /// bound are not mapped and are counted.
    pub memory_limit_mib: f64,
}

impl Default for SlamConfig {
    fn default() -> Self {
        SlamConfig {
            particles: 30,
            resolution: 0.05,
            usable_range: 30.0,
            no_return_range: 8.0,
            clear_from: 0.0,
            beam_skip: 0,
            linear_update: 1.0,
            angular_update: 0.5,
            temporal_update: -1.0,
            motion: MotionModel::default(),
            matcher: MatcherConfig::default(),
            minimum_score: 0.0,
            obs_gain: 3.0,
            obs_gain_particles: None,
            resampling: ResamplingConfig::default(),
            jitter: JitterConfig::default(),
            rescue: RescueConfig::default(),
            heading_search_sigmas: 0.0,
            loop_search: LoopSearchConfig::default(),
            initial_spread: InitialSpread::default(),
            interpolate_trajectory: true,
            match_every_scan: false,
            seed: 0,
            map_occupied_threshold: 0.25,
            map_visit_limit: u8::MAX,
            odometry_bounds: OdometryBounds::default(),
            memory_limit_mib: 4096.0,
        }
    }
}

/// The smallest cell edge the filter accepts (m).
pub const MIN_RESOLUTION: f64 = 1e-3;
/// The widest loop search window (m): its max grids cover twice it at every level.
pub const MAX_LOOP_WINDOW: f64 = 50.0;
/// The longest usable range (m).
pub const MAX_USABLE_RANGE: f64 = 1000.0;

const PRESETS: &[(&str, &str)] = &[
    ("gm", include_str!("../../presets/gm.json")),
    ("egm", include_str!("../../presets/egm.json")),
];

impl SlamConfig {
    /// Names of the built-in presets.
    pub fn preset_names() -> Vec<&'static str> {
        PRESETS.iter().map(|(n, _)| *n).collect()
    }

    /// A built-in preset (`gm`: classic GMapping as the paper's baseline, `egm`: Enhanced).
    pub fn preset(name: &str) -> Result<Self> {
        Self::from_json(overlay::preset_text(PRESETS, name, "known presets")?)
    }

    /// Parses a (partial) JSON configuration over the defaults.
    pub fn from_json(text: &str) -> Result<Self> {
        let cfg: SlamConfig = overlay::parse_json("slam config", text)?;
        cfg.validate()?;
        Ok(cfg)
    }

    pub fn validate(&self) -> Result<()> {
        if self.particles == 0 || self.particles > 1_000_000 {
            return Err(EgmError::invalid(
                "particles",
                self.particles,
                "must be between 1 and 1000000",
            ));
        }
        check::positive("resolution", self.resolution)?;
        if let MatcherConfig::HillClimb(m) = &self.matcher {
            check::positive("matcher.linear_step", m.linear_step)?;
            check::positive("matcher.angular_step", m.angular_step)?;
        }
        let r = &self.rescue;
        check::half_angle("rescue.rotation_search", r.rotation_search)?;
        check::open_unit("rescue.score_ratio", r.score_ratio)?;
        check::count("rescue.history", r.history, 100_000)?;
        check::non_negative("heading_search_sigmas", self.heading_search_sigmas)?;
        let ls = &self.loop_search;
        check::non_negative("loop_search.min_travel", ls.min_travel)?;
        check::positive("loop_search.radius", ls.radius)?;
        check::count("loop_search.max_keyframes", ls.max_keyframes, 10_000)?;
        for (field, window) in [
            ("loop_search.linear_window", ls.linear_window),
            ("loop_search.max_linear_window", ls.max_linear_window),
        ] {
            check::positive(field, window)?;
            if window > MAX_LOOP_WINDOW {
                return Err(EgmError::invalid(
                    field,
                    window,
                    format!("must be <= {MAX_LOOP_WINDOW} m"),
                ));
            }
        }
        check::non_negative("loop_search.window_growth", ls.window_growth)?;
        check::half_angle("loop_search.angular_window", ls.angular_window)?;
        check::positive("loop_search.max_range", ls.max_range)?;
        check::open_unit("loop_search.min_score", ls.min_score)?;
        check::open_unit("loop_search.max_near_ratio", ls.max_near_ratio)?;
        check::open_unit("loop_search.flat_ratio", ls.flat_ratio)?;
        check::unit("loop_search.max_free_excess", ls.max_free_excess)?;
        check::unit("loop_search.min_overlap", ls.min_overlap)?;
        check::count("loop_search.confirmations", ls.confirmations, 1_000)?;
        check::positive("loop_search.agree_xy", ls.agree_xy)?;
        check::half_angle("loop_search.agree_theta", ls.agree_theta)?;
        if self.resolution < MIN_RESOLUTION {
            return Err(EgmError::invalid(
                "resolution",
                self.resolution,
                format!("must be >= {MIN_RESOLUTION} m"),
            ));
        }
        check::positive("usable_range", self.usable_range)?;
        if self.usable_range > MAX_USABLE_RANGE {
            return Err(EgmError::invalid(
                "usable_range",
                self.usable_range,
                format!("must be <= {MAX_USABLE_RANGE} m"),
            ));
        }
        check::positive("memory_limit_mib", self.memory_limit_mib)?;
        self.odometry_bounds.validate()?;
        let need = self.memory_estimate();
        let limit = self.memory_limit_mib * MIB;
        if need > limit {
            return Err(EgmError::invalid(
                "particles x map area",
                format!(
                    "{} particles x {:.0} m x {:.0} m at {} m cells",
                    self.particles,
                    2.0 * self.usable_range,
                    2.0 * self.usable_range,
                    self.resolution
                ),
                format!(
                    "needs about {:.0} MiB, more than memory_limit_mib {:.0}",
                    need / MIB,
                    self.memory_limit_mib
                ),
            ));
        }
        check::positive("obs_gain", self.obs_gain)?;
        if self.obs_gain_particles == Some(0) {
            return Err(EgmError::invalid(
                "obs_gain_particles",
                0,
                "must be >= 1 (or null)",
            ));
        }
        if !(self.no_return_range.is_finite() && self.no_return_range >= 0.0) {
            return Err(EgmError::invalid(
                "no_return_range",
                self.no_return_range,
                "must be finite and >= 0",
            ));
        }
        check::non_negative("clear_from", self.clear_from)?;
        for (n, v) in [
            ("linear_update", self.linear_update),
            ("angular_update", self.angular_update),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(EgmError::invalid(n, v, "must be finite and >= 0"));
            }
        }
        if self.map_visit_limit < 2 {
            return Err(EgmError::invalid(
                "map_visit_limit",
                self.map_visit_limit,
                "must be between 2 and 255",
            ));
        }
        self.motion.validate()?;
        if let ResamplingPolicy::Ess { threshold } = self.resampling.policy {
            if !(0.0..=1.0).contains(&threshold) {
                return Err(EgmError::invalid(
                    "resampling.policy.threshold",
                    threshold,
                    "must be in [0, 1]",
                ));
            }
        }
        if !(0.0..=1.0).contains(&self.jitter.fraction) {
            return Err(EgmError::invalid(
                "jitter.fraction",
                self.jitter.fraction,
                "must be in [0, 1]",
            ));
        }
        if !(self.jitter.sigma_xy >= 0.0 && self.jitter.sigma_theta >= 0.0) {
            return Err(EgmError::invalid(
                "jitter.sigma",
                self.jitter.sigma_xy,
                "sigmas must be >= 0",
            ));
        }
        for (name, v) in [
            ("initial_spread.sigma_xy", self.initial_spread.sigma_xy),
            (
                "initial_spread.sigma_theta",
                self.initial_spread.sigma_theta,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(EgmError::invalid(name, v, "must be finite and >= 0"));
            }
        }
        Ok(())
    }
}

const MIB: f64 = 1048576.0;

impl SlamConfig {
    /// Bytes the filter needs at least: every particle's map covering one scan (a square
    /// of 2 · usable_range, in tile slots), plus the particle itself. A log's area adds to
    /// this; the per-particle bound on it is [`SlamConfig::max_table_slots`].
    pub fn memory_estimate(&self) -> f64 {
        let tiles = 2.0 * self.usable_range / self.resolution / crate::grid::TILE_CELLS as f64
            + 2.0 * crate::grid::TILE_MARGIN as f64
            + 1.0;
        let per_particle = tiles * tiles * 8.0 + 512.0;
        self.particles as f64 * per_particle
    }

    /// The most tile slots one particle's map table may hold: a quarter of
    /// `memory_limit_mib` over the particles (8 bytes a slot).
    pub fn max_table_slots(&self) -> usize {
        let bytes = self.memory_limit_mib * MIB / 4.0;
        (bytes / 8.0 / self.particles.max(1) as f64).max(1.0) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_parse_and_differ_where_the_paper_says() {
        let gm = SlamConfig::preset("gm").expect("gm");
        let egm = SlamConfig::preset("egm").expect("egm");
        assert_eq!(gm.resampling.policy, ResamplingPolicy::Always);
        assert!(matches!(
            egm.resampling.policy,
            ResamplingPolicy::Ess { .. }
        ));
        assert!(egm.jitter.fraction > 0.0 && gm.jitter.fraction == 0.0);
        // egm keeps the weights' sharpness fixed as particles are added; gm is GMapping.
        assert_eq!(
            (egm.obs_gain_particles, gm.obs_gain_particles),
            (Some(30), None)
        );
    }

    #[test]
    fn unknown_preset_and_bad_values_are_errors() {
        assert!(SlamConfig::preset("fastslam").is_err());
        assert!(SlamConfig::from_json(r#"{"particles": 0}"#).is_err());
        assert!(SlamConfig::from_json(r#"{"particles": -3}"#).is_err());
        assert!(SlamConfig::from_json(r#"{"resolution": -0.05}"#).is_err());
        assert!(SlamConfig::from_json(r#"{"obs_gain_particles": 0}"#).is_err());
        assert!(SlamConfig::from_json(r#"{"map_visit_limit": 1}"#).is_err());
        assert!(SlamConfig::from_json(r#"{"map_visit_limit": 256}"#).is_err());
        let e = SlamConfig::from_json(r#"{"heading_search_sigmas": -1}"#).expect_err("neg");
        assert!(e.to_string().contains("heading_search_sigmas"), "{e}");
        let e = SlamConfig::from_json(r#"{"clear_from": -0.5}"#).expect_err("neg");
        assert!(e.to_string().contains("clear_from"), "{e}");
        for (bad, field) in [
            (
                r#"{"loop_search": {"linear_window": 0}}"#,
                "loop_search.linear_window",
            ),
            (
                r#"{"loop_search": {"linear_window": 1e6}}"#,
                "loop_search.linear_window",
            ),
            (
                r#"{"loop_search": {"window_growth": -0.01}}"#,
                "loop_search.window_growth",
            ),
            (
                r#"{"loop_search": {"max_linear_window": 80}}"#,
                "loop_search.max_linear_window",
            ),
            (
                r#"{"loop_search": {"max_near_ratio": 1.5}}"#,
                "loop_search.max_near_ratio",
            ),
            (
                r#"{"loop_search": {"max_keyframes": 0}}"#,
                "loop_search.max_keyframes",
            ),
            (
                r#"{"loop_search": {"angular_window": 4}}"#,
                "loop_search.angular_window",
            ),
            (
                r#"{"loop_search": {"confirmations": 0}}"#,
                "loop_search.confirmations",
            ),
            (
                r#"{"loop_search": {"agree_xy": -0.1}}"#,
                "loop_search.agree_xy",
            ),
        ] {
            let e = SlamConfig::from_json(bad).expect_err(bad);
            assert!(e.to_string().contains(field), "{bad}: {e}");
        }
    }

    #[test]
    fn near_zero_resolution_and_huge_particle_counts_are_refused_with_the_estimate() {
        let e = SlamConfig::from_json(r#"{"resolution": 1e-9}"#).expect_err("tiny cells");
        assert!(e.to_string().contains("resolution"), "{e}");
        let e = SlamConfig::from_json(r#"{"particles": 1000000}"#).expect_err("too many");
        let msg = e.to_string();
        assert!(
            msg.contains("MiB") && msg.contains("memory_limit_mib"),
            "{msg}"
        );
        // The paper's 1000 particles fit the default bound.
        assert!(SlamConfig::from_json(r#"{"particles": 1000}"#).is_ok());
        let e = SlamConfig::from_json(r#"{"odometry_bounds": {"max_speed": -1}}"#);
        assert!(e.is_err());
    }
}
