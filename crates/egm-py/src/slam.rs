//! Python bindings of the SLAM core: `LaserLog` (a log in memory), `Slam` (the filter),
//! `evaluate_relations`, map and trajectory writers.

use crate::config;
use crate::errors::{array_arg, columns, guard, pose_of, shape_err, to_py};
use crate::geometry::{grid_map, tuple, PoseArg};
use crate::scan::PyLaserScan;
use egm_core::eval::relations_error;
use egm_core::graph::{GraphConfig, GraphSlam};
use egm_core::grid::OccupancyMap;
use egm_core::io::carmen::{self, CarmenOptions, LaserRecord, OdomRecord};
use egm_core::io::held_odometry;
use egm_core::io::time_offset::{self, TimeOffsetConfig};
use egm_core::io::tum::StampedPose;
use egm_core::io::{kitti, map_files, relations, tum};
use egm_core::slam::{Slam, SlamConfig};
use egm_core::{EgmError, LaserScan, Pose2};
use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyIndexError;
use pyo3::prelude::*;
use std::path::PathBuf;

/// Laser scans with the odometry at their times, in acquisition order.
#[pyclass(module = "egm_py._egm")]
pub struct LaserLog {
    records: Vec<LaserRecord>,
    /// How a CARMEN log's range_max was chosen (JSON), for run.json.
    range_max_info: Option<String>,
    /// A CARMEN log's odometry checked against its velocities (JSON), for run.json.
    odometry_info: Option<String>,
}

#[pymethods]
impl LaserLog {
    /// Reads a CARMEN log (`FLASER`, `ROBOTLASER1`, `ODOM`; gzip is detected).
    /// `fov_deg`: the field of view of FLASER scans (which the lines do not record). The
    /// file is streamed; the parsed log may take at most `memory_limit_mib`.
    /// `repair_odometry`: rebuild the odometry when its poses integrated the unsigned
    /// speed (reversals written as forward travel), and give scans that carry held
    /// odometry samples the odometry at their stamp (`odometry_info()` says what was
    /// found and done). Scans that took the odometry at their stamps take it at
    /// `stamp + laser_time_offset` (s); None measures the offset from the log and applies
    /// it when clearly nonzero (`odometry_info()`'s `time_offset`).
    #[staticmethod]
    #[pyo3(signature = (path, range_max=None, fov_deg=180.0, memory_limit_mib=4096.0, repair_odometry=true, laser_time_offset=None))]
    fn read_carmen(
        py: Python<'_>,
        path: PathBuf,
        range_max: Option<f32>,
        fov_deg: f64,
        memory_limit_mib: f64,
        repair_odometry: bool,
        laser_time_offset: Option<f64>,
    ) -> PyResult<Self> {
        let options = CarmenOptions {
            range_max,
            flaser_fov: fov_deg.to_radians(),
            memory_limit_mib,
            repair_odometry,
            laser_time_offset,
        };
        let log = guard("LaserLog.read_carmen", || {
            py.detach(|| carmen::read_carmen(&path, &options))
                .map_err(to_py)
        })?;
        Ok(LaserLog {
            records: log.lasers,
            range_max_info: log
                .range_max_choice
                .and_then(|c| serde_json::to_string(&c).ok()),
            odometry_info: serde_json::to_value(&log.odometry_check)
                .ok()
                .and_then(|mut v| {
                    v["held"] = serde_json::to_value(&log.held_odometry).ok()?;
                    v["time_offset"] = serde_json::to_value(&log.time_offset).ok()?;
                    serde_json::to_string(&v).ok()
                }),
        })
    }

