//! Python bindings of navigation: `Amcl` (localization), `Costmap`, `plan` / `path_blocked`
//! (global planning), `Dwa` (local planner), `Recovery` (recovery behaviours). Maps cross
//! as GridMap(grid (H, W) float with −1 = unknown and row 0 at the bottom, resolution,
//! origin (x, y, θ)), like `Slam.map()` returns; configs as dicts; poses as `Pose2` or
//! (x, y, θ) tuples; scans as `LaserScan`.

use crate::config;
use crate::errors::{columns, pose_of, to_py};
use crate::geometry::{grid_map, tuple, PoseArg};
use crate::scan::PyLaserScan;
use egm_core::grid::OccupancyMap;
use egm_core::localization::{overlap_ratio as core_overlap_ratio, Amcl, AmclConfig, Particle};
use egm_core::planning::{
    path_blocked as core_path_blocked, Costmap, CostmapConfig, Dwa, DwaConfig, DwaStatus,
    GlobalPlanner, GlobalPlannerConfig, PlannerAlgorithm, Recovery, RecoveryBehavior,
    RecoveryConfig, RecoveryOutput,
};
use egm_core::{EgmError, Pose2};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// An [`OccupancyMap`] from a (H, W) float32 or float64 array.
pub(crate) fn map_of(
    grid: &Bound<'_, PyAny>,
    resolution: f64,
    origin: Option<PoseArg>,
) -> PyResult<OccupancyMap> {
    let origin = PoseArg::or_identity(origin, "origin")?;
    let (data, h, w): (Vec<f32>, usize, usize) =
        if let Ok(a) = grid.extract::<PyReadonlyArray2<'_, f32>>() {
            let s = a.shape();
            (a.as_array().iter().copied().collect(), s[0], s[1])
        } else {
            let a: PyReadonlyArray2<'_, f64> = grid.extract()?;
            let s = a.shape();
            (a.as_array().iter().map(|&v| v as f32).collect(), s[0], s[1])
        };
    let mut m = OccupancyMap::new(w, h, resolution, origin).map_err(to_py)?;
    if let Some(bad) = data.iter().find(|v| v.is_nan()) {
        return Err(to_py(EgmError::invalid(
            "grid",
            bad,
            "cells must be probabilities in [0, 1] or -1 (unknown)",
        )));
    }
    m.data = data;
    Ok(m)
}

fn count(v: Option<i64>, what: &str) -> PyResult<Option<usize>> {
    match v {
        None => Ok(None),
        Some(n) if n >= 1 => Ok(Some(n as usize)),
        Some(n) => Err(to_py(EgmError::invalid(what, n, "must be >= 1"))),
    }
}

fn cov3(a: PyReadonlyArray2<'_, f64>) -> PyResult<[[f64; 3]; 3]> {
    if a.shape() != [3, 3] {
        return Err(to_py(EgmError::invalid(
            "cov",
            format!("shape {:?}", a.shape()),
            "must be 3 x 3",
        )));
    }
    let v = a.as_array();
    Ok([
        [v[[0, 0]], v[[0, 1]], v[[0, 2]]],
        [v[[1, 0]], v[[1, 1]], v[[1, 2]]],
        [v[[2, 0]], v[[2, 1]], v[[2, 2]]],
    ])
}

/// A pose and its 3×3 covariance.
type PoseCov<'py> = ((f64, f64, f64), Bound<'py, PyArray2<f64>>);

fn mat<'py>(py: Python<'py>, c: &[[f64; 3]; 3]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_vec(py, c.iter().flatten().copied().collect()).reshape([3, 3])
}

/// AMCL on a map (a GridMap's grid, resolution, origin). `config`: a dict of `AmclConfig`
/// fields (ROS amcl names) laid over the defaults; `min_particles`, `max_particles`,
/// `seed` override it.
#[pyclass(module = "egm_py._egm", name = "Amcl")]
pub struct PyAmcl {
    amcl: Amcl,
}

