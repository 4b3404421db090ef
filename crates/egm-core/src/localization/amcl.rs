//! Adaptive Monte Carlo Localization on a saved [`OccupancyMap`], after ROS amcl:
//! odometry motion model ([`OdomStep`]), likelihood-field beam model ([`BeamModel`]),
//! KLD-sampling of the particle count ([`kld_limit`]) and recovery by random particles
//! driven by the short/long-term likelihood averages `w_fast`/`w_slow`.

use super::kld::{kld_limit, Bin, BinCounter};
use super::likelihood_field::{BeamModel, LikelihoodField};
use super::motion::OdomStep;
use crate::check;
use crate::error::{EgmError, Result};
use crate::geometry::{normalize_angle, Pose2};
use crate::grid::OccupancyMap;
use crate::scan::LaserScan;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::f64::consts::PI;

/// AMCL parameters. Names and defaults follow ROS amcl where it has them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AmclConfig {
    /// Lower bound of the KLD-adapted particle count (ROS 100).
    pub min_particles: usize,
    /// Upper bound; also the count used for a fresh initial pose or global localization (ROS 5000).
    pub max_particles: usize,
    /// KLD error bound ε between true and estimated posterior (ROS 0.01).
    pub kld_err: f64,
    /// Normal quantile used in the KLD bound, passed in as ROS does (ROS 0.99).
    pub kld_z: f64,
    /// KLD histogram bin sizes: x (m), y (m), θ (rad). ROS: 0.5 m, 0.5 m, 10°.
    pub kld_bin_x: f64,
    pub kld_bin_y: f64,
    pub kld_bin_theta: f64,
    /// Translation (m) that triggers a filter update (ROS 0.2).
    pub update_min_d: f64,
    /// Rotation (rad) that triggers a filter update (ROS π/6).
    pub update_min_a: f64,
    /// Filter updates between resamplings (ROS 2).
    pub resample_interval: usize,
    /// Decay rate of the slow likelihood average; 0 disables recovery (ROS 0.0, suggests 0.001).
    pub recover_alpha_slow: f64,
    /// Decay rate of the fast likelihood average; 0 disables recovery (ROS 0.0, suggests 0.1).
    pub recover_alpha_fast: f64,
    /// Beams used per scan, evenly spread (ROS `laser_max_beams` 30).
    pub laser_max_beams: usize,
    /// Readings below this are dropped; ≤ 0 uses the scan's `range_min` (ROS -1).
    pub laser_min_range: f64,
    /// Readings at or above this are dropped; ≤ 0 uses the scan's `range_max` (ROS -1).
    pub laser_max_range: f64,
    /// Weight of the Gaussian hit term (ROS 0.95).
    pub laser_z_hit: f64,
    /// Weight of the uniform random term (ROS 0.05).
    pub laser_z_rand: f64,
    /// Std. dev. (m) of the hit term (ROS 0.2).
    pub laser_sigma_hit: f64,
    /// Distances in the likelihood field are capped here (m) (ROS 2.0).
    pub laser_likelihood_max_dist: f64,
    /// Rotation noise from rotation (ROS 0.2).
    pub odom_alpha1: f64,
    /// Rotation noise from translation (ROS 0.2).
    pub odom_alpha2: f64,
    /// Translation noise from translation (ROS 0.2).
    pub odom_alpha3: f64,
    /// Translation noise from rotation (ROS 0.2).
    pub odom_alpha4: f64,
    /// Pose of the laser frame in `base_link` (identity for the merged scan of fusion).
    pub laser_pose: Pose2,
    /// Map cells with occupancy ≥ this are obstacles (map_server 0.65).
    pub occupied_thresh: f32,
    /// Map cells with 0 ≤ occupancy ≤ this are free: random particles go there (map_server 0.25).
    pub free_thresh: f32,
    /// Seed of the filter's random stream.
    pub seed: u64,
}

