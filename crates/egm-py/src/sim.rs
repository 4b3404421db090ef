//! Python bindings for the sim area: `World` (egm_sim::World) with numpy readings.

use crate::errors::{guard, to_py};
use crate::geometry::{grid_map, PoseArg};
use crate::scan::PyLaserScan;
use egm_core::geometry::Pose3;
use egm_core::Pose2;
use egm_sim::{RasterOptions, Reading};
use numpy::{IntoPyArray, PyArray1, PyArrayMethods, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyList, PyType};

static CONTACT: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static STATE: PyOnceLock<Py<PyType>> = PyOnceLock::new();

fn pose2(p: Pose2) -> (f64, f64, f64) {
    (p.x, p.y, p.theta)
}

fn mount<'py>(py: Python<'py>, m: &Pose3) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("x", m.x)?;
    d.set_item("y", m.y)?;
    d.set_item("z", m.z)?;
    d.set_item("roll", m.roll)?;
    d.set_item("pitch", m.pitch)?;
    d.set_item("yaw", m.yaw)?;
    Ok(d)
}

/// (name, path, looped, speed).
type Walker = (String, Vec<(f64, f64)>, bool, f64);

/// The simulated world: a Tiago-like robot in a scenario, with a named sensor setup.
#[pyclass(name = "World", module = "egm_py._egm")]
pub struct PyWorld {
    pub(crate) inner: egm_sim::World,
}

#[pymethods]
impl PyWorld {
    /// Loads a scenario TOML file; `setup` is one of AS, FB_CL, LRFB_C, FB_L, F_CL (or
    /// "none"); `config`: a dict of WorldConfig fields (robot, odometry noise,
    /// physics_dt) laid over the defaults.
    #[staticmethod]
    #[pyo3(signature = (path, setup = "AS", seed = 0, config = None))]
    fn from_file(
        py: Python<'_>,
        path: std::path::PathBuf,
        setup: &str,
        seed: u64,
        config: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let cfg = crate::config::overlay(py, &egm_sim::WorldConfig::default(), config)?;
        let sc = egm_sim::Scenario::from_file(&path).map_err(to_py)?;
        let setup = if setup == "none" {
            egm_sim::SensorSetup::none()
        } else {
            egm_sim::SensorSetup::by_name(setup).map_err(to_py)?
        };
        let inner = guard("World.from_file", || {
            egm_sim::World::new(sc, setup, cfg, seed).map_err(to_py)
        })?;
        Ok(PyWorld { inner })
    }