    /// Builds a log from arrays: `stamps` (n), `odom` (n, 3), `ranges` (n, beams) or a
    /// sequence of n 1-D arrays (scans of different lengths). `angle_min`,
    /// `angle_increment`, `range_min` and `range_max` are one number for every scan or n
    /// numbers, one per scan.
    #[staticmethod]
    #[pyo3(signature = (stamps, odom, ranges, angle_min, angle_increment, range_min, range_max, mount=None))]
    #[allow(clippy::too_many_arguments)]
    fn from_arrays(
        stamps: &Bound<'_, PyAny>,
        odom: &Bound<'_, PyAny>,
        ranges: &Bound<'_, PyAny>,
        angle_min: &Bound<'_, PyAny>,
        angle_increment: &Bound<'_, PyAny>,
        range_min: &Bound<'_, PyAny>,
        range_max: &Bound<'_, PyAny>,
        mount: Option<PoseArg>,
    ) -> PyResult<Self> {
        let stamps: PyReadonlyArray1<'_, f64> = array_arg(stamps, "stamps")?;
        let odom: PyReadonlyArray2<'_, f64> = array_arg(odom, "odom")?;
        let n = stamps.len();
        if odom.shape() != [n, 3] {
            return Err(shape_err(
                "odom rows (shape must be (n, 3))",
                n,
                odom.shape()[0],
            ));
        }
        let rows = scan_rows(ranges, n)?;
        let amin = per_scan(angle_min, n, "angle_min")?;
        let ainc = per_scan(angle_increment, n, "angle_increment")?;
        let rmin = per_scan(range_min, n, "range_min")?;
        let rmax = per_scan(range_max, n, "range_max")?;
        let mount = PoseArg::or_identity(mount, "mount")?;
        let (st, od) = (stamps.as_array(), odom.as_array());
        let mut records = Vec::with_capacity(n);
        for (i, ranges) in rows.into_iter().enumerate() {
            let scan = LaserScan {
                stamp: st[i],
                angle_min: amin[i],
                angle_increment: ainc[i],
                range_min: rmin[i],
                range_max: rmax[i],
                ranges,
            };
            scan.validate().map_err(|e| match e {
                EgmError::InvalidValue {
                    field,
                    value,
                    reason,
                } => to_py(EgmError::invalid(
                    format!("scan {i} {field}"),
                    value,
                    reason,
                )),
                e => to_py(e),
            })?;
            records.push(LaserRecord {
                scan,
                odom: pose_of((od[[i, 0]], od[[i, 1]], od[[i, 2]]), "odom")?,
                laser_mount: mount,
            });
        }
        Ok(LaserLog {
            records,
            range_max_info: None,
            odometry_info: None,
        })
    }

    /// A bag's odometry messages, `stamps` (m) and `poses` (m, 3), against the poses its
    /// scans carry: when the scans carry held samples of it (each the latest message
    /// before the scan) and both streams' stamps run forward, every scan within the
    /// odometry's span takes it interpolated at the scan's stamp, as tf does, and then at
    /// `stamp + laser_time_offset` (s; None measures the offset from the scans and applies
    /// it when clearly nonzero). Returns what was found as JSON (moving_scans, held_scans,
    /// stamps_ordered, scans_interpolated, time_offset), kept as `odometry_info()`'s `held`
    /// and `time_offset`.
    #[pyo3(signature = (stamps, poses, laser_time_offset=None))]
    fn interpolate_held_odometry(
        &mut self,
        stamps: &Bound<'_, PyAny>,
        poses: &Bound<'_, PyAny>,
        laser_time_offset: Option<f64>,
    ) -> PyResult<String> {
        let stamps: PyReadonlyArray1<'_, f64> = array_arg(stamps, "stamps")?;
        let poses: PyReadonlyArray2<'_, f64> = array_arg(poses, "poses")?;
        let m = stamps.len();
        if poses.shape() != [m, 3] {
            return Err(shape_err(
                "odometry poses (shape must be (m, 3))",
                m,
                poses.shape()[0],
            ));
        }
        let (st, po) = (stamps.as_array(), poses.as_array());
        let mut odometry = Vec::with_capacity(m);
        for i in 0..m {
            if !st[i].is_finite() {
                return Err(to_py(EgmError::invalid(
                    format!("odometry stamp {i}"),
                    st[i],
                    "must be finite",
                )));
            }
            odometry.push(OdomRecord {
                stamp: st[i],
                pose: pose_of((po[[i, 0]], po[[i, 1]], po[[i, 2]]), "odometry pose")?,
                tv: 0.0,
                rv: 0.0,
            });
        }
        if let Some(t) = laser_time_offset {
            time_offset::check_given(t).map_err(to_py)?;
        }
        let found = held_odometry::check_and_interpolate(&odometry, &mut self.records);
        let offset = (found.scans_interpolated > 0).then(|| {
            time_offset::measure_and_apply(
                &odometry,
                &mut self.records,
                laser_time_offset,
                &TimeOffsetConfig::default(),
            )
        });
        let mut held = serde_json::to_value(&found)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        let offset = serde_json::to_value(&offset)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        self.odometry_info =
            Some(serde_json::json!({ "held": held.clone(), "time_offset": offset }).to_string());
        held["time_offset"] = offset;
        Ok(held.to_string())
    }