#[pymethods]
impl PyAmcl {
    #[new]
    #[pyo3(signature = (grid, resolution, origin=None, config=None, min_particles=None, max_particles=None, seed=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        grid: &Bound<'_, PyAny>,
        resolution: f64,
        origin: Option<PoseArg>,
        config: Option<&Bound<'_, PyAny>>,
        min_particles: Option<i64>,
        max_particles: Option<i64>,
        seed: Option<u64>,
    ) -> PyResult<Self> {
        let map = map_of(grid, resolution, origin)?;
        let mut cfg: AmclConfig = config::overlay(py, &AmclConfig::default(), config)?;
        if let Some(n) = count(min_particles, "min_particles")? {
            cfg.min_particles = n;
        }
        if let Some(n) = count(max_particles, "max_particles")? {
            cfg.max_particles = n;
        }
        if let Some(s) = seed {
            cfg.seed = s;
        }
        let amcl = py.detach(|| Amcl::new(&map, cfg)).map_err(to_py)?;
        Ok(PyAmcl { amcl })
    }

    /// The full configuration as a dict.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        config::to_dict(py, self.amcl.config())
    }

    /// Resets the cloud to `max_particles` samples of N(pose, cov); `cov` is 3×3 over
    /// (x, y, θ), default ROS amcl's diag(0.25, 0.25, (π/12)²).
    #[pyo3(signature = (pose, cov=None))]
    fn set_initial_pose(
        &mut self,
        pose: PoseArg,
        cov: Option<PyReadonlyArray2<'_, f64>>,
    ) -> PyResult<()> {
        let p = pose.get("pose")?;
        let c = match cov {
            Some(a) => cov3(a)?,
            None => [
                [0.25, 0.0, 0.0],
                [0.0, 0.25, 0.0],
                [0.0, 0.0, (std::f64::consts::PI / 12.0).powi(2)],
            ],
        };
        self.amcl.set_initial_pose(p, c).map_err(to_py)
    }

    /// Spreads `max_particles` uniformly over the map's free cells.
    fn global_localization(&mut self) -> PyResult<()> {
        self.amcl.global_localization().map_err(to_py)
    }

    /// One odometry + scan step (scan in the laser frame). `mount`: the laser in
    /// base_link, kept for later steps (default: the config's `laser_pose`). Returns True
    /// when the filter ran (moved past update_min_d / update_min_a).
    #[pyo3(signature = (odom, scan, mount=None))]
    fn update(
        &mut self,
        py: Python<'_>,
        odom: PoseArg,
        scan: PyRef<'_, PyLaserScan>,
        mount: Option<PoseArg>,
    ) -> PyResult<bool> {
        let o = odom.get("odom")?;
        if let Some(m) = mount {
            self.amcl.set_laser_pose(m.get("mount")?).map_err(to_py)?;
        }
        let (amcl, scan) = (&mut self.amcl, scan.valid()?);
        py.detach(|| amcl.update(o, scan))
            .map(|u| u.updated)
            .map_err(to_py)
    }

    /// Particle poses, shape (N, 3): x, y, θ.
    fn particles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let ps = self.amcl.particles();
        let flat: Vec<f64> = ps
            .iter()
            .flat_map(|p| [p.pose.x, p.pose.y, p.pose.theta])
            .collect();
        PyArray1::from_vec(py, flat).reshape([ps.len(), 3])
    }

    /// Normalised particle weights, shape (N,).
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.amcl.particles().iter().map(|p| p.weight).collect())
    }

    fn __len__(&self) -> usize {
        self.amcl.len()
    }

    /// Weighted mean pose (x, y, θ) of the whole cloud.
    fn mean_pose(&self) -> (f64, f64, f64) {
        tuple(&self.amcl.mean_estimate().pose)
    }

    /// ROS amcl's estimate: the heaviest cluster's mean pose and 3×3 covariance.
    fn estimate<'py>(&self, py: Python<'py>) -> PyResult<PoseCov<'py>> {
        let e = self.amcl.estimate();
        Ok((tuple(&e.pose), mat(py, &e.covariance)?))
    }

    /// Covariance (3×3) of the whole cloud.
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        mat(py, &self.amcl.mean_estimate().covariance)
    }

    /// Fraction of particles within `radius` m of `true_pose` (the paper's eqs. 11–12).
    #[pyo3(signature = (true_pose, radius=0.5))]
    fn overlap_ratio(&self, true_pose: PoseArg, radius: f64) -> PyResult<f64> {
        let p = true_pose.get("true_pose")?;
        check_radius(radius)?;
        Ok(self.amcl.overlap_ratio_within(&p, radius))
    }
}

fn check_radius(radius: f64) -> PyResult<()> {
    if !(radius.is_finite() && radius > 0.0) {
        return Err(to_py(EgmError::invalid(
            "radius",
            radius,
            "must be finite and > 0",
        )));
    }
    Ok(())
}