impl Default for AmclConfig {
    fn default() -> Self {
        AmclConfig {
            min_particles: 100,
            max_particles: 5000,
            kld_err: 0.01,
            kld_z: 0.99,
            kld_bin_x: 0.5,
            kld_bin_y: 0.5,
            kld_bin_theta: 10f64.to_radians(),
            update_min_d: 0.2,
            update_min_a: PI / 6.0,
            resample_interval: 2,
            recover_alpha_slow: 0.0,
            recover_alpha_fast: 0.0,
            laser_max_beams: 30,
            laser_min_range: -1.0,
            laser_max_range: -1.0,
            laser_z_hit: 0.95,
            laser_z_rand: 0.05,
            laser_sigma_hit: 0.2,
            laser_likelihood_max_dist: 2.0,
            odom_alpha1: 0.2,
            odom_alpha2: 0.2,
            odom_alpha3: 0.2,
            odom_alpha4: 0.2,
            laser_pose: Pose2::IDENTITY,
            occupied_thresh: 0.65,
            free_thresh: 0.25,
            seed: 0,
        }
    }
}

/// The largest particle cloud AMCL accepts (ROS amcl's default is 5000; global
/// localization over a whole building needs some 10⁵): beyond it, the cloud alone takes
/// gigabytes and every update seconds.
pub const MAX_PARTICLES: usize = 10_000_000;

impl AmclConfig {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        if self.min_particles == 0 {
            return Err(EgmError::invalid("min_particles", 0, "must be >= 1"));
        }
        if self.max_particles < self.min_particles {
            return Err(EgmError::invalid(
                "max_particles",
                self.max_particles,
                format!("must be >= min_particles ({})", self.min_particles),
            ));
        }
        if self.max_particles > MAX_PARTICLES {
            // Two particle buffers and the resampling CDF per particle.
            let per = 2 * std::mem::size_of::<Particle>() + std::mem::size_of::<f64>();
            return Err(EgmError::invalid(
                "max_particles",
                self.max_particles,
                format!(
                    "needs about {:.0} MiB; at most {MAX_PARTICLES} ({:.0} MiB) are allowed",
                    (self.max_particles as f64 * per as f64) / 1048576.0,
                    (MAX_PARTICLES * per) as f64 / 1048576.0
                ),
            ));
        }
        check::positive("kld_err", self.kld_err)?;
        check::non_negative("kld_z", self.kld_z)?;
        check::positive("kld_bin_x", self.kld_bin_x)?;
        check::positive("kld_bin_y", self.kld_bin_y)?;
        check::positive("kld_bin_theta", self.kld_bin_theta)?;
        check::non_negative("update_min_d", self.update_min_d)?;
        check::non_negative("update_min_a", self.update_min_a)?;
        if self.resample_interval == 0 {
            return Err(EgmError::invalid("resample_interval", 0, "must be >= 1"));
        }
        check::unit("recover_alpha_slow", self.recover_alpha_slow)?;
        check::unit("recover_alpha_fast", self.recover_alpha_fast)?;
        if self.laser_max_beams == 0 {
            return Err(EgmError::invalid("laser_max_beams", 0, "must be >= 1"));
        }
        if !self.laser_min_range.is_finite() {
            return Err(EgmError::invalid(
                "laser_min_range",
                self.laser_min_range,
                "must be finite",
            ));
        }
        if !self.laser_max_range.is_finite() {
            return Err(EgmError::invalid(
                "laser_max_range",
                self.laser_max_range,
                "must be finite",
            ));
        }
        check::non_negative("laser_z_hit", self.laser_z_hit)?;
        check::non_negative("laser_z_rand", self.laser_z_rand)?;
        if self.laser_z_hit + self.laser_z_rand <= 0.0 {
            return Err(EgmError::invalid(
                "laser_z_hit + laser_z_rand",
                self.laser_z_hit + self.laser_z_rand,
                "must be > 0",
            ));
        }
        check::positive("laser_sigma_hit", self.laser_sigma_hit)?;
        check::positive("laser_likelihood_max_dist", self.laser_likelihood_max_dist)?;
        check::non_negative("odom_alpha1", self.odom_alpha1)?;
        check::non_negative("odom_alpha2", self.odom_alpha2)?;
        check::non_negative("odom_alpha3", self.odom_alpha3)?;
        check::non_negative("odom_alpha4", self.odom_alpha4)?;
        if !self.laser_pose.is_finite() {
            return Err(EgmError::invalid(
                "laser_pose",
                format!("{:?}", self.laser_pose),
                "must be finite",
            ));
        }
        if !(self.occupied_thresh.is_finite()
            && self.occupied_thresh > 0.0
            && self.occupied_thresh <= 1.0)
        {
            return Err(EgmError::invalid(
                "occupied_thresh",
                self.occupied_thresh,
                "must be in (0, 1]",
            ));
        }
        if !(self.free_thresh.is_finite()
            && self.free_thresh >= 0.0
            && self.free_thresh < self.occupied_thresh)
        {
            return Err(EgmError::invalid(
                "free_thresh",
                self.free_thresh,
                format!("must be in [0, occupied_thresh = {})", self.occupied_thresh),
            ));
        }
        Ok(())
    }

    fn bins(&self) -> [f64; 3] {
        [self.kld_bin_x, self.kld_bin_y, self.kld_bin_theta]
    }
}