    fn __len__(&self) -> usize {
        self.records.len()
    }

    /// How a CARMEN log's `range_max` was chosen, as JSON (value, source: given /
    /// saturation / above_largest, scans_at_value, scans, readings_above); None for logs
    /// whose scans declare it.
    fn range_max_info(&self) -> Option<String> {
        self.range_max_info.clone()
    }

    /// A CARMEN log's ODOM poses checked against their velocities, as JSON
    /// (forward_intervals, forward_contradicting, reversing_intervals,
    /// reversing_contradicting, repaired, scans_rebuilt), and `held`: whether its scans
    /// carried held odometry samples (moving_scans, held_scans, stamps_ordered,
    /// scans_interpolated); None for other logs.
    fn odometry_info(&self) -> Option<String> {
        self.odometry_info.clone()
    }

    /// Scan stamps (s), shape (n,).
    #[getter]
    fn stamps<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.records.iter().map(|r| r.scan.stamp))
    }

    /// Odometry poses (x, y, θ) at the scans, shape (n, 3).
    #[getter]
    fn odom<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let flat: Vec<f64> = self
            .records
            .iter()
            .flat_map(|r| [r.odom.x, r.odom.y, r.odom.theta])
            .collect();
        PyArray1::from_vec(py, flat).reshape([self.records.len(), 3])
    }

    /// Scan `i` (its odometry is `odom[i]`).
    fn scan(&self, i: usize) -> PyResult<PyLaserScan> {
        let r = self.records.get(i).ok_or_else(|| {
            PyIndexError::new_err(format!(
                "scan index {i} out of range (log has {})",
                self.records.len()
            ))
        })?;
        Ok(PyLaserScan {
            scan: r.scan.clone(),
        })
    }
}

/// The ranges of `n` scans: an (n, beams) float32 array or a sequence of n 1-D arrays.
fn scan_rows(ranges: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<Vec<f32>>> {
    if let Ok(a) = ranges.extract::<PyReadonlyArray2<'_, f32>>() {
        if a.shape()[0] != n {
            return Err(shape_err("ranges rows", n, a.shape()[0]));
        }
        return Ok(a
            .as_array()
            .rows()
            .into_iter()
            .map(|r| r.to_vec())
            .collect());
    }
    let items: Vec<Bound<'_, PyAny>> = ranges.try_iter()?.collect::<PyResult<_>>()?;
    if items.len() != n {
        return Err(shape_err("ranges rows", n, items.len()));
    }
    items
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let a: PyReadonlyArray1<'_, f32> = array_arg(r, &format!("ranges[{i}]"))?;
            Ok(a.as_array().to_vec())
        })
        .collect()
}

