//! Python bindings of the fusion layer: `project_cloud`, `filter_scan` and `ScanMerger`.
//! Clouds in as numpy (zero-copy for C-contiguous float32/float64 arrays), scans as
//! `LaserScan`; configs are plain dicts with the Rust field names; heavy work runs with the
//! GIL released.

use crate::config::dict_json;
use crate::errors::to_py;
use crate::geometry::{PoseArg, PyPose2};
use crate::scan::PyLaserScan;
use egm_core::fusion::{
    CloudProjector, CloudScalar, FilterChain, FilterConfig, GarbageReason, InputVerdict,
    MergerConfig, NoMotion, OdometryBuffer, ProjectionConfig, ScanFilter, ScanHeader, ScanMerger,
    SensorConfig, SensorKind, SensorState,
};
use egm_core::geometry::Pose3;
use egm_core::EgmError;
use numpy::{PyReadonlyArray2, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::Mutex;

fn projection_config(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>) -> PyResult<ProjectionConfig> {
    match dict_json(py, obj)? {
        None => Ok(ProjectionConfig::default()),
        Some(j) => serde_json::from_str(&j)
            .map_err(|e| to_py(EgmError::invalid("projection config", &j, e.to_string()))),
    }
}

fn filter_configs(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<FilterConfig>> {
    match dict_json(py, obj)? {
        None => Ok(Vec::new()),
        Some(j) => FilterConfig::list_from_json(&j).map_err(to_py),
    }
}

/// A mounting pose from `(x, y, yaw)`, `(x, y, z, roll, pitch, yaw)` or a dict with those
/// keys (missing ones are 0). Finiteness is checked by the Rust side, naming the field.
pub(crate) fn mount_of(obj: &Bound<'_, PyAny>) -> PyResult<Pose3> {
    if let Ok(p) = obj.cast::<PyPose2>() {
        let p = p.get().p;
        return Ok(Pose3 {
            x: p.x,
            y: p.y,
            yaw: p.theta,
            ..Pose3::default()
        });
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut p = Pose3::default();
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let val: f64 = v.extract()?;
            match key.as_str() {
                "x" => p.x = val,
                "y" => p.y = val,
                "z" => p.z = val,
                "roll" => p.roll = val,
                "pitch" => p.pitch = val,
                "yaw" | "theta" => p.yaw = val,
                _ => {
                    return Err(to_py(EgmError::invalid(
                        "mount",
                        key,
                        "unknown key (x, y, z, roll, pitch, yaw)",
                    )))
                }
            }
        }
        return Ok(p);
    }
    let v: Vec<f64> = obj.extract().map_err(|_| {
        to_py(EgmError::invalid(
            "mount",
            obj.repr().map(|r| r.to_string()).unwrap_or_default(),
            "expected (x, y, yaw), (x, y, z, roll, pitch, yaw) or a dict",
        ))
    })?;
    match v.as_slice() {
        [x, y, yaw] => Ok(Pose3 {
            x: *x,
            y: *y,
            yaw: *yaw,
            ..Pose3::default()
        }),
        [x, y, z, roll, pitch, yaw] => Ok(Pose3 {
            x: *x,
            y: *y,
            z: *z,
            roll: *roll,
            pitch: *pitch,
            yaw: *yaw,
        }),
        _ => Err(to_py(EgmError::ShapeMismatch {
            what: "mount (3 values x, y, yaw or 6 values x, y, z, roll, pitch, yaw)".into(),
            expected: 6,
            got: v.len(),
        })),
    }
}

/// An (n, 3) point array, float32 or float64 (anything else is converted to float64).
pub(crate) enum Points<'py> {
    F32(PyReadonlyArray2<'py, f32>),
    F64(PyReadonlyArray2<'py, f64>),
}

pub(crate) fn points_of<'py>(py: Python<'py>, obj: &Bound<'py, PyAny>) -> PyResult<Points<'py>> {
    let np = py.import("numpy")?;
    let arr = if obj.cast::<PyUntypedArray>().is_ok() {
        obj.clone()
    } else {
        np.call_method1("asarray", (obj, "float64"))?
    };
    let untyped = arr.cast::<PyUntypedArray>()?;
    if untyped.ndim() != 2 {
        return Err(to_py(EgmError::ShapeMismatch {
            what: "points: array dimensions (an (n, 3) array)".into(),
            expected: 2,
            got: untyped.ndim(),
        }));
    }
    let cols = untyped.shape()[1];
    if cols != 3 {
        return Err(to_py(EgmError::ShapeMismatch {
            what: "points: columns (x, y, z)".into(),
            expected: 3,
            got: cols,
        }));
    }
    if let Ok(a) = arr.extract::<PyReadonlyArray2<'py, f32>>() {
        return Ok(Points::F32(a));
    }
    if let Ok(a) = arr.extract::<PyReadonlyArray2<'py, f64>>() {
        return Ok(Points::F64(a));
    }
    let a = np.call_method1("asarray", (arr, "float64"))?;
    Ok(Points::F64(a.extract()?))
}