/// One hypothesis of the robot pose (`base_link` in `map`) and its normalised weight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Particle {
    pub pose: Pose2,
    pub weight: f64,
}

/// A pose estimate: weighted mean and 3×3 covariance over (x, y, θ); θ is a circular mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseEstimate {
    pub pose: Pose2,
    pub covariance: [[f64; 3]; 3],
    /// Total weight of the particles that make it (1 for the whole cloud).
    pub weight: f64,
    pub particles: usize,
}

/// What one call of [`Amcl::update`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct UpdateOutcome {
    /// The filter ran (the robot moved past `update_min_d`/`update_min_a`, or it was the first scan).
    pub updated: bool,
    pub resampled: bool,
    /// Random particles injected by the recovery in this resampling.
    pub random_particles: usize,
}

/// The filter. Build it on a map, give it a pose ([`Amcl::set_initial_pose`]) or ask for
/// [`Amcl::global_localization`], then feed odometry + scans to [`Amcl::update`].
#[derive(Debug, Clone)]
pub struct Amcl {
    cfg: AmclConfig,
    model: BeamModel,
    free_cells: Vec<(f64, f64)>,
    free_cell_size: f64,
    particles: Vec<Particle>,
    spare: Vec<Particle>,
    cdf: Vec<f64>,
    beams: Vec<(f64, f64)>,
    bins: BinCounter,
    rng: ChaCha8Rng,
    w_slow: f64,
    w_fast: f64,
    /// Odometry pose at the last filter update; `None` until the first scan.
    last_odom: Option<Pose2>,
    resample_count: usize,
}

impl Amcl {
    /// Precomputes the likelihood field of `map` (once) and starts with the particles of
    /// the default initial pose of ROS amcl (origin, cov xx = yy = 0.25 m², aa = (π/12)²).
    pub fn new(map: &OccupancyMap, cfg: AmclConfig) -> Result<Self> {
        cfg.validate()?;
        let field = LikelihoodField::new(
            map,
            cfg.occupied_thresh,
            cfg.laser_likelihood_max_dist as f32,
        )?;
        let model = BeamModel::new(
            field,
            cfg.laser_z_hit,
            cfg.laser_z_rand,
            cfg.laser_sigma_hit,
        );
        let mut free_cells = Vec::new();
        for row in 0..map.height {
            for col in 0..map.width {
                let p = map.get(col, row);
                if p >= 0.0 && p <= cfg.free_thresh {
                    // Lower-left corner in the map's own (unrotated) frame.
                    free_cells.push((col as f64 * map.resolution, row as f64 * map.resolution));
                }
            }
        }
        let rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let mut amcl = Amcl {
            cfg,
            model,
            free_cells,
            free_cell_size: map.resolution,
            particles: Vec::new(),
            spare: Vec::new(),
            cdf: Vec::new(),
            beams: Vec::new(),
            bins: BinCounter::default(),
            rng,
            w_slow: 0.0,
            w_fast: 0.0,
            last_odom: None,
            resample_count: 0,
        };
        let aa = (PI / 12.0).powi(2);
        amcl.set_initial_pose(
            Pose2::IDENTITY,
            [[0.25, 0.0, 0.0], [0.0, 0.25, 0.0], [0.0, 0.0, aa]],
        )?;
        Ok(amcl)
    }

    pub fn config(&self) -> &AmclConfig {
        &self.cfg
    }

    /// Sets the laser's pose in base_link (`laser_pose`) for the next updates.
    pub fn set_laser_pose(&mut self, pose: Pose2) -> Result<()> {
        if !pose.is_finite() {
            return Err(EgmError::invalid(
                "laser_pose",
                format!("{pose:?}"),
                "must be finite",
            ));
        }
        self.cfg.laser_pose = pose;
        Ok(())
    }

    pub fn likelihood_field(&self) -> &LikelihoodField {
        self.model.field()
    }

