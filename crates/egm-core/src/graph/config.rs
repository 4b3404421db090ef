//! Configuration of the graph back end: one plain struct per component, laid over
//! [`GraphConfig::default`] by the preset `crates/egm-core/presets/graph.json`.

use super::robust::RobustKernel;
use crate::check;
use crate::error::{EgmError, Result};
use crate::grid::CellModel;
use crate::overlay;
use crate::slam::OdometryBounds;
use serde::{Deserialize, Serialize};

/// The probability grid of a submap (Cartographer's hit/miss model).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct SubmapConfig {
    /// Nodes inserted into a submap before the next one starts; a submap is finished
    /// (and becomes a loop-closure target) after twice this many.
    pub nodes_per_submap: usize,
    /// Probability a beam end makes of its cell on the first observation, and the odds
    /// factor of later ones.
    pub hit_probability: f32,
    /// The same for cells a beam passed through.
    pub miss_probability: f32,
    /// Cell probabilities are clamped to [min, max] so that a cell can still change.
    pub min_probability: f32,
    pub max_probability: f32,
    /// A wall seen at a glancing angle is a row of separate hits among unknown cells, in
    /// the pattern the beams make relative to the robot; the next scans, whose beams fall
    /// on it in the same pattern, fit best where the last node was, and along a corridor
    /// with nothing else to match the map shrinks (a synthetic ring with recesses every
    /// 10–45 m: 3 % per scan-to-scan motion, 0.57 m on its relations). So between two
    /// neighbouring hits under `fill_max_gap` m apart that lie on one line with the hits
    /// beside them (within `fill_tolerance` m), the submap is also given the wall's cells:
    /// that ring reads 0.024 m; Intel, ACES and FR079 move within their run-to-run spread
    /// (docs/slam-benchmarks.md). 3 m covers a wall 1.2 m beside a 1° laser out to about
    /// 13 m. Matching only: the map written is drawn from the scans. 0 turns it off.
    pub fill_tolerance: f64,
    pub fill_max_gap: f64,
}

impl Default for SubmapConfig {
    fn default() -> Self {
        let m = CellModel::default();
        SubmapConfig {
            nodes_per_submap: 90,
            hit_probability: m.hit_probability,
            miss_probability: m.miss_probability,
            min_probability: m.min_probability,
            max_probability: m.max_probability,
            fill_tolerance: 0.02,
            fill_max_gap: 3.0,
        }
    }
}

impl SubmapConfig {
    /// The probability grid's hit/miss model these settings give.
    pub fn cell_model(&self) -> CellModel {
        CellModel {
            hit_probability: self.hit_probability,
            miss_probability: self.miss_probability,
            min_probability: self.min_probability,
            max_probability: self.max_probability,
        }
    }
}

/// A scan becomes a node of the graph (and is inserted into the submaps) only after the
/// robot moved this much since the last node (Cartographer's motion filter).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct MotionFilterConfig {
    /// Travel (m).
    pub distance: f64,
    /// Rotation (rad).
    pub angle: f64,
    /// Time (s); negative disables.
    pub time: f64,
}

impl Default for MotionFilterConfig {
    fn default() -> Self {
        MotionFilterConfig {
            distance: 0.2,
            angle: 1f64.to_radians(),
            time: 5.0,
        }
    }
}

/// Scan-to-submap matching (Gauss-Newton on the bicubically interpolated probability grid,
/// with the odometry prediction as a prior).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct LocalMatchConfig {
    /// Weight of the occupied-space residuals (1 − p at each point, scaled by 1/√n).
    pub occupied_weight: f64,
    /// Weight of the translation away from the prediction along its heading (per m).
    pub translation_weight: f64,
    /// Weight of the translation away from the prediction across its heading (per m).
    /// A wheeled base's odometry errs along its heading (slip, wheel radius) more than
    /// across it, where it drifts only through its heading, which the scan fixes: so the
    /// prior holds the sideways position harder. Measured on the three Freiburg logs
    /// (docs/slam-benchmarks.md, median over three motion-filter distances): 5 along and
    /// 10 across, 0.0212 / 0.0403 / 0.0429 m, against 10 both ways, 0.0204 / 0.0417 /
    /// 0.0469 m.
    pub lateral_weight: f64,
    /// Scans are matched against the first submap only once it holds this many nodes;
    /// before, odometry carries the pose. A wall seen from one pose is a row of separate
    /// hits among unknown (least occupied) cells, which pulls the next scan back to where
    /// the first one was taken: with a weak prior a robot that starts moving is held back
    /// (the synthetic drive: 0.49 m of 1.0 m after 20 scans).
    pub min_submap_nodes: usize,
    /// Weight of the rotation away from the prediction (per rad).
    pub rotation_weight: f64,
    /// Gauss-Newton iterations at most.
    pub max_iterations: usize,
    /// Points of a scan are thinned to one per square of this edge (m) before matching.
    pub voxel_size: f64,
}