/// Runs `f` on the points as `&[[T; 3]]` (zero-copy when C-contiguous), GIL released.
fn with_points<R: Send>(
    py: Python<'_>,
    pts: &Points<'_>,
    f32_fn: impl FnOnce(&[[f32; 3]]) -> R + Send,
    f64_fn: impl FnOnce(&[[f64; 3]]) -> R + Send,
) -> R {
    fn view<T: CloudScalar + numpy::Element + Copy>(a: &PyReadonlyArray2<'_, T>) -> Vec<[T; 3]> {
        a.as_array()
            .rows()
            .into_iter()
            .map(|r| [r[0], r[1], r[2]])
            .collect()
    }
    match pts {
        Points::F32(a) => match a.as_slice() {
            Ok(s) => py.detach(|| f32_fn(s.as_chunks::<3>().0)),
            Err(_) => {
                let v = view(a);
                py.detach(|| f32_fn(&v))
            }
        },
        Points::F64(a) => match a.as_slice() {
            Ok(s) => py.detach(|| f64_fn(s.as_chunks::<3>().0)),
            Err(_) => {
                let v = view(a);
                py.detach(|| f64_fn(&v))
            }
        },
    }
}

/// Projects an (n, 3) cloud in its sensor frame to a LaserScan in base_link.
/// `mount`: (x, y, yaw), (x, y, z, roll, pitch, yaw) or a dict; `config`: the ROS
/// pointcloud_to_laserscan parameters (min_height, max_height, angle_min, angle_max,
/// angle_increment, range_min, range_max, use_inf, inf_epsilon) plus unseen_nan.
/// Returns the LaserScan.
#[pyfunction]
#[pyo3(signature = (points, mount, config=None, stamp=0.0))]
fn project_cloud<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    mount: &Bound<'py, PyAny>,
    config: Option<&Bound<'py, PyAny>>,
    stamp: f64,
) -> PyResult<PyLaserScan> {
    let cfg = projection_config(py, config)?;
    let mount = mount_of(mount)?;
    let mut proj = CloudProjector::new(cfg, mount).map_err(to_py)?;
    let pts = points_of(py, points)?;
    let mut p2 = proj.clone();
    let scan = with_points(
        py,
        &pts,
        |p| proj.project(p, stamp),
        |p| p2.project(p, stamp),
    );
    Ok(PyLaserScan { scan })
}

/// Applies a filter chain (list of dicts, e.g. `[{"type": "median", "half_window": 2}]`)
/// to a scan; returns the filtered scan (a new LaserScan).
#[pyfunction]
fn filter_scan(
    py: Python<'_>,
    scan: PyRef<'_, PyLaserScan>,
    filters: &Bound<'_, PyAny>,
) -> PyResult<PyLaserScan> {
    let mut chain =
        FilterChain::from_configs(&filter_configs(py, Some(filters))?).map_err(to_py)?;
    let mut scan = scan.valid()?.clone();
    chain.apply(&mut scan);
    Ok(PyLaserScan { scan })
}

fn verdict_str(v: &InputVerdict) -> String {
    match v {
        InputVerdict::Accepted => "accepted".into(),
        InputVerdict::OutOfOrder => "out_of_order".into(),
        InputVerdict::Garbage(r) => format!("garbage: {r}"),
    }
}