/// One number for every scan, or `n` numbers (one per scan).
fn per_scan(v: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<Vec<f32>> {
    // A number is one value for every scan; anything with a length holds one per scan (a
    // one-element array too: taking it as a number is deprecated in numpy).
    if v.len().is_err() {
        if let Ok(x) = v.extract::<f32>() {
            return Ok(vec![x; n]);
        }
    }
    let list: Vec<f32> = v.extract().map_err(|_| {
        to_py(EgmError::invalid(
            what,
            v.get_type().to_string(),
            "must be a number or one number per scan",
        ))
    })?;
    if list.len() != n {
        return Err(shape_err(what, n, list.len()));
    }
    Ok(list)
}

type CountsTuple<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray2<f32>>,
    f64,
    (f64, f64, f64),
);

/// The back end behind a `Slam` object: the particle filter or the pose graph.
enum Backend {
    Rbpf(Box<Slam>),
    Graph(Box<GraphSlam>),
}

impl Backend {
    fn process(&mut self, odom: Pose2, scan: &LaserScan, mount: &Pose2) -> egm_core::Result<bool> {
        match self {
            Backend::Rbpf(s) => s.process(odom, scan, mount),
            Backend::Graph(g) => g.process(odom, scan, mount),
        }
    }

    /// Brings the estimate up to date before it is read (the graph's final optimisation).
    fn finish(&mut self) -> egm_core::Result<()> {
        match self {
            Backend::Rbpf(_) => Ok(()),
            Backend::Graph(g) => g.finish(),
        }
    }

    /// What the back end noticed about its inputs (stamps, odometry jumps).
    fn input_report(&self) -> egm_core::slam::InputReport {
        match self {
            Backend::Rbpf(s) => s.input_report().clone(),
            Backend::Graph(g) => g.input_report().clone(),
        }
    }

    fn map(&self) -> OccupancyMap {
        match self {
            Backend::Rbpf(s) => s.map(),
            Backend::Graph(g) => g.map(),
        }
    }

    fn map_counts(&self) -> (OccupancyMap, OccupancyMap) {
        match self {
            Backend::Rbpf(s) => s.map_counts(),
            Backend::Graph(g) => g.map_counts(),
        }
    }

    fn trajectory(&self) -> Vec<StampedPose> {
        match self {
            Backend::Rbpf(s) => s.trajectory(),
            Backend::Graph(g) => g.trajectory(),
        }
    }

    fn best_pose(&self) -> Pose2 {
        match self {
            Backend::Rbpf(s) => s.best_pose(),
            Backend::Graph(g) => g.current_pose(),
        }
    }
}

fn json_err(e: serde_json::Error) -> PyErr {
    pyo3::exceptions::PyRuntimeError::new_err(e.to_string())
}

/// SLAM: the RBPF (GMapping / Enhanced GMapping, presets "gm", "egm") or the graph back
/// end (preset "graph"), behind the same methods.
#[pyclass(module = "egm_py._egm", name = "Slam")]
pub struct PySlam {
    slam: Backend,
}

#[pymethods]
impl PySlam {
    /// `preset`: "egm" or "gm" (the filter) or "graph" (the pose graph); `config`: a dict
    /// of the back end's config fields laid over the preset (nested dicts merge key by
    /// key). `particles` and `seed` set the filter's; the graph back end is deterministic
    /// and has no particles, so it does not use them.
    #[new]
    #[pyo3(signature = (preset="egm", config=None, particles=None, seed=None))]
    fn new(
        py: Python<'_>,
        preset: &str,
        config: Option<&Bound<'_, PyAny>>,
        particles: Option<i64>,
        seed: Option<u64>,
    ) -> PyResult<Self> {
        if let Some(n) = particles {
            if n <= 0 {
                return Err(to_py(EgmError::invalid("particles", n, "must be >= 1")));
            }
        }
        if GraphConfig::is_preset(preset) {
            let mut cfg = GraphConfig::preset(preset).map_err(to_py)?;
            cfg = config::overlay(py, &cfg, config)?;
            cfg.validate().map_err(to_py)?;
            return Ok(PySlam {
                slam: Backend::Graph(Box::new(GraphSlam::new(cfg).map_err(to_py)?)),
            });
        }
        let mut cfg = SlamConfig::preset(preset).map_err(to_py)?;
        cfg = config::overlay(py, &cfg, config)?;
        cfg.validate().map_err(to_py)?;
        if let Some(n) = particles {
            cfg.particles = n as usize;
        }
        if let Some(s) = seed {
            cfg.seed = s;
        }
        Ok(PySlam {
            slam: Backend::Rbpf(Box::new(Slam::new(cfg).map_err(to_py)?)),
        })
    }

