//! Python binding of the mission's fusion front end, `FusionViews`: every LiDAR scan and
//! camera cloud of a tick in one call, the named views (full 360°, cameras, low band,
//! full view) out of one merge. The navigator reads the views without a copy.

use crate::errors::{pose_of, to_py};
use crate::fusion::{dict_json, mount_of, points_of, ranges_of, Points};
use egm_core::fusion::{FusionViews, FusionViewsConfig, ScanHeader};
use egm_core::{EgmError, LaserScan};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::{Mutex, MutexGuard};

/// A scan as (angle_min, angle_increment, ranges float32 array).
pub type ScanTuple<'py> = (f32, f32, Bound<'py, PyArray1<f32>>);

fn scan_tuple<'py>(py: Python<'py>, s: &LaserScan) -> ScanTuple<'py> {
    (
        s.angle_min,
        s.angle_increment,
        PyArray1::from_slice(py, &s.ranges),
    )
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

#[pymethods]
impl PyFusionViews {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let cfg: FusionViewsConfig = match dict_json(py, config)? {
            None => FusionViewsConfig::default(),
            Some(j) => {
                egm_core::overlay::overlay_json(&FusionViewsConfig::default(), &j).map_err(to_py)?
            }
        };
        Ok(PyFusionViews {
            inner: Mutex::new(FusionViews::new(cfg).map_err(to_py)?),
        })
    }

    /// An odometry sample (base_link in odom, (x, y, θ)); not newer than the last: ignored.
    fn add_odometry(&mut self, stamp: f64, pose: (f64, f64, f64)) -> PyResult<()> {
        let p = pose_of(pose, "odom pose")?;
        self.lock()?.add_odometry(stamp, p).map_err(to_py)
    }

    /// The readings of `World.read_sensors()` (dicts with type "lidar" or "camera", sensor,
    /// stamp, mount, odom_pose, and ranges + header or points): an unknown sensor is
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
            let odom: (f64, f64, f64) = item(d, "odom_pose")?.extract()?;
            inner
                .add_odometry(stamp, pose_of(odom, "odom_pose")?)
                .map_err(to_py)?;
            if lidar {
                let header = ScanHeader {
                    stamp,
                    angle_min: item(d, "angle_min")?.extract()?,
                    angle_increment: item(d, "angle_increment")?.extract()?,
                    range_min: item(d, "range_min")?.extract()?,
                    range_max: item(d, "range_max")?.extract()?,
                };
                let ranges = ranges_of(py, &item(d, "ranges")?)?;
                let v = match ranges.as_slice() {
                    Ok(s) => inner.add_ranges(&id, header, s),
                    Err(_) => inner.add_ranges(&id, header, &ranges.as_array().to_vec()),
                };
                v.map_err(to_py)?;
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

    /// Merges every view at `now`; returns the full 360° scan (angle_min,
    /// angle_increment, ranges). The other views: `cameras()`, `low()`, `full_view()`.
    fn merge<'py>(&mut self, py: Python<'py>, now: f64) -> PyResult<ScanTuple<'py>> {
        let mut guard = self.lock()?;
        let inner: &mut FusionViews = &mut guard;
        py.detach(|| inner.merge(now).map(|_| ())).map_err(to_py)?;
        Ok(scan_tuple(py, guard.views().full()))
    }

    /// The full 360° scan of the last merge.
    fn full<'py>(&self, py: Python<'py>) -> PyResult<ScanTuple<'py>> {
        Ok(scan_tuple(py, self.lock()?.views().full()))
    }

    /// The cameras' main band alone (None without cameras).
    fn cameras<'py>(&self, py: Python<'py>) -> PyResult<Option<ScanTuple<'py>>> {
        Ok(self.lock()?.views().cameras().map(|s| scan_tuple(py, s)))
    }

    /// The cameras' low band minus what the full scan sees (None without).
    fn low<'py>(&self, py: Python<'py>) -> PyResult<Option<ScanTuple<'py>>> {
        Ok(self.lock()?.views().low().map(|s| scan_tuple(py, s)))
    }

    /// The cameras' scan with NaN outside the full-view fans (None without cameras).
    fn full_view<'py>(&self, py: Python<'py>) -> PyResult<Option<ScanTuple<'py>>> {
        Ok(self.lock()?.views().full_view().map(|s| scan_tuple(py, s)))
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