struct Inner {
    merger: ScanMerger,
    odom: OdometryBuffer,
}

/// The fault-tolerant 360° merger. Register sensors once, hand in their data as it
/// comes, call `merge(now)` at the output rate; `status()` says who is in and why not.
#[pyclass(module = "egm_py._egm", name = "ScanMerger")]
pub struct PyScanMerger {
    inner: Mutex<Inner>,
}

impl PyScanMerger {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, Inner>> {
        self.inner
            .lock()
            .map_err(|_| pyo3::exceptions::PyRuntimeError::new_err("ScanMerger poisoned"))
    }
}

#[pymethods]
impl PyScanMerger {
    /// `config`: dict of MergerConfig fields (angle_min, angle_increment, range_min,
    /// range_max, use_inf, inf_epsilon, uncovered_no_return, short_no_return_inf,
    /// future_tolerance).
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let cfg: MergerConfig = match dict_json(py, config)? {
            None => MergerConfig::default(),
            Some(j) => serde_json::from_str(&j)
                .map_err(|e| to_py(EgmError::invalid("merger config", &j, e.to_string())))?,
        };
        let merger = ScanMerger::new(cfg).map_err(to_py)?;
        let odom = OdometryBuffer::new(2000, 0.2).map_err(to_py)?;
        Ok(PyScanMerger {
            inner: Mutex::new(Inner { merger, odom }),
        })
    }

    /// Registers a 2D LiDAR mounted at `mount` in base_link.
    #[pyo3(signature = (id, mount, timeout=0.5, expected_beams=None, filters=None))]
    fn add_laser_sensor(
        &self,
        py: Python<'_>,
        id: String,
        mount: &Bound<'_, PyAny>,
        timeout: f64,
        expected_beams: Option<usize>,
        filters: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let cfg = SensorConfig {
            id,
            kind: SensorKind::Laser,
            mount: mount_of(mount)?,
            timeout,
            expected_size: expected_beams,
            filters: filter_configs(py, filters)?,
        };
        self.lock()?.merger.add_sensor(cfg).map_err(to_py)
    }

    /// Registers a point-cloud sensor (RGB-D camera): `projection` is the dict of
    /// `project_cloud`'s config.
    #[pyo3(signature = (id, mount, projection=None, timeout=0.5, expected_points=None, filters=None))]
    #[allow(clippy::too_many_arguments)]
    fn add_cloud_sensor(
        &self,
        py: Python<'_>,
        id: String,
        mount: &Bound<'_, PyAny>,
        projection: Option<&Bound<'_, PyAny>>,
        timeout: f64,
        expected_points: Option<usize>,
        filters: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let cfg = SensorConfig {
            id,
            kind: SensorKind::Cloud(projection_config(py, projection)?),
            mount: mount_of(mount)?,
            timeout,
            expected_size: expected_points,
            filters: filter_configs(py, filters)?,
        };
        self.lock()?.merger.add_sensor(cfg).map_err(to_py)
    }

    /// Hands in a LiDAR scan (sensor frame). Returns "accepted", "out_of_order" or
    /// "garbage: <reason>".
    fn add_scan(&self, id: &str, scan: PyRef<'_, PyLaserScan>) -> PyResult<String> {
        let s = &scan.scan;
        let header = ScanHeader {
            stamp: s.stamp,
            angle_min: s.angle_min,
            angle_increment: s.angle_increment,
            range_min: s.range_min,
            range_max: s.range_max,
        };
        let v = self
            .lock()?
            .merger
            .add_ranges(id, header, &s.ranges)
            .map_err(to_py)?;
        Ok(verdict_str(&v))
    }

    /// Hands in an (n, 3) cloud (sensor frame); projected and filtered with the GIL released.
    fn add_cloud(
        &self,
        py: Python<'_>,
        id: &str,
        points: &Bound<'_, PyAny>,
        stamp: f64,
    ) -> PyResult<String> {
        let pts = points_of(py, points)?;
        let inner = &self.inner;
        let poisoned = || EgmError::invalid("ScanMerger", "lock", "poisoned by an earlier panic");
        let run32 = |p: &[[f32; 3]]| -> Result<InputVerdict, EgmError> {
            inner
                .lock()
                .map_err(|_| poisoned())?
                .merger
                .add_cloud(id, p, stamp)
        };
        let run64 = |p: &[[f64; 3]]| -> Result<InputVerdict, EgmError> {
            inner
                .lock()
                .map_err(|_| poisoned())?
                .merger
                .add_cloud(id, p, stamp)
        };
        let v = with_points(py, &pts, run32, run64).map_err(to_py)?;
        Ok(verdict_str(&v))
    }

    /// Adds an odometry sample (base_link in odom: a Pose2 or (x, y, θ)) used for motion
    /// compensation; stamps must increase. Without any sample the robot is taken as
    /// standing still.
    fn add_odometry(&self, stamp: f64, pose: PoseArg) -> PyResult<()> {
        self.lock()?.odom.push(stamp, pose.0).map_err(to_py)
    }

    /// Merges at time `now` (your clock, ≥ the sensors' stamps); returns the 360°
    /// LaserScan, stamped with the newest input used (also `last_stamp`).
    fn merge(&self, py: Python<'_>, now: f64) -> PyResult<PyLaserScan> {
        let inner = &self.inner;
        let out = py.detach(|| -> Result<egm_core::LaserScan, EgmError> {
            let mut g = inner
                .lock()
                .map_err(|_| EgmError::invalid("ScanMerger", "lock", "poisoned"))?;
            let Inner { merger, odom } = &mut *g;
            let s = if odom.is_empty() {
                merger.merge(now, &NoMotion)?
            } else {
                merger.merge(now, &*odom)?
            };
            Ok(s.clone())
        });
        Ok(PyLaserScan {
            scan: out.map_err(to_py)?,
        })
    }

    /// Stamp of the last merged scan (the newest input used).
    #[getter]
    fn last_stamp(&self) -> PyResult<f64> {
        Ok(self.lock()?.merger.output().stamp)
    }

    /// Number of beams of the merged scan.
    #[getter]
    fn beams(&self) -> PyResult<usize> {
        Ok(self.lock()?.merger.beams())
    }

    /// Per-sensor health as of the last merge: a list of dicts with id, state ("no_data",
    /// "ok", "stale", "garbage"), age (stale), reason (garbage), last_stamp, messages,
    /// rejected, used, compensated.
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let g = self.lock()?;
        let list = PyList::empty(py);
        for s in &g.merger.status().sensors {
            let d = PyDict::new(py);
            d.set_item("id", &s.id)?;
            match &s.state {
                SensorState::NoData => d.set_item("state", "no_data")?,
                SensorState::Ok => d.set_item("state", "ok")?,
                SensorState::Stale { age } => {
                    d.set_item("state", "stale")?;
                    d.set_item("age", *age)?;
                }
                SensorState::Garbage { reason } => {
                    d.set_item("state", "garbage")?;
                    d.set_item("reason", reason.to_string())?;
                    let kind = match reason {
                        GarbageReason::AllNan => "all_nan",
                        GarbageReason::EmptyCloud => "empty_cloud",
                        GarbageReason::Size { .. } => "size",
                        GarbageReason::FutureStamp { .. } => "future_stamp",
                        GarbageReason::BadHeader { .. } => "bad_header",
                    };
                    d.set_item("reason_kind", kind)?;
                }
            }
            d.set_item("last_stamp", s.last_stamp)?;
            d.set_item("messages", s.messages)?;
            d.set_item("rejected", s.rejected)?;
            d.set_item("used", s.used)?;
            d.set_item("compensated", s.compensated)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// Ids of the registered sensors, in registration order.
    fn sensor_ids(&self) -> PyResult<Vec<String>> {
        Ok(self.lock()?.merger.sensor_ids().map(String::from).collect())
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(project_cloud, m)?)?;
    m.add_function(wrap_pyfunction!(filter_scan, m)?)?;
    m.add_class::<PyScanMerger>()?;
    Ok(())
}