/// Fraction of `particles` ((N, ≥2) array, x and y first) within `radius` m of
/// `true_pose` (the paper's eqs. 11–12); 0 for none. AMCL's own count, for any cloud.
#[pyfunction]
#[pyo3(signature = (particles, true_pose, radius=0.5))]
fn overlap_ratio(
    particles: PyReadonlyArray2<'_, f64>,
    true_pose: PoseArg,
    radius: f64,
) -> PyResult<f64> {
    let p = true_pose.get("true_pose")?;
    check_radius(radius)?;
    if particles.shape()[1] < 2 {
        return Err(to_py(EgmError::ShapeMismatch {
            what: "particles columns (x, y, ...)".into(),
            expected: 2,
            got: particles.shape()[1],
        }));
    }
    let a = particles.as_array();
    let ps: Vec<Particle> = a
        .rows()
        .into_iter()
        .map(|r| Particle {
            pose: Pose2::new(r[0], r[1], 0.0),
            weight: 1.0,
        })
        .collect();
    Ok(core_overlap_ratio(&ps, &p, radius))
}

/// The costmap: static layer from the map, obstacle layer from scans, inflation.
/// `config`: a dict of `CostmapConfig` fields.
#[pyclass(module = "egm_py._egm", name = "Costmap")]
pub struct PyCostmap {
    cm: Costmap,
}

#[pymethods]
impl PyCostmap {
    #[new]
    #[pyo3(signature = (grid, resolution, origin=None, config=None))]
    fn new(
        py: Python<'_>,
        grid: &Bound<'_, PyAny>,
        resolution: f64,
        origin: Option<PoseArg>,
        config: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let map = map_of(grid, resolution, origin)?;
        let cfg: CostmapConfig = config::overlay(py, &CostmapConfig::default(), config)?;
        let cm = py.detach(|| Costmap::from_map(&map, cfg)).map_err(to_py)?;
        Ok(PyCostmap { cm })
    }

    /// The full configuration as a dict.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        config::to_dict(py, self.cm.config())
    }

    /// Marks and clears the obstacle layer with a scan taken at `robot_pose` (map) by a
    /// sensor at `sensor_pose` (base_link), then re-inflates. `source` (0..8) keeps
    /// observation sources apart: a source's rays clear only the cells it marked, and only
    /// beyond `clear_from` (m, the sensor's blind range).
    #[pyo3(signature = (scan, robot_pose, sensor_pose=None, source=0, clear_from=0.0))]
    fn update_scan(
        &mut self,
        py: Python<'_>,
        scan: PyRef<'_, PyLaserScan>,
        robot_pose: PoseArg,
        sensor_pose: Option<PoseArg>,
        source: usize,
        clear_from: f64,
    ) -> PyResult<()> {
        let (r, s) = located(robot_pose, sensor_pose)?;
        let (cm, scan) = (&mut self.cm, scan.valid()?);
        py.detach(|| cm.update_obstacles_from(source, scan, &r, &s, clear_from))
            .map_err(to_py)
    }

    /// Frees static-layer (saved map) cells that a scan saw free over the robot's whole
    /// height: cells from `clear_from` (m) out that lie, grown by `margin` (m), wholly
    /// within the bins' returns (or `range_max` on no-return bins; NaN bins vouch for
    /// nothing). Only for a camera-only scan, from where its view spans the band; returns
    /// the cells freed.
    #[pyo3(signature = (scan, robot_pose, clear_from, margin, sensor_pose=None))]
    fn clear_static(
        &mut self,
        py: Python<'_>,
        scan: PyRef<'_, PyLaserScan>,
        robot_pose: PoseArg,
        clear_from: f64,
        margin: f64,
        sensor_pose: Option<PoseArg>,
    ) -> PyResult<usize> {
        let (r, s) = located(robot_pose, sensor_pose)?;
        let (cm, scan) = (&mut self.cm, scan.valid()?);
        py.detach(|| cm.clear_static(scan, &r, &s, clear_from, margin))
            .map_err(to_py)
    }

    /// Marks map points (N, 2) as obstacles.
    fn mark_points(&mut self, points: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let pts = points2(points)?;
        self.cm.mark_points(&pts);
        Ok(())
    }

    /// Forgets every scan obstacle.
    fn clear_obstacles(&mut self) {
        self.cm.clear_obstacles();
    }

    /// Costs, shape (H, W) uint8 (0 free … 253 inscribed, 254 lethal, 255 unknown), row 0 at the bottom.
    fn costs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u8>>> {
        PyArray1::from_vec(py, self.cm.costs().to_vec()).reshape([self.cm.height, self.cm.width])
    }

    /// Cost at a map point, None outside.
    fn cost_at(&self, x: f64, y: f64) -> Option<u8> {
        self.cm.cost_at(x, y)
    }

    /// The costs as a map: GridMap(costs (H, W) uint8 as `costs()`, resolution, origin).
    fn map<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let costs = self.costs(py)?;
        grid_map(py, costs.into_any(), self.cm.resolution, &self.cm.origin)
    }

    #[getter]
    fn shape(&self) -> (usize, usize) {
        (self.cm.height, self.cm.width)
    }
}