    /// Replaces the cloud by `max_particles` samples of N(mean, cov) over (x, y, θ).
    /// `cov` must be symmetric positive semi-definite.
    pub fn set_initial_pose(&mut self, mean: Pose2, cov: [[f64; 3]; 3]) -> Result<()> {
        if !mean.is_finite() {
            return Err(EgmError::invalid(
                "initial pose",
                format!("{mean:?}"),
                "must be finite",
            ));
        }
        let m = nalgebra::Matrix3::from_fn(|r, c| cov[r][c]);
        if m.iter().any(|v| !v.is_finite()) || (m - m.transpose()).abs().max() > 1e-9 {
            return Err(EgmError::invalid(
                "initial covariance",
                format!("{cov:?}"),
                "must be finite and symmetric",
            ));
        }
        // A tiny ridge lets exact (zero-variance) poses through the Cholesky factorisation.
        let l = nalgebra::Cholesky::new(m + nalgebra::Matrix3::identity() * 1e-12)
            .ok_or_else(|| {
                EgmError::invalid(
                    "initial covariance",
                    format!("{cov:?}"),
                    "must be positive semi-definite",
                )
            })?
            .l();
        let n = self.cfg.max_particles;
        self.particles.clear();
        for _ in 0..n {
            let z = nalgebra::Vector3::new(self.gauss(), self.gauss(), self.gauss());
            let d = l * z;
            self.particles.push(Particle {
                pose: Pose2::new(
                    mean.x + d[0],
                    mean.y + d[1],
                    normalize_angle(mean.theta + d[2]),
                ),
                weight: 1.0 / n as f64,
            });
        }
        self.reset_filter_state();
        Ok(())
    }

    /// Spreads `max_particles` uniformly over the free cells with uniform headings.
    pub fn global_localization(&mut self) -> Result<()> {
        if self.free_cells.is_empty() {
            return Err(EgmError::invalid(
                "map",
                "no free cell",
                format!(
                    "global localization needs cells with 0 <= p <= free_thresh ({})",
                    self.cfg.free_thresh
                ),
            ));
        }
        let n = self.cfg.max_particles;
        self.particles.clear();
        for _ in 0..n {
            let pose = self.random_free_pose();
            self.particles.push(Particle {
                pose,
                weight: 1.0 / n as f64,
            });
        }
        self.reset_filter_state();
        Ok(())
    }

    fn reset_filter_state(&mut self) {
        self.w_slow = 0.0;
        self.w_fast = 0.0;
        self.resample_count = 0;
        // The next scan updates the filter without motion (ROS' forced first update).
        self.last_odom = None;
    }