impl Default for LocalMatchConfig {
    fn default() -> Self {
        LocalMatchConfig {
            occupied_weight: 1.0,
            translation_weight: 5.0,
            lateral_weight: 10.0,
            rotation_weight: 40.0,
            max_iterations: 20,
            voxel_size: 0.025,
            min_submap_nodes: 3,
        }
    }
}

/// The exhaustive search of every scan's pose in a small window around the prediction
/// before the local refinement (Cartographer's online correlative scan matching).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct CorrelativeConfig {
    pub enabled: bool,
    /// Half-width of the translation window (m).
    pub linear_window: f64,
    /// Half-width of the rotation window (rad).
    pub angular_window: f64,
    /// The motion prior `exp(−w_t·|Δt|² − w_r·Δθ²)` on the offset from the prediction
    /// (per m², per rad²): a tie-breaker towards odometry where the scan does not decide,
    /// not a model of odometry's error (the score it multiplies is a mean probability, not
    /// a likelihood). Measured on the three Freiburg logs (docs/slam-benchmarks.md):
    /// Cartographer's 0.1 bends ACES (0.140 m), 50 (σ = 0.1 rad, the earlier default,
    /// set against FR079's 13–20° jumps, which came from its odometry's reversals:
    /// [`crate::io::unsigned_odometry`]) keeps FR079 from following its slipping
    /// odometry (0.247 m); 1 serves all three (0.020 / 0.042 / 0.048 m).
    pub translation_delta_cost_weight: f64,
    pub rotation_delta_cost_weight: f64,
    /// The rotation step moves the points at this quantile of the scan's ranges by one
    /// cell (1 = the farthest point, Cartographer's choice).
    pub range_quantile: f64,
    /// What the local refinement (which starts at the search's pose) is pulled towards.
    pub prior: RefinementPrior,
    /// An odometry step that turns further than `angular_window` between two scans may be
    /// the odometry's own (a heading glitch, a gyro reset the plausibility gate lets
    /// through) rather than the robot's: the window then misses the robot's true heading,
    /// and every later scan is matched and mapped turned by the glitch. So such a step is
    /// searched twice, around the prediction and around the previous pose (no motion),
    /// and no motion is taken when it scores at least this fraction better (score × prior,
    /// each about its own centre); a tie keeps the odometry. `None` searches the
    /// prediction only.
    pub turn_doubt_margin: Option<f64>,
}

/// The pose the local refinement's motion prior pulls towards, once the correlative search
/// gave its starting point.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RefinementPrior {
    /// The odometry prediction (the search only chooses the basin).
    Prediction,
    /// The predicted translation and the search's rotation (Cartographer).
    SearchRotation,
    /// The search's pose.
    Search,
}

impl Default for CorrelativeConfig {
    fn default() -> Self {
        CorrelativeConfig {
            enabled: true,
            linear_window: 0.1,
            angular_window: 20f64.to_radians(),
            translation_delta_cost_weight: 0.1,
            rotation_delta_cost_weight: 1.0,
            range_quantile: 0.9,
            prior: RefinementPrior::SearchRotation,
            turn_doubt_margin: Some(0.2),
        }
    }
}