/// A costmap update's robot pose in `map` and sensor pose in `base_link`, checked.
fn located(robot_pose: PoseArg, sensor_pose: Option<PoseArg>) -> PyResult<(Pose2, Pose2)> {
    let sensor = PoseArg::or_identity(sensor_pose, "sensor_pose")?;
    Ok((robot_pose.get("robot_pose")?, sensor))
}

fn points2(points: PyReadonlyArray2<'_, f64>) -> PyResult<Vec<(f64, f64)>> {
    columns(points.shape()[1], 2, "points columns (x, y)")?;
    let a = points.as_array();
    Ok((0..a.nrows()).map(|i| (a[[i, 0]], a[[i, 1]])).collect())
}

fn path_of(path: PyReadonlyArray2<'_, f64>) -> PyResult<Vec<Pose2>> {
    columns(path.shape()[1], 3, "path columns (x, y, θ)")?;
    let a = path.as_array();
    (0..a.nrows())
        .map(|i| pose_of((a[[i, 0]], a[[i, 1]], a[[i, 2]]), "path pose"))
        .collect()
}

/// Plans on a costmap from `start` to `goal` (x, y, θ) with "astar" or "dijkstra".
/// Returns the path, shape (N, 3); ValueError when an end is outside, in lethal or
/// inscribed space, or unreachable. With `goal_tolerance` > 0 (m) a goal in lethal or
/// inscribed space is replaced by the first free cell within that distance: the path then
/// ends short of the goal. `cost_factor` weighs the costmap's cost against distance
/// (global_planner's 3 when None; navfn's 0.8 takes shorter paths nearer obstacles).
#[pyfunction]
#[pyo3(signature = (costmap, start, goal, algorithm="astar", goal_tolerance=0.0, cost_factor=None))]
fn plan<'py>(
    py: Python<'py>,
    costmap: PyRef<'_, PyCostmap>,
    start: PoseArg,
    goal: PoseArg,
    algorithm: &str,
    goal_tolerance: f64,
    cost_factor: Option<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let s = start.get("start")?;
    let g = goal.get("goal")?;
    let algorithm: PlannerAlgorithm = algorithm.parse().map_err(to_py)?;
    let cm = &costmap.cm;
    let plan = py
        .detach(|| {
            let defaults = GlobalPlannerConfig::default();
            GlobalPlanner::new(GlobalPlannerConfig {
                algorithm,
                goal_tolerance,
                cost_factor: cost_factor.unwrap_or(defaults.cost_factor),
                ..defaults
            })?
            .plan(cm, &s, &g)
        })
        .map_err(to_py)?;
    let flat: Vec<f64> = plan
        .poses
        .iter()
        .flat_map(|p| [p.x, p.y, p.theta])
        .collect();
    PyArray1::from_vec(py, flat).reshape([plan.poses.len(), 3])
}

/// True when some pose of `path` (N, 3) lies in lethal/inscribed space or off the costmap.
#[pyfunction]
fn path_blocked(costmap: PyRef<'_, PyCostmap>, path: PyReadonlyArray2<'_, f64>) -> PyResult<bool> {
    Ok(core_path_blocked(&costmap.cm, &path_of(path)?))
}

/// The DWA local planner. `config`: a dict of `DwaConfig` fields.
#[pyclass(module = "egm_py._egm", name = "Dwa")]
pub struct PyDwa {
    dwa: Dwa,
}