    /// Advances by `dt` s commanding (v m/s, w rad/s), the GIL released meanwhile; returns
    /// the new `state`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        v: f64,
        w: f64,
        dt: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let inner = &mut self.inner;
        guard("World.step", || {
            py.detach(|| inner.step(v, w, dt)).map_err(to_py)
        })?;
        self.state(py)
    }

    /// Readings produced since the last call: a list of dicts, in time order.
    /// lidar: type, sensor, stamp, scan (a LaserScan, REP 117: +inf no return, NaN
    /// dropout, -inf too close), mount.
    /// camera: type, sensor, stamp, points ((n, 3) float32, camera frame with x forward,
    /// y left, z up), width, height, organized, mount. Both carry true_pose and odom_pose.
    fn read_sensors<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for r in self.inner.read_sensors() {
            let d = PyDict::new(py);
            match r {
                Reading::Lidar(l) => {
                    d.set_item("type", "lidar")?;
                    d.set_item("sensor", l.sensor)?;
                    d.set_item("stamp", l.scan.stamp)?;
                    d.set_item("scan", PyLaserScan { scan: l.scan })?;
                    d.set_item("mount", mount(py, &l.mount)?)?;
                    d.set_item("true_pose", pose2(l.true_pose))?;
                    d.set_item("odom_pose", pose2(l.odom_pose))?;
                }
                Reading::Camera(c) => {
                    let n = c.points.len() / 3;
                    d.set_item("type", "camera")?;
                    d.set_item("sensor", c.sensor)?;
                    d.set_item("stamp", c.stamp)?;
                    d.set_item("width", c.width)?;
                    d.set_item("height", c.height)?;
                    d.set_item("organized", c.organized)?;
                    d.set_item("points", c.points.into_pyarray(py).reshape([n, 3])?)?;
                    d.set_item("mount", mount(py, &c.mount)?)?;
                    d.set_item("true_pose", pose2(c.true_pose))?;
                    d.set_item("odom_pose", pose2(c.odom_pose))?;
                }
            }
            out.append(d)?;
        }
        Ok(out)
    }

    /// The clock and both poses in one read, an `egm_py.sim.WorldState(time, true_pose,
    /// odom_pose)`: what a control tick needs of the world after `step`.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let cls = STATE.import(py, "egm_py.sim", "WorldState")?;
        let w = &self.inner;
        cls.call1((w.time(), pose2(w.true_pose()), pose2(w.odom_pose())))
    }

    /// Ground-truth pose (x, y, theta) in `map`.
    #[getter]
    fn true_pose(&self) -> (f64, f64, f64) {
        pose2(self.inner.true_pose())
    }

    /// Wheel-odometry pose (x, y, theta), drifting.
    #[getter]
    fn odom_pose(&self) -> (f64, f64, f64) {
        pose2(self.inner.odom_pose())
    }

    /// Contacts the robot started: a list of `egm_py.sim.Contact(time, object, kind, part,
    /// approach)`.
    #[getter]
    fn contacts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let cls = CONTACT.import(py, "egm_py.sim", "Contact")?;
        let out = PyList::empty(py);
        for c in self.inner.contacts() {
            out.append(cls.call1((c.time, &c.object, &c.kind, &c.part, c.approach))?)?;
        }
        Ok(out)
    }

    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }

    #[getter]
    fn distance_driven(&self) -> f64 {
        self.inner.distance_driven()
    }

    #[getter]
    fn name(&self) -> String {
        self.inner.scenario().name.clone()
    }

    /// Room size (m): [0, sx] × [0, sy].
    #[getter]
    fn size(&self) -> (f64, f64) {
        let s = self.inner.scenario().size;
        (s[0], s[1])
    }

    #[getter]
    fn home(&self) -> (f64, f64, f64) {
        pose2(self.inner.scenario().home)
    }

    /// Waypoints P0…P9 as a list of (x, y).
    #[getter]
    fn waypoints(&self) -> Vec<(f64, f64)> {
        self.inner
            .scenario()
            .waypoints
            .iter()
            .map(|p| (p[0], p[1]))
            .collect()
    }

    /// Walking objects: list of (name, path [(x, y), ...], looped, speed).
    #[getter]
    fn walkers(&self) -> Vec<Walker> {
        self.inner
            .scenario()
            .objects
            .iter()
            .filter_map(|o| {
                let m = o.motion.as_ref()?;
                let pts = m.points.iter().map(|p| (p[0], p[1])).collect();
                Some((o.name.clone(), pts, m.looped, m.speed))
            })
            .collect()
    }

    /// Robot radius and height (m).
    #[getter]
    fn robot_size(&self) -> (f64, f64) {
        let r = &self.inner.config().robot;
        (r.radius, r.height)
    }

    /// The base's limits as a dict: max_v (m/s), max_w (rad/s), max_acc_v (m/s²),
    /// max_acc_w (rad/s²); a controller's dynamic window takes them from here.
    #[getter]
    fn robot_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.inner.config().robot;
        let d = PyDict::new(py);
        d.set_item("max_v", r.max_v)?;
        d.set_item("max_w", r.max_w)?;
        d.set_item("max_acc_v", r.max_acc_v)?;
        d.set_item("max_acc_w", r.max_acc_w)?;
        Ok(d)
    }

    /// Every part as a dict: object, type, part, z_min, z_max, outline ((k, 2) array),
    /// moving, appear_at, solid (collides with the robot). Lowest tops first.
    fn parts<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for f in self.inner.footprints() {
            let d = PyDict::new(py);
            d.set_item("object", f.object)?;
            d.set_item("type", f.kind)?;
            d.set_item("part", f.part)?;
            d.set_item("z_min", f.z_min)?;
            d.set_item("z_max", f.z_max)?;
            let k = f.outline.len();
            let flat: Vec<f64> = f.outline.into_iter().flatten().collect();
            d.set_item("outline", flat.into_pyarray(py).reshape([k, 2])?)?;
            d.set_item("moving", f.moving)?;
            d.set_item("appear_at", f.appear_at)?;
            d.set_item("solid", f.solid)?;
            out.append(d)?;
        }
        Ok(out)
    }

    /// The true collision footprint at the robot's height as a grid:
    /// GridMap(grid (height, width) float32 with 1 occupied / 0 free, row 0 at the bottom,
    /// resolution, origin (x, y, theta) of cell (0, 0)'s lower-left corner).
    /// `band` (z_min, z_max) rasterizes the parts in that height band instead, e.g. a
    /// LiDAR's plane (legs without the desk top).
    #[pyo3(signature = (resolution = 0.05, inflation = 0.0, include_pending = false, include_moving = false, band = None))]
    fn occupancy<'py>(
        &mut self,
        py: Python<'py>,
        resolution: f64,
        inflation: f64,
        include_pending: bool,
        include_moving: bool,
        band: Option<(f64, f64)>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = self
            .inner
            .occupancy_map(&RasterOptions {
                resolution,
                inflation,
                include_pending,
                include_moving,
                band: band.map(|(lo, hi)| [lo, hi]),
                ..RasterOptions::default()
            })
            .map_err(to_py)?;
        let (w, h) = (m.width, m.height);
        let arr = m.data.into_pyarray(py).reshape([h, w])?;
        grid_map(py, arr.into_any(), m.resolution, &m.origin)
    }

    /// Distance (m) from each point of `points` (N, 2) to the nearest true footprint that
    /// `occupancy` with the same arguments would rasterize: 0 inside one, inf when none.
    #[pyo3(signature = (points, include_pending = false, include_moving = false, band = None))]
    fn clearance<'py>(
        &mut self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        include_pending: bool,
        include_moving: bool,
        band: Option<(f64, f64)>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let a = points.as_array();
        if a.ncols() != 2 {
            return Err(PyValueError::new_err(format!(
                "clearance: points must have shape (N, 2), got (N, {})",
                a.ncols()
            )));
        }
        let pts: Vec<[f64; 2]> = a.rows().into_iter().map(|r| [r[0], r[1]]).collect();
        let d = self
            .inner
            .clearance(
                &pts,
                &RasterOptions {
                    include_pending,
                    include_moving,
                    band: band.map(|(lo, hi)| [lo, hi]),
                    ..RasterOptions::default()
                },
            )
            .map_err(to_py)?;
        Ok(d.into_pyarray(py))
    }

    /// Puts the robot at `pose` (a Pose2 or (x, y, theta)), at rest (odometry restarts
    /// there).
    fn teleport(&mut self, pose: PoseArg) -> PyResult<()> {
        self.inner.teleport(pose.get("pose")?).map_err(to_py)
    }

    fn __repr__(&self) -> String {
        format!(
            "World({:?}, setup={:?}, t={:.2})",
            self.inner.scenario().name,
            self.inner.setup().name,
            self.inner.time()
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyWorld>()?;
    m.add("SENSOR_SETUPS", egm_sim::setups::SETUP_NAMES.to_vec())?;
    Ok(())
}