/// Loop-closure search: branch-and-bound correlative matching of a node's scan against
/// older, finished submaps (Hess et al., ICRA 2016), then a local refinement.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct LoopClosureConfig {
    /// A submap is searched only if its centre is this close to the node's estimate (m).
    pub max_distance: f64,
    /// Half-width of the translation search window (m) right after a closure.
    pub linear_window: f64,
    /// The window (and `max_distance`) widen by this much per metre the robot travelled
    /// since the last node with a closure the graph kept: the drift a closure has to undo
    /// grows with the distance since the last one.
    pub window_growth: f64,
    /// The translation window never exceeds this half-width (m).
    pub max_linear_window: f64,
    /// Half-width of the rotation search window (rad).
    pub angular_window: f64,
    /// Levels of the multi-resolution max grids (the coarsest covers 2^(depth−1) cells).
    pub depth: usize,
    /// A match is a closure only when the mean probability at its points reaches this.
    pub min_score: f64,
    /// Every `every_nth`-th node that is near a finished submap is searched against it
    /// (Cartographer's sampling ratio, deterministic).
    pub every_nth: usize,
    /// Points of the scan are thinned to one per square of this edge (m) for the search.
    pub voxel_size: f64,
    /// Points farther than this from the laser (m) are left out of the search: the
    /// rotation step is the angle that moves the farthest point by one cell, so long
    /// beams make the search slow without adding much.
    pub max_range: f64,
    /// A node is searched against at most this many finished submaps, the nearest first.
    pub max_submaps_per_node: usize,
    /// Standard deviations of an accepted closure (m, rad): half the intra-submap edges'
    /// (`optimizer.intra_sigma_*`), a weight four times theirs. A closure matches a scan
    /// against a finished submap, which no later scan changes; the intra edges tie each
    /// node to submaps still being built, and consecutive nodes share their errors (the
    /// same submap matched them), so their information is counted more often than it is
    /// independent. Stiffer closures hold the map's shape against that (as Cartographer
    /// weights its loop closures above its local constraints).
    pub sigma_xy: f64,
    pub sigma_theta: f64,
    /// Robust kernel on the closures' Mahalanobis distance.
    pub kernel: RobustKernel,
    /// Closures found in one round against one submap that agree with each other (the
    /// relative pose they imply between their nodes matches local SLAM's within
    /// `reject_distance`) in groups of at least this many are trusted: added without the
    /// kernel, so that together they can bend the graph as far as the drift they found.
    /// A lone closure keeps the kernel. 0 trusts none.
    pub trusted_group: usize,
    /// After optimising, a closure whose Mahalanobis distance still exceeds this is
    /// inconsistent with the rest of the graph and is switched off (then the graph is
    /// optimised again).
    pub reject_distance: f64,
}

impl Default for LoopClosureConfig {
    fn default() -> Self {
        LoopClosureConfig {
            max_distance: 15.0,
            linear_window: 3.0,
            window_growth: 0.03,
            max_linear_window: 10.0,
            angular_window: 20f64.to_radians(),
            depth: 7,
            min_score: 0.55,
            every_nth: 5,
            voxel_size: 0.05,
            max_range: 15.0,
            max_submaps_per_node: 2,
            sigma_xy: 0.01,
            sigma_theta: 0.005,
            kernel: RobustKernel::Huber { delta: 2.0 },
            trusted_group: 3,
            reject_distance: 6.0,
        }
    }
}

/// The sparse least-squares optimisation of the pose graph.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct OptimizerConfig {
    /// The graph is optimised after this many new nodes (and once at the end).
    pub every_n_nodes: usize,
    /// Levenberg-Marquardt iterations at most per optimisation.
    pub max_iterations: usize,
    /// Standard deviations of a node in its submap (from local matching) (m, rad).
    pub intra_sigma_xy: f64,
    pub intra_sigma_theta: f64,
    /// Standard deviations of the local-SLAM motion between consecutive nodes (m, rad).
    pub consecutive_sigma_xy: f64,
    pub consecutive_sigma_theta: f64,
    /// Rounds of "optimise, switch off inconsistent closures" at most.
    pub rejection_rounds: usize,
}

