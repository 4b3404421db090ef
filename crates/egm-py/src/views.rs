//! Python binding of the mission's fusion front end, `FusionViews`: every LiDAR scan and
//! camera cloud of a tick in one call, the named views (full 360°, cameras, low band,
//! full view) out of one merge. The navigator reads the views without a copy.

use crate::config;
use crate::errors::to_py;
use crate::fusion::{mount_of, points_of, Points};
use crate::geometry::PoseArg;
use crate::scan::PyLaserScan;
use crate::sim::PyWorld;
use egm_core::fusion::{FusionViews, FusionViewsConfig};
use egm_core::{EgmError, LaserScan, Pose2};
use egm_sim::Reading;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::{Mutex, MutexGuard};

fn scan_obj(s: &LaserScan) -> PyLaserScan {
    PyLaserScan { scan: s.clone() }
}

/// Every sensor of a robot → the named scans of a control tick. `config`: a dict of
/// `FusionViewsConfig` fields (range_min, range_max, camera_band, camera_range, low_band,
/// low_range, low_seen_by_main, full_view_half_angle, sensor_timeout).
#[pyclass(module = "egm_py._egm", name = "FusionViews")]
pub struct PyFusionViews {
    // A Mutex for Sync (the merger's filters are Send only), as `ScanMerger`'s binding.
    inner: Mutex<FusionViews>,
}

impl PyFusionViews {
    pub(crate) fn lock(&self) -> PyResult<MutexGuard<'_, FusionViews>> {
        self.inner
            .lock()
            .map_err(|_| pyo3::exceptions::PyRuntimeError::new_err("FusionViews poisoned"))
    }
}

fn item<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key)?.ok_or_else(|| {
        to_py(EgmError::invalid(
            "sensor reading",
            key,
            "missing key (a reading of World.read_sensors)",
        ))
    })
}

/// One simulated reading into the views, as `feed` takes its dict: an unknown sensor is
/// registered from its first reading, its odometry sample added, then its scan or cloud.
fn feed_reading(views: &mut FusionViews, r: &Reading) -> egm_core::Result<()> {
    let (id, mount, stamp, odom) = match r {
        Reading::Lidar(l) => (&l.sensor, l.mount, l.scan.stamp, l.odom_pose),
        Reading::Camera(c) => (&c.sensor, c.mount, c.stamp, c.odom_pose),
    };
    if !views.knows(id) {
        match r {
            Reading::Lidar(_) => views.add_lidar(id, mount)?,
            Reading::Camera(_) => views.add_camera(id, mount)?,
        }
    }
    views.add_odometry(stamp, odom)?;
    match r {
        Reading::Lidar(l) => views.add_scan(id, &l.scan).map(|_| ()),
        Reading::Camera(c) => views
            .add_cloud(id, c.points.as_chunks::<3>().0, stamp)
            .map(|_| ()),
    }
}

/// `sense`'s work with the GIL released: the odometry at `now`, the world's readings,
/// the merge.
fn sense_world(
    views: &mut FusionViews,
    world: &mut egm_sim::World,
    now: f64,
    odom: Pose2,
) -> egm_core::Result<()> {
    views.add_odometry(now, odom)?;
    for r in world.read_sensors() {
        feed_reading(views, &r)?;
    }
    views.merge(now).map(|_| ())
}