    /// "rbpf" or "graph".
    #[getter]
    fn backend(&self) -> &'static str {
        match self.slam {
            Backend::Rbpf(_) => "rbpf",
            Backend::Graph(_) => "graph",
        }
    }

    /// The full configuration as a dict.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.slam {
            Backend::Rbpf(s) => config::to_dict(py, s.config()),
            Backend::Graph(g) => config::to_dict(py, g.config()),
        }
    }

    /// Feeds one scan (laser frame). `odom` = the robot's odometry pose; `mount` = the
    /// laser in base_link. Returns True when the filter updated on this scan (the graph:
    /// when the scan became a node).
    #[pyo3(signature = (odom, scan, mount=None))]
    fn update(
        &mut self,
        py: Python<'_>,
        odom: PoseArg,
        scan: PyRef<'_, PyLaserScan>,
        mount: Option<PoseArg>,
    ) -> PyResult<bool> {
        let odom = odom.get("odom")?;
        let mount = PoseArg::or_identity(mount, "mount")?;
        let (slam, scan) = (&mut self.slam, scan.valid()?);
        guard("Slam.update", || {
            py.detach(|| slam.process(odom, scan, &mount))
                .map_err(to_py)
        })
    }

    /// Processes scans `start..end` of a log (GIL released). Returns the updates done.
    #[pyo3(signature = (log, start=0, end=None))]
    fn process_log(
        &mut self,
        py: Python<'_>,
        log: &LaserLog,
        start: usize,
        end: Option<usize>,
    ) -> PyResult<usize> {
        let end = end.unwrap_or(log.records.len()).min(log.records.len());
        let slam = &mut self.slam;
        let recs = &log.records[start.min(end)..end];
        guard("Slam.process_log", || {
            py.detach(|| {
                let mut n = 0;
                for r in recs {
                    n += slam.process(r.odom, &r.scan, &r.laser_mount)? as usize;
                }
                Ok(n)
            })
            .map_err(to_py)
        })
    }

    /// What the filter noticed about its inputs, as JSON: stamps that ran backwards or
    /// repeated, scans skipped for an implausible odometry jump (with their index), beams
    /// left out by the map's memory bound.
    fn input_report_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.slam.input_report())
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
    }

    /// Brings the estimate up to date: the graph's last optimisation (the readers of the
    /// map and trajectory call it too); nothing for the filter.
    fn finish(&mut self, py: Python<'_>) -> PyResult<()> {
        let slam = &mut self.slam;
        py.detach(|| slam.finish()).map_err(to_py)
    }

    /// The current pose (x, y, θ): the best particle's, or the newest scan's in the graph.
    #[getter]
    fn best_pose(&self) -> (f64, f64, f64) {
        tuple(&self.slam.best_pose())
    }

    /// Particles as an (N, 4) array: x, y, θ, normalised weight (the graph: its one pose,
    /// weight 1).
    #[getter]
    fn particles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        match &self.slam {
            Backend::Rbpf(s) => {
                let w = s.weights();
                let flat: Vec<f64> = s
                    .particles()
                    .iter()
                    .zip(w)
                    .flat_map(|(p, &w)| [p.pose.x, p.pose.y, p.pose.theta, w])
                    .collect();
                PyArray1::from_vec(py, flat).reshape([w.len(), 4])
            }
            Backend::Graph(g) => {
                let p = g.current_pose();
                PyArray1::from_vec(py, vec![p.x, p.y, p.theta, 1.0]).reshape([1, 4])
            }
        }
    }

    /// The map: GridMap(grid (H, W) float32: 1 occupied, 0 free, -1 unknown, row 0 at the
    /// bottom; resolution; origin (x, y, θ)) — the filter's best particle's, or the graph's
    /// scans at their optimised poses. `map_counts()` has the counts.
    fn map<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let slam = &mut self.slam;
        let m = py
            .detach(|| slam.finish().map(|_| slam.map()))
            .map_err(to_py)?;
        let arr = PyArray1::from_vec(py, m.data).reshape([m.height, m.width])?;
        grid_map(py, arr.into_any(), m.resolution, &m.origin)
    }

    /// The raw counts behind `map()`: (hits (H, W) float32, visits (H, W) float32,
    /// resolution, origin). A cell's reflection probability is hits / visits; `map()`
    /// marks it occupied above the config's `map_occupied_threshold`.
    fn map_counts<'py>(&mut self, py: Python<'py>) -> PyResult<CountsTuple<'py>> {
        let slam = &mut self.slam;
        let (hits, visits) = py
            .detach(|| slam.finish().map(|_| slam.map_counts()))
            .map_err(to_py)?;
        let (h, w) = (hits.height, hits.width);
        let o = (hits.origin.x, hits.origin.y, hits.origin.theta);
        Ok((
            PyArray1::from_vec(py, hits.data).reshape([h, w])?,
            PyArray1::from_vec(py, visits.data).reshape([h, w])?,
            hits.resolution,
            o,
        ))
    }

    /// Writes map.yaml + map.pgm (map_server) and, if given, a PNG.
    #[pyo3(signature = (yaml_path, png_path=None))]
    fn save_map(
        &mut self,
        py: Python<'_>,
        yaml_path: PathBuf,
        png_path: Option<PathBuf>,
    ) -> PyResult<()> {
        let slam = &mut self.slam;
        py.detach(|| {
            slam.finish()?;
            let m = slam.map();
            map_files::write_map(&m, &yaml_path)?;
            if let Some(p) = &png_path {
                map_files::write_png(&m, p)?;
            }
            Ok(())
        })
        .map_err(to_py)
    }

    /// The pose of every scan so far, shape (n, 4): stamp, x, y, θ.
    fn trajectory<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let slam = &mut self.slam;
        let t = py
            .detach(|| slam.finish().map(|_| slam.trajectory()))
            .map_err(to_py)?;
        let flat: Vec<f64> = t
            .iter()
            .flat_map(|p| [p.stamp, p.pose.x, p.pose.y, p.pose.theta])
            .collect();
        PyArray1::from_vec(py, flat).reshape([t.len(), 4])
    }

    fn save_trajectory(&mut self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let slam = &mut self.slam;
        py.detach(|| {
            slam.finish()?;
            tum::write_tum(&path, &slam.trajectory())
        })
        .map_err(to_py)
    }

    /// Per-update statistics as JSON: the filter's updates (N_eff, resampling, scores,
    /// timing), or the graph's optimisations (iterations, costs, rejected closures, time).
    fn stats_json(&self) -> PyResult<String> {
        match &self.slam {
            Backend::Rbpf(s) => serde_json::to_string(s.stats()),
            Backend::Graph(g) => serde_json::to_string(g.optimisation_reports()),
        }
        .map_err(json_err)
    }

    /// Totals of the run as JSON: for the filter its updates and resamplings; for the
    /// graph its nodes, submaps, edges, closures searched / found / rejected and times.
    fn summary_json(&self) -> PyResult<String> {
        match &self.slam {
            Backend::Rbpf(s) => {
                let st = s.stats();
                serde_json::to_string(&serde_json::json!({
                    "backend": "rbpf",
                    "updates": st.len(),
                    "resamples": st.iter().filter(|u| u.resampled).count(),
                    "loop_closures": st
                        .iter()
                        .filter(|u| u.loop_closure.is_some_and(|c| c.moved))
                        .count(),
                }))
            }
            Backend::Graph(g) => {
                let mut v = serde_json::to_value(g.stats()).map_err(json_err)?;
                v["backend"] = "graph".into();
                serde_json::to_string(&v)
            }
        }
        .map_err(json_err)
    }

    /// The filter: (tiles alive across particles, their bytes); the graph: (submaps,
    /// bytes of their grids).
    fn map_memory(&self) -> (usize, usize) {
        match &self.slam {
            Backend::Rbpf(s) => s.map_memory(),
            Backend::Graph(g) => g.map_memory(),
        }
    }

    #[getter]
    fn scans_processed(&self) -> usize {
        match &self.slam {
            Backend::Rbpf(s) => s.scans_processed(),
            Backend::Graph(g) => g.scans_processed(),
        }
    }
}