impl Default for OptimizerConfig {
    fn default() -> Self {
        OptimizerConfig {
            every_n_nodes: 90,
            max_iterations: 15,
            intra_sigma_xy: 0.02,
            intra_sigma_theta: 0.01,
            consecutive_sigma_xy: 0.02,
            consecutive_sigma_theta: 0.01,
            rejection_rounds: 3,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct GraphConfig {
    /// Cell size of the submaps and of the saved map (m).
    pub resolution: f64,
    /// Beams are matched and mapped up to this range; longer ones only clear free space
    /// up to it (m).
    pub usable_range: f64,
    /// No-return beams clear free space up to this range (m); 0 leaves them out.
    pub no_return_range: f64,
    /// Beams clear free space only from this far (m) from the sensor out (0: from the
    /// sensor); see [`crate::slam::SlamConfig::clear_from`].
    pub clear_from: f64,
    pub submap: SubmapConfig,
    pub motion_filter: MotionFilterConfig,
    pub correlative: CorrelativeConfig,
    pub local_match: LocalMatchConfig,
    pub loop_closure: LoopClosureConfig,
    pub optimizer: OptimizerConfig,
    /// Poses of scans between two nodes are blended from both nodes' corrections.
    pub interpolate_trajectory: bool,
    /// Cells whose reflection probability exceeds this are occupied in the saved map.
    pub map_occupied_threshold: f32,
    /// Odometry readings beyond these bounds are never matched or mapped (as the filter's).
    pub odometry_bounds: OdometryBounds,
}

impl Default for GraphConfig {
    fn default() -> Self {
        GraphConfig {
            resolution: 0.05,
            usable_range: 30.0,
            no_return_range: 5.0,
            clear_from: 0.0,
            submap: SubmapConfig::default(),
            motion_filter: MotionFilterConfig::default(),
            correlative: CorrelativeConfig::default(),
            local_match: LocalMatchConfig::default(),
            loop_closure: LoopClosureConfig::default(),
            optimizer: OptimizerConfig::default(),
            interpolate_trajectory: true,
            map_occupied_threshold: 0.25,
            odometry_bounds: OdometryBounds::default(),
        }
    }
}

/// The preset names this back end answers to.
pub const GRAPH_PRESETS: &[(&str, &str)] = &[("graph", include_str!("../../presets/graph.json"))];

impl GraphConfig {
    pub fn preset_names() -> Vec<&'static str> {
        GRAPH_PRESETS.iter().map(|(n, _)| *n).collect()
    }

    /// Whether `name` is a preset of the graph back end.
    pub fn is_preset(name: &str) -> bool {
        GRAPH_PRESETS.iter().any(|(n, _)| *n == name)
    }

    pub fn preset(name: &str) -> Result<Self> {
        Self::from_json(overlay::preset_text(GRAPH_PRESETS, name, "graph presets")?)
    }

    /// Parses a (partial) JSON configuration over the defaults.
    pub fn from_json(text: &str) -> Result<Self> {
        let cfg: GraphConfig = overlay::parse_json("graph config", text)?;
        cfg.validate()?;
        Ok(cfg)
    }

    pub fn validate(&self) -> Result<()> {
        self.odometry_bounds.validate()?;
        check::positive("resolution", self.resolution)?;
        check::positive("usable_range", self.usable_range)?;
        check::non_negative("no_return_range", self.no_return_range)?;
        check::non_negative("clear_from", self.clear_from)?;
        let s = &self.submap;
        check::count("submap.nodes_per_submap", s.nodes_per_submap, 100_000)?;
        check::open_unit("submap.hit_probability", s.hit_probability)?;
        check::open_unit("submap.miss_probability", s.miss_probability)?;
        check::open_unit("submap.min_probability", s.min_probability)?;
        check::open_unit("submap.max_probability", s.max_probability)?;
        check::non_negative("submap.fill_tolerance", s.fill_tolerance)?;
        check::non_negative("submap.fill_max_gap", s.fill_max_gap)?;
        if !(s.hit_probability > 0.5) {
            return Err(EgmError::invalid(
                "submap.hit_probability",
                s.hit_probability,
                "must be > 0.5 (a hit makes a cell more likely occupied)",
            ));
        }
        if !(s.miss_probability < 0.5) {
            return Err(EgmError::invalid(
                "submap.miss_probability",
                s.miss_probability,
                "must be < 0.5 (a miss makes a cell more likely free)",
            ));
        }
        if !(s.min_probability < s.max_probability) {
            return Err(EgmError::invalid(
                "submap.min_probability",
                s.min_probability,
                format!("must be < max_probability ({})", s.max_probability),
            ));
        }
        let m = &self.motion_filter;
        check::non_negative("motion_filter.distance", m.distance)?;
        check::non_negative("motion_filter.angle", m.angle)?;
        if m.time.is_nan() {
            return Err(EgmError::invalid(
                "motion_filter.time",
                m.time,
                "must be a number",
            ));
        }
        let l = &self.local_match;
        check::positive("local_match.occupied_weight", l.occupied_weight)?;
        check::non_negative("local_match.translation_weight", l.translation_weight)?;
        check::non_negative("local_match.lateral_weight", l.lateral_weight)?;
        check::non_negative("local_match.rotation_weight", l.rotation_weight)?;
        check::count("local_match.max_iterations", l.max_iterations, 1000)?;
        check::count("local_match.min_submap_nodes", l.min_submap_nodes, 1000)?;
        check::non_negative("local_match.voxel_size", l.voxel_size)?;
        let r = &self.correlative;
        check::non_negative("correlative.linear_window", r.linear_window)?;
        check::half_angle("correlative.angular_window", r.angular_window)?;
        check::non_negative(
            "correlative.translation_delta_cost_weight",
            r.translation_delta_cost_weight,
        )?;
        check::non_negative(
            "correlative.rotation_delta_cost_weight",
            r.rotation_delta_cost_weight,
        )?;
        if let Some(m) = r.turn_doubt_margin {
            check::non_negative("correlative.turn_doubt_margin", m)?;
        }
        if !(r.range_quantile.is_finite() && (0.0..=1.0).contains(&r.range_quantile)) {
            return Err(EgmError::invalid(
                "correlative.range_quantile",
                r.range_quantile,
                "must be in [0, 1]",
            ));
        }
        let c = &self.loop_closure;
        check::non_negative("loop_closure.max_distance", c.max_distance)?;
        check::non_negative("loop_closure.linear_window", c.linear_window)?;
        check::non_negative("loop_closure.window_growth", c.window_growth)?;
        if !(c.max_linear_window >= c.linear_window) {
            return Err(EgmError::invalid(
                "loop_closure.max_linear_window",
                c.max_linear_window,
                format!("must be at least linear_window ({})", c.linear_window),
            ));
        }
        check::half_angle("loop_closure.angular_window", c.angular_window)?;
        check::count("loop_closure.depth", c.depth, 12)?;
        if !(c.min_score.is_finite() && c.min_score > 0.0 && c.min_score <= 1.0) {
            return Err(EgmError::invalid(
                "loop_closure.min_score",
                c.min_score,
                "must be in (0, 1]",
            ));
        }
        check::count("loop_closure.every_nth", c.every_nth, 1_000_000)?;
        check::positive("loop_closure.max_range", c.max_range)?;
        check::count(
            "loop_closure.max_submaps_per_node",
            c.max_submaps_per_node,
            1_000_000,
        )?;
        check::non_negative("loop_closure.voxel_size", c.voxel_size)?;
        check::positive("loop_closure.sigma_xy", c.sigma_xy)?;
        check::positive("loop_closure.sigma_theta", c.sigma_theta)?;
        check::positive("loop_closure.reject_distance", c.reject_distance)?;
        c.kernel.validate("loop_closure.kernel")?;
        let o = &self.optimizer;
        check::count("optimizer.every_n_nodes", o.every_n_nodes, 1_000_000)?;
        check::count("optimizer.max_iterations", o.max_iterations, 1000)?;
        check::positive("optimizer.intra_sigma_xy", o.intra_sigma_xy)?;
        check::positive("optimizer.intra_sigma_theta", o.intra_sigma_theta)?;
        check::positive("optimizer.consecutive_sigma_xy", o.consecutive_sigma_xy)?;
        check::positive(
            "optimizer.consecutive_sigma_theta",
            o.consecutive_sigma_theta,
        )?;
        if !(0.0..=1.0).contains(&self.map_occupied_threshold) {
            return Err(EgmError::invalid(
                "map_occupied_threshold",
                self.map_occupied_threshold,
                "must be in [0, 1]",
            ));
        }
        Ok(())
    }
}