#[pymethods]
impl PyFusionViews {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let cfg: FusionViewsConfig = config::overlay(py, &FusionViewsConfig::default(), config)?;
        Ok(PyFusionViews {
            inner: Mutex::new(FusionViews::new(cfg).map_err(to_py)?),
        })
    }

    /// An odometry sample (base_link in odom, (x, y, θ)); not newer than the last: ignored.
    fn add_odometry(&mut self, stamp: f64, pose: PoseArg) -> PyResult<()> {
        let p = pose.get("odom pose")?;
        self.lock()?.add_odometry(stamp, p).map_err(to_py)
    }

    /// The readings of `World.read_sensors()` (dicts with type "lidar" or "camera", sensor,
    /// stamp, mount, odom_pose, and a LaserScan `scan` or `points`): an unknown sensor is
    /// registered from its first reading; clouds are projected with the GIL released.
    fn feed(&mut self, py: Python<'_>, readings: &Bound<'_, PyList>) -> PyResult<()> {
        let mut guard = self.lock()?;
        let inner: &mut FusionViews = &mut guard;
        for r in readings.iter() {
            let d = r.cast::<PyDict>().map_err(|_| {
                to_py(EgmError::invalid(
                    "sensor reading",
                    r.repr().map(|s| s.to_string()).unwrap_or_default(),
                    "must be a dict",
                ))
            })?;
            let id: String = item(d, "sensor")?.extract()?;
            let kind: String = item(d, "type")?.extract()?;
            let lidar = match kind.as_str() {
                "lidar" => true,
                "camera" => false,
                other => {
                    return Err(to_py(EgmError::invalid(
                        "sensor reading type",
                        other,
                        "expected \"lidar\" or \"camera\"",
                    )))
                }
            };
            if !inner.knows(&id) {
                let mount = mount_of(&item(d, "mount")?)?;
                if lidar {
                    inner.add_lidar(&id, mount)
                } else {
                    inner.add_camera(&id, mount)
                }
                .map_err(to_py)?;
            }
            let stamp: f64 = item(d, "stamp")?.extract()?;
            let odom: PoseArg = item(d, "odom_pose")?.extract()?;
            inner
                .add_odometry(stamp, odom.get("odom_pose")?)
                .map_err(to_py)?;
            if lidar {
                let scan = item(d, "scan")?;
                let scan = scan.cast::<PyLaserScan>().map_err(|_| {
                    to_py(EgmError::invalid(
                        "sensor reading scan",
                        scan.repr().map(|s| s.to_string()).unwrap_or_default(),
                        "must be a LaserScan",
                    ))
                })?;
                inner.add_scan(&id, &scan.get().scan).map_err(to_py)?;
            } else {
                let pts = points_of(py, &item(d, "points")?)?;
                let v = match &pts {
                    Points::F32(a) => {
                        let owned: Vec<f32>;
                        let flat = match a.as_slice() {
                            Ok(s) => s,
                            Err(_) => {
                                owned = a.as_array().iter().copied().collect();
                                &owned
                            }
                        };
                        py.detach(|| inner.add_cloud(&id, flat.as_chunks::<3>().0, stamp))
                    }
                    Points::F64(a) => {
                        let owned: Vec<f64>;
                        let flat = match a.as_slice() {
                            Ok(s) => s,
                            Err(_) => {
                                owned = a.as_array().iter().copied().collect();
                                &owned
                            }
                        };
                        py.detach(|| inner.add_cloud(&id, flat.as_chunks::<3>().0, stamp))
                    }
                };
                v.map_err(to_py)?;
            }
        }
        Ok(())
    }

    /// A simulated robot's fusion step in one call: the world's odometry at its clock,
    /// every reading it produced since the last call (as `add_odometry`, `feed(world.
    /// read_sensors())`), merged at that time; returns the full 360° scan. The readings
    /// never become Python objects.
    fn sense(&mut self, py: Python<'_>, mut world: PyRefMut<'_, PyWorld>) -> PyResult<PyLaserScan> {
        let mut guard = self.lock()?;
        let views: &mut FusionViews = &mut guard;
        let w = &mut world.inner;
        let (now, odom) = (w.time(), w.odom_pose());
        py.detach(|| sense_world(views, w, now, odom))
            .map_err(to_py)?;
        Ok(scan_obj(guard.views().full()))
    }

    /// Merges every view at `now`; returns the full 360° scan (a LaserScan). The other views: `cameras()`, `low()`, `full_view()`.
    fn merge(&mut self, py: Python<'_>, now: f64) -> PyResult<PyLaserScan> {
        let mut guard = self.lock()?;
        let inner: &mut FusionViews = &mut guard;
        py.detach(|| inner.merge(now).map(|_| ())).map_err(to_py)?;
        Ok(scan_obj(guard.views().full()))
    }

    /// The full 360° scan of the last merge.
    fn full(&self) -> PyResult<PyLaserScan> {
        Ok(scan_obj(self.lock()?.views().full()))
    }

    /// The cameras' main band alone (None without cameras).
    fn cameras(&self) -> PyResult<Option<PyLaserScan>> {
        Ok(self.lock()?.views().cameras().map(scan_obj))
    }

    /// The cameras' low band minus what the full scan sees (None without).
    fn low(&self) -> PyResult<Option<PyLaserScan>> {
        Ok(self.lock()?.views().low().map(scan_obj))
    }

    /// The cameras' scan with NaN outside the full-view fans (None without cameras).
    fn full_view(&self) -> PyResult<Option<PyLaserScan>> {
        Ok(self.lock()?.views().full_view().map(scan_obj))
    }

    #[getter]
    fn has_lidar(&self) -> PyResult<bool> {
        Ok(self.lock()?.views().has_lidar())
    }

    #[getter]
    fn has_camera(&self) -> PyResult<bool> {
        Ok(self.lock()?.views().cameras().is_some())
    }

    /// Ids of the registered sensors, in registration order.
    fn sensor_ids(&self) -> PyResult<Vec<String>> {
        Ok(self
            .lock()?
            .merger()
            .sensor_ids()
            .map(String::from)
            .collect())
    }

    /// The full merge's sensors that were used in the last merge.
    fn used(&self) -> PyResult<usize> {
        Ok(self.lock()?.merger().status().used)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyFusionViews>()?;
    Ok(())
}