/// An (N, 4) array (stamp, x, y, θ) as stamped poses.
fn stamped_poses(arr: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<tum::StampedPose>> {
    columns(arr.shape()[1], 4, "trajectory columns (stamp, x, y, θ)")?;
    let a = arr.as_array();
    Ok((0..a.nrows())
        .map(|i| tum::StampedPose {
            stamp: a[[i, 0]],
            pose: Pose2::new(a[[i, 1]], a[[i, 2]], a[[i, 3]]),
        })
        .collect())
}

/// Scores a trajectory (n, 4: stamp, x, y, θ) or a TUM file against a relations file.
#[pyfunction]
fn evaluate_relations(
    py: Python<'_>,
    trajectory: &Bound<'_, PyAny>,
    relations_path: PathBuf,
) -> PyResult<String> {
    let traj: Vec<tum::StampedPose> = if let Ok(path) = trajectory.extract::<PathBuf>() {
        tum::read_tum(&path).map_err(to_py)?
    } else {
        stamped_poses(&trajectory.extract()?)?
    };
    guard("evaluate_relations", || {
        py.detach(|| {
            let rels = relations::read_relations(&relations_path)?;
            relations_error(&traj, &rels)
        })
        .map_err(to_py)
    })
    .and_then(|r| {
        serde_json::to_string(&r)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
    })
}

/// The built-in synthetic world's drive: (log, truth (n, 4): stamp, x, y, θ).
#[pyfunction]
#[pyo3(signature = (seed=0))]
fn synthetic_drive<'py>(
    py: Python<'py>,
    seed: u64,
) -> PyResult<(LaserLog, Bound<'py, PyArray2<f64>>)> {
    let d = egm_core::synthetic::drive(seed);
    let truth: Vec<f64> = d
        .truth
        .iter()
        .zip(&d.scans)
        .flat_map(|(p, s)| [s.stamp, p.x, p.y, p.theta])
        .collect();
    let records = d
        .odom
        .into_iter()
        .zip(d.scans)
        .map(|(odom, scan)| LaserRecord {
            scan,
            odom,
            laser_mount: Pose2::IDENTITY,
        })
        .collect();
    let n = truth.len() / 4;
    Ok((
        LaserLog {
            records,
            range_max_info: None,
            odometry_info: None,
        },
        PyArray1::from_vec(py, truth).reshape([n, 4])?,
    ))
}