    fn gauss(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    fn random_free_pose(&mut self) -> Pose2 {
        let i = self.rng.gen_range(0..self.free_cells.len());
        let (cx, cy) = self.free_cells[i];
        let lx = cx + self.rng.gen::<f64>() * self.free_cell_size;
        let ly = cy + self.rng.gen::<f64>() * self.free_cell_size;
        let (x, y) = self.model.field().geometry().origin.transform_point(lx, ly);
        Pose2::new(x, y, self.rng.gen_range(-PI..PI))
    }

    /// One odometry + scan step. `odom` is `base_link` in `odom` at the scan's time; `scan`
    /// is in the laser frame (`laser_pose` in `base_link`). The filter only runs once the
    /// robot moved `update_min_d` or turned `update_min_a` since its last run.
    pub fn update(&mut self, odom: Pose2, scan: &LaserScan) -> Result<UpdateOutcome> {
        if !odom.is_finite() {
            return Err(EgmError::invalid(
                "odom pose",
                format!("{odom:?}"),
                "must be finite",
            ));
        }
        scan.validate()?;
        let mut out = UpdateOutcome {
            updated: false,
            resampled: false,
            random_particles: 0,
        };
        match self.last_odom {
            None => {}
            Some(last) => {
                let d = odom.relative_to(&last);
                if d.translation_norm() < self.cfg.update_min_d
                    && d.theta.abs() < self.cfg.update_min_a
                {
                    return Ok(out);
                }
                let a = [
                    self.cfg.odom_alpha1,
                    self.cfg.odom_alpha2,
                    self.cfg.odom_alpha3,
                    self.cfg.odom_alpha4,
                ];
                let step = OdomStep::new(&last, &odom, a);
                for p in self.particles.iter_mut() {
                    step.sample(&mut p.pose, &mut self.rng);
                }
            }
        }
        self.last_odom = Some(odom);
        out.updated = true;
        self.sensor_update(scan);
        self.resample_count += 1;
        if self
            .resample_count
            .is_multiple_of(self.cfg.resample_interval)
        {
            out.random_particles = self.resample();
            out.resampled = true;
        }
        Ok(out)
    }

    /// The beams the model uses: `laser_max_beams` evenly spread, real returns only.
    fn select_beams(&mut self, scan: &LaserScan) -> f64 {
        let range_min = if self.cfg.laser_min_range > 0.0 {
            self.cfg.laser_min_range
        } else {
            scan.range_min as f64
        };
        let range_max = if self.cfg.laser_max_range > 0.0 {
            self.cfg.laser_max_range
        } else {
            scan.range_max as f64
        };
        let n = scan.ranges.len();
        let used = self.cfg.laser_max_beams.min(n);
        // ROS: step = (n − 1)/(max_beams − 1), beams 0, step, 2·step, …
        let step = if used > 1 {
            ((n - 1) / (used - 1)).max(1)
        } else {
            n.max(1)
        };
        self.beams.clear();
        let mut i = 0;
        while i < n {
            let r = scan.ranges[i] as f64;
            // REP 117: ±inf and NaN carry no endpoint; readings at the maximum are misses.
            if r.is_finite() && r >= range_min && r < range_max {
                let a = scan.angle(i) as f64;
                self.beams.push((r * a.cos(), r * a.sin()));
            }
            i += step;
        }
        range_max
    }

    fn sensor_update(&mut self, scan: &LaserScan) {
        let range_max = self.select_beams(scan);
        if self.beams.is_empty() {
            return; // nothing to weigh with: keep the weights
        }
        let laser_pose = self.cfg.laser_pose;
        let mut total = 0.0;
        for p in self.particles.iter_mut() {
            let laser = p.pose.compose(&laser_pose);
            p.weight *= self.model.likelihood(&laser, &self.beams, range_max);
            total += p.weight;
        }
        if !(total > 0.0 && total.is_finite()) {
            let n = self.particles.len() as f64;
            for p in self.particles.iter_mut() {
                p.weight = 1.0 / n;
            }
            return;
        }
        for p in self.particles.iter_mut() {
            p.weight /= total;
        }
        // Weights were normalised before this scan, so `total` is the weighted mean
        // likelihood: independent of the particle count (ROS divides it by N, which makes
        // a KLD shrink of the cloud look like a likelihood jump).
        let w_avg = total;
        if self.w_slow == 0.0 {
            self.w_slow = w_avg;
        } else {
            self.w_slow += self.cfg.recover_alpha_slow * (w_avg - self.w_slow);
        }
        if self.w_fast == 0.0 {
            self.w_fast = w_avg;
        } else {
            self.w_fast += self.cfg.recover_alpha_fast * (w_avg - self.w_fast);
        }
    }

    /// KLD-sampling resampling with random-particle recovery. Returns the number of random particles.
    fn resample(&mut self) -> usize {
        let w_diff = if self.w_slow > 0.0 {
            (1.0 - self.w_fast / self.w_slow).max(0.0)
        } else {
            0.0
        };
        self.cdf.clear();
        let mut acc = 0.0;
        for p in &self.particles {
            acc += p.weight;
            self.cdf.push(acc);
        }
        let bins = self.cfg.bins();
        self.bins.clear();
        self.spare.clear();
        let mut random = 0;
        loop {
            let pose =
                if w_diff > 0.0 && self.rng.gen::<f64>() < w_diff && !self.free_cells.is_empty() {
                    random += 1;
                    self.random_free_pose()
                } else {
                    let u = self.rng.gen::<f64>() * acc;
                    let i = self
                        .cdf
                        .partition_point(|&c| c < u)
                        .min(self.particles.len() - 1);
                    self.particles[i].pose
                };
            self.spare.push(Particle { pose, weight: 1.0 });
            let k = self.bins.insert(&pose, bins);
            let n = self.spare.len();
            if n >= self.cfg.max_particles
                || n >= kld_limit(
                    k,
                    self.cfg.kld_err,
                    self.cfg.kld_z,
                    self.cfg.min_particles,
                    self.cfg.max_particles,
                )
            {
                break;
            }
        }
        let n = self.spare.len() as f64;
        for p in self.spare.iter_mut() {
            p.weight = 1.0 / n;
        }
        std::mem::swap(&mut self.particles, &mut self.spare);
        if w_diff > 0.0 {
            // ROS resets the averages after an injection so it does not spiral.
            self.w_slow = 0.0;
            self.w_fast = 0.0;
        }
        random
    }

    pub fn particles(&self) -> &[Particle] {
        &self.particles
    }

    pub fn len(&self) -> usize {
        self.particles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// The long- and short-term likelihood averages (w_slow, w_fast).
    pub fn likelihood_averages(&self) -> (f64, f64) {
        (self.w_slow, self.w_fast)
    }

    /// Weighted mean and covariance of the whole cloud.
    pub fn mean_estimate(&self) -> PoseEstimate {
        stats(self.particles.iter())
    }

    /// The estimate of ROS amcl: particles clustered by adjacent KLD bins, the heaviest
    /// cluster's mean and covariance. Unlike the whole-cloud mean it stays on one mode
    /// while global localization is still ambiguous.
    pub fn estimate(&self) -> PoseEstimate {
        let bins = self.cfg.bins();
        let n_theta = ((2.0 * PI / bins[2]).ceil() as i32).max(1);
        let wrap = |t: i32| -> i32 { t.rem_euclid(n_theta) };
        // θ bins counted from −π and wrapped, so clusters join across ±π.
        let key = |p: &Pose2| -> Bin {
            (
                (p.x / bins[0]).floor() as i32,
                (p.y / bins[1]).floor() as i32,
                wrap(((p.theta + PI) / bins[2]).floor() as i32),
            )
        };
        let mut of_bin: HashMap<Bin, usize> = HashMap::new();
        let mut keys: Vec<Bin> = Vec::new();
        let mut bin_of_particle = Vec::with_capacity(self.particles.len());
        for p in &self.particles {
            let k = key(&p.pose);
            let i = *of_bin.entry(k).or_insert_with(|| {
                keys.push(k);
                keys.len() - 1
            });
            bin_of_particle.push(i);
        }
        // Flood fill over the 26 neighbouring bins.
        let mut cluster = vec![usize::MAX; keys.len()];
        let mut n_clusters = 0;
        let mut stack = Vec::new();
        for start in 0..keys.len() {
            if cluster[start] != usize::MAX {
                continue;
            }
            cluster[start] = n_clusters;
            stack.push(start);
            while let Some(i) = stack.pop() {
                let (bx, by, bt) = keys[i];
                for dx in -1..=1 {
                    for dy in -1..=1 {
                        for dt in -1..=1 {
                            if let Some(&j) = of_bin.get(&(bx + dx, by + dy, wrap(bt + dt))) {
                                if cluster[j] == usize::MAX {
                                    cluster[j] = n_clusters;
                                    stack.push(j);
                                }
                            }
                        }
                    }
                }
            }
            n_clusters += 1;
        }
        let mut weight = vec![0.0; n_clusters];
        for (p, &b) in self.particles.iter().zip(&bin_of_particle) {
            weight[cluster[b]] += p.weight;
        }
        let best = weight
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, _)| i)
            .unwrap_or(0);
        stats(
            self.particles
                .iter()
                .zip(&bin_of_particle)
                .filter(|(_, &b)| cluster[b] == best)
                .map(|(p, _)| p),
        )
    }