#[pymethods]
impl PyDwa {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let cfg: DwaConfig = config::overlay(py, &DwaConfig::default(), config)?;
        Ok(PyDwa {
            dwa: Dwa::new(cfg).map_err(to_py)?,
        })
    }

    /// The full configuration as a dict.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        config::to_dict(py, &self.dwa.config)
    }

    /// One control step: returns (v, w, status) with status "moving", "goal_reached" or
    /// "no_valid_trajectory". `pose` in map, `velocity` = current (v, w), `path` (N, 3) whose
    /// last row is the goal, `scan_points` (M, 2) obstacle points in map.
    #[pyo3(signature = (costmap, pose, velocity, path, scan_points=None))]
    fn step(
        &mut self,
        py: Python<'_>,
        costmap: PyRef<'_, PyCostmap>,
        pose: PoseArg,
        velocity: (f64, f64),
        path: PyReadonlyArray2<'_, f64>,
        scan_points: Option<PyReadonlyArray2<'_, f64>>,
    ) -> PyResult<(f64, f64, &'static str)> {
        let p = pose.get("pose")?;
        let path = path_of(path)?;
        let pts = match scan_points {
            Some(a) => points2(a)?,
            None => Vec::new(),
        };
        let cm = &costmap.cm;
        let dwa = &mut self.dwa;
        let cmd = py
            .detach(|| dwa.step(cm, &p, velocity, &path, &pts))
            .map_err(to_py)?;
        let status = match cmd.status {
            DwaStatus::Moving => "moving",
            DwaStatus::GoalReached => "goal_reached",
            DwaStatus::NoValidTrajectory => "no_valid_trajectory",
        };
        Ok((cmd.v, cmd.w, status))
    }

    /// Overlays `config` (a dict, as for the constructor) on the current configuration
    /// between steps, keeping the goal latch and oscillation memory; a bad value raises
    /// ValueError and changes nothing.
    fn reconfigure(&mut self, py: Python<'_>, config: &Bound<'_, PyAny>) -> PyResult<()> {
        let cfg: DwaConfig = config::overlay(py, &self.dwa.config, Some(config))?;
        self.dwa.reconfigure(cfg).map_err(to_py)
    }

    /// Forgets the goal latch and oscillation memory.
    fn reset(&mut self) {
        self.dwa.reset();
    }

    /// The simulated trajectory of the last chosen command, shape (N, 3), in map.
    fn last_trajectory<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let t = self.dwa.last_trajectory();
        let flat: Vec<f64> = t.iter().flat_map(|p| [p.x, p.y, p.theta]).collect();
        PyArray1::from_vec(py, flat).reshape([t.len(), 3])
    }
}

pub(crate) fn behavior_name(b: RecoveryBehavior) -> &'static str {
    match b {
        RecoveryBehavior::ClearCostmap => "clear_costmap",
        RecoveryBehavior::Rotate => "rotate",
        RecoveryBehavior::BackUp => "back_up",
    }
}

/// The recovery state machine (clear costmap, rotate, back up). `config`: a dict of
/// `RecoveryConfig` fields.
#[pyclass(module = "egm_py._egm", name = "Recovery")]
pub struct PyRecovery {
    rec: Recovery,
}

#[pymethods]
impl PyRecovery {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let cfg: RecoveryConfig = config::overlay(py, &RecoveryConfig::default(), config)?;
        Ok(PyRecovery {
            rec: Recovery::new(cfg).map_err(to_py)?,
        })
    }

    /// One period: `status` is the DWA's ("moving", "goal_reached", "no_valid_trajectory").
    /// Returns (kind, v, w, behavior) with kind "idle" (use the DWA command), "command"
    /// (drive (v, w)), "finished" (replan) or "exhausted" (give the goal up).
    fn update(
        &mut self,
        t: f64,
        pose: PoseArg,
        status: &str,
        mut costmap: PyRefMut<'_, PyCostmap>,
    ) -> PyResult<(&'static str, f64, f64, Option<&'static str>)> {
        let p = pose.get("pose")?;
        let st = match status {
            "moving" => DwaStatus::Moving,
            "goal_reached" => DwaStatus::GoalReached,
            "no_valid_trajectory" => DwaStatus::NoValidTrajectory,
            other => {
                return Err(to_py(EgmError::invalid(
                    "status",
                    other,
                    "expected \"moving\", \"goal_reached\" or \"no_valid_trajectory\"",
                )))
            }
        };
        let out = self.rec.update(t, &p, st, &mut costmap.cm).map_err(to_py)?;
        Ok(match out {
            RecoveryOutput::Idle => ("idle", 0.0, 0.0, None),
            RecoveryOutput::Command { v, w, behavior } => {
                ("command", v, w, Some(behavior_name(behavior)))
            }
            RecoveryOutput::Finished(b) => ("finished", 0.0, 0.0, Some(behavior_name(b))),
            RecoveryOutput::Exhausted => ("exhausted", 0.0, 0.0, None),
        })
    }

    /// Behaviours started so far, in order.
    #[getter]
    fn history(&self) -> Vec<&'static str> {
        self.rec.history.iter().map(|&b| behavior_name(b)).collect()
    }

    /// Starts over for a new goal.
    fn reset(&mut self) {
        self.rec.reset();
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyAmcl>()?;
    m.add_class::<PyCostmap>()?;
    m.add_class::<PyDwa>()?;
    m.add_class::<PyRecovery>()?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(path_blocked, m)?)?;
    m.add_function(wrap_pyfunction!(overlap_ratio, m)?)?;
    Ok(())
}