/// Writes a TUM trajectory file from an (N, 4) array: stamp, x, y, θ.
#[pyfunction]
fn write_tum(path: PathBuf, trajectory: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
    let traj = stamped_poses(&trajectory)?;
    tum::write_tum(&path, &traj).map_err(to_py)
}

/// Writes a KITTI pose file (12 numbers per line, [R | t] of the pose lifted to 3D).
/// `poses`: (N, 3) x, y, θ or (N, 4) stamp, x, y, θ (KITTI files carry no stamps, so the
/// stamp column is dropped).
#[pyfunction]
fn write_kitti(path: PathBuf, poses: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
    let cols = poses.shape()[1];
    if cols != 3 && cols != 4 {
        return Err(to_py(EgmError::ShapeMismatch {
            what: "poses columns ((x, y, θ) or (stamp, x, y, θ))".into(),
            expected: 3,
            got: cols,
        }));
    }
    let a = poses.as_array();
    let off = cols - 3;
    let list = (0..a.nrows())
        .map(|i| {
            let t = (a[[i, off]], a[[i, off + 1]], a[[i, off + 2]]);
            pose_of(t, &format!("poses row {i}"))
        })
        .collect::<PyResult<Vec<Pose2>>>()?;
    kitti::write_kitti(&path, &list).map_err(to_py)
}