    /// The overlap ratio of the paper (eqs. 11–12): the fraction of particles within
    /// `radius` (the paper: 0.5 m) of `true_pose`.
    pub fn overlap_ratio_within(&self, true_pose: &Pose2, radius: f64) -> f64 {
        overlap_ratio(&self.particles, true_pose, radius)
    }

    /// [`Amcl::overlap_ratio_within`] at the paper's 0.5 m.
    pub fn overlap_ratio(&self, true_pose: &Pose2) -> f64 {
        overlap_ratio(&self.particles, true_pose, 0.5)
    }
}

/// Fraction of `particles` whose position lies within `radius` of `pose` (0 for none).
pub fn overlap_ratio(particles: &[Particle], pose: &Pose2, radius: f64) -> f64 {
    if particles.is_empty() {
        return 0.0;
    }
    let r2 = radius * radius;
    let inside = particles
        .iter()
        .filter(|p| (p.pose.x - pose.x).powi(2) + (p.pose.y - pose.y).powi(2) <= r2)
        .count();
    inside as f64 / particles.len() as f64
}

/// Weighted mean (circular in θ) and covariance of some particles.
fn stats<'a>(ps: impl Iterator<Item = &'a Particle> + Clone) -> PoseEstimate {
    let (mut w, mut x, mut y, mut s, mut c, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0, 0usize);
    for p in ps.clone() {
        w += p.weight;
        x += p.weight * p.pose.x;
        y += p.weight * p.pose.y;
        s += p.weight * p.pose.theta.sin();
        c += p.weight * p.pose.theta.cos();
        n += 1;
    }
    if w.is_nan() || w <= 0.0 {
        return PoseEstimate {
            pose: Pose2::IDENTITY,
            covariance: [[0.0; 3]; 3],
            weight: 0.0,
            particles: n,
        };
    }
    let mean = Pose2::new(x / w, y / w, s.atan2(c));
    let mut cov = [[0.0; 3]; 3];
    for p in ps {
        let d = [
            p.pose.x - mean.x,
            p.pose.y - mean.y,
            normalize_angle(p.pose.theta - mean.theta),
        ];
        for r in 0..3 {
            for k in 0..3 {
                cov[r][k] += p.weight * d[r] * d[k];
            }
        }
    }
    for row in cov.iter_mut() {
        for v in row.iter_mut() {
            *v /= w;
        }
    }
    PoseEstimate {
        pose: mean,
        covariance: cov,
        weight: w,
        particles: n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn free_map() -> OccupancyMap {
        let mut m = OccupancyMap::new(40, 40, 0.1, Pose2::IDENTITY).expect("map");
        m.data.iter_mut().for_each(|v| *v = 0.0);
        m
    }

    #[test]
    fn bad_config_is_named() {
        let cfg = AmclConfig {
            max_particles: 10,
            min_particles: 20,
            ..Default::default()
        };
        let e = Amcl::new(&free_map(), cfg).expect_err("must fail");
        assert!(e.to_string().contains("max_particles"), "{e}");
        let cfg = AmclConfig {
            laser_sigma_hit: f64::NAN,
            ..Default::default()
        };
        assert!(Amcl::new(&free_map(), cfg).is_err());
    }

    #[test]
    fn initial_pose_samples_have_the_asked_moments() {
        let cfg = AmclConfig {
            max_particles: 4000,
            ..Default::default()
        };
        let mut a = Amcl::new(&free_map(), cfg).expect("amcl");
        a.set_initial_pose(
            Pose2::new(2.0, 1.0, 3.0),
            [[0.04, 0.0, 0.0], [0.0, 0.09, 0.0], [0.0, 0.0, 0.01]],
        )
        .expect("pose");
        let e = a.mean_estimate();
        assert!((e.pose.x - 2.0).abs() < 0.02 && (e.pose.y - 1.0).abs() < 0.02);
        assert!(
            normalize_angle(e.pose.theta - 3.0).abs() < 0.01,
            "wraps ±π correctly"
        );
        assert!((e.covariance[0][0] - 0.04).abs() < 0.005);
        assert!((e.covariance[1][1] - 0.09).abs() < 0.01);
        assert!((e.covariance[2][2] - 0.01).abs() < 0.002);
        assert!(a
            .set_initial_pose(
                Pose2::new(f64::NAN, 0.0, 0.0),
                [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]]
            )
            .is_err());
        assert!(a
            .set_initial_pose(
                Pose2::IDENTITY,
                [[-1.0, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]]
            )
            .is_err());
    }

    #[test]
    fn overlap_ratio_counts_particles_within_radius() {
        let ps: Vec<Particle> = (0..10)
            .map(|i| Particle {
                pose: Pose2::new(i as f64 * 0.1, 0.0, 0.0),
                weight: 0.1,
            })
            .collect();
        assert!((overlap_ratio(&ps, &Pose2::IDENTITY, 0.5) - 0.6).abs() < 1e-12);
        assert_eq!(overlap_ratio(&[], &Pose2::IDENTITY, 0.5), 0.0);
    }

    #[test]
    fn same_seed_same_cloud() {
        let cfg = AmclConfig {
            max_particles: 300,
            seed: 5,
            ..Default::default()
        };
        let a = Amcl::new(&free_map(), cfg.clone()).expect("a");
        let b = Amcl::new(&free_map(), cfg).expect("b");
        assert_eq!(a.particles(), b.particles());
    }
}