/// Reads a KITTI pose file of planar poses: (N, 3) x, y, θ.
#[pyfunction]
fn read_kitti(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let poses = py.detach(|| kitti::read_kitti(&path)).map_err(to_py)?;
    let flat: Vec<f64> = poses.iter().flat_map(|p| [p.x, p.y, p.theta]).collect();
    PyArray1::from_vec(py, flat).reshape([poses.len(), 3])
}

/// Reads a map_server map (YAML + PGM), as `Slam.save_map` writes it: GridMap(grid (H, W)
/// float32 with 1 occupied / 0 free / -1 unknown, row 0 at the bottom; resolution; origin).
#[pyfunction]
fn read_map(py: Python<'_>, yaml_path: PathBuf) -> PyResult<Bound<'_, PyAny>> {
    let m = py
        .detach(|| map_files::read_map(&yaml_path))
        .map_err(to_py)?;
    let arr = PyArray1::from_vec(py, m.data).reshape([m.height, m.width])?;
    grid_map(py, arr.into_any(), m.resolution, &m.origin)
}

/// Writes a map as map_server files (YAML + PGM beside it, as `Slam.save_map` writes):
/// `grid` (H, W) of probabilities in [0, 1] or -1 (unknown), row 0 at the bottom;
/// `resolution`; `origin` (x, y, θ) of cell (0, 0)'s outer corner. `read_map` reads it back.
#[pyfunction]
#[pyo3(signature = (yaml_path, grid, resolution, origin=None))]
fn write_map(
    py: Python<'_>,
    yaml_path: PathBuf,
    grid: &Bound<'_, PyAny>,
    resolution: f64,
    origin: Option<PoseArg>,
) -> PyResult<()> {
    let m = crate::nav::map_of(grid, resolution, origin)?;
    py.detach(|| map_files::write_map(&m, &yaml_path))
        .map_err(to_py)
}

/// Names of the built-in SLAM presets (the filter's and the graph's).
#[pyfunction]
fn slam_presets() -> Vec<&'static str> {
    let mut names = SlamConfig::preset_names();
    names.extend(GraphConfig::preset_names());
    names
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<LaserLog>()?;
    m.add_class::<PySlam>()?;
    m.add_function(wrap_pyfunction!(evaluate_relations, m)?)?;
    m.add_function(wrap_pyfunction!(slam_presets, m)?)?;
    m.add_function(wrap_pyfunction!(read_map, m)?)?;
    m.add_function(wrap_pyfunction!(write_map, m)?)?;
    m.add_function(wrap_pyfunction!(synthetic_drive, m)?)?;
    m.add_function(wrap_pyfunction!(write_tum, m)?)?;
    m.add_function(wrap_pyfunction!(write_kitti, m)?)?;
    m.add_function(wrap_pyfunction!(read_kitti, m)?)?;
    Ok(())
}
