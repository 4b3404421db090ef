//! `LaserScan` (egm_core::scan::LaserScan, ROS sensor_msgs/LaserScan with REP 117
//! semantics) bound as a class: the merger returns it, Slam, Amcl and the costmap take it.

use crate::errors::to_py;
use egm_core::{EgmError, LaserScan};
use numpy::{PyArray1, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// One scan: `ranges` (float32, one per beam; +inf no return, -inf closer than range_min,
/// NaN invalid), `angle_min` and `angle_increment` (rad) of the beams, `range_min`,
/// `range_max` (m) and `stamp` (s). Like a ROS message it may hold a bad header (a faulty
/// driver's): the merger reports such a scan as garbage, every other consumer raises
/// ValueError naming the field (`validate()` checks it up front).
#[pyclass(
    module = "egm_py._egm",
    name = "LaserScan",
    frozen,
    skip_from_py_object
)]
pub struct PyLaserScan {
    pub scan: LaserScan,
}

/// Ranges from any 1-D array-like, as float32 (converted when needed).
pub fn ranges_of<'py>(
    _py: Python<'py>,
    obj: &Bound<'py, PyAny>,
) -> PyResult<PyReadonlyArray1<'py, f32>> {
    // One conversion path for every array argument: other numeric dtypes and lists are
    // converted, anything else is named (crate::errors::array_arg).
    crate::errors::array_arg(obj, "ranges")
}

impl PyLaserScan {
    /// The scan, its header checked.
    pub fn valid(&self) -> PyResult<&LaserScan> {
        self.scan.validate().map_err(to_py)?;
        Ok(&self.scan)
    }
}

#[pymethods]
impl PyLaserScan {
    #[new]
    #[pyo3(signature = (ranges, angle_min, angle_increment, range_min=0.0, range_max=f32::INFINITY, stamp=0.0))]
    fn new(
        py: Python<'_>,
        ranges: &Bound<'_, PyAny>,
        angle_min: f32,
        angle_increment: f32,
        range_min: f32,
        range_max: f32,
        stamp: f64,
    ) -> PyResult<Self> {
        let r = ranges_of(py, ranges)?;
        Ok(PyLaserScan {
            scan: LaserScan {
                stamp,
                angle_min,
                angle_increment,
                range_min,
                range_max,
                ranges: r.as_array().to_vec(),
            },
        })
    }

    /// Raises ValueError naming the first bad header field (angle_increment ≤ 0, range_max
    /// ≤ range_min, no beams, ...).
    fn validate(&self) -> PyResult<()> {
        self.valid().map(|_| ())
    }

    /// The ranges (a new float32 array).
    #[getter]
    fn ranges<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_slice(py, &self.scan.ranges)
    }

    #[getter]
    fn angle_min(&self) -> f32 {
        self.scan.angle_min
    }

    #[getter]
    fn angle_increment(&self) -> f32 {
        self.scan.angle_increment
    }

    /// Angle of the last beam (rad).
    #[getter]
    fn angle_max(&self) -> f32 {
        self.scan.angle_max()
    }

    #[getter]
    fn range_min(&self) -> f32 {
        self.scan.range_min
    }

    #[getter]
    fn range_max(&self) -> f32 {
        self.scan.range_max
    }

    #[getter]
    fn stamp(&self) -> f64 {
        self.scan.stamp
    }

    fn __len__(&self) -> usize {
        self.scan.ranges.len()
    }

    /// Beam angles (rad, float64): angle_min + i · angle_increment.
    fn angles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let (a, d) = (self.scan.angle_min as f64, self.scan.angle_increment as f64);
        PyArray1::from_iter(py, (0..self.scan.ranges.len()).map(|i| a + d * i as f64))
    }

    /// A copy with the given fields replaced.
    #[pyo3(signature = (*, ranges=None, range_min=None, range_max=None, stamp=None))]
    fn replace(
        &self,
        py: Python<'_>,
        ranges: Option<&Bound<'_, PyAny>>,
        range_min: Option<f32>,
        range_max: Option<f32>,
        stamp: Option<f64>,
    ) -> PyResult<Self> {
        let mut s = self.scan.clone();
        if let Some(r) = ranges {
            let r = ranges_of(py, r)?;
            if r.len() != s.ranges.len() {
                return Err(to_py(EgmError::ShapeMismatch {
                    what: "replace: ranges (one per beam of the scan)".into(),
                    expected: s.ranges.len(),
                    got: r.len(),
                }));
            }
            s.ranges = r.as_array().to_vec();
        }
        s.range_min = range_min.unwrap_or(s.range_min);
        s.range_max = range_max.unwrap_or(s.range_max);
        s.stamp = stamp.unwrap_or(s.stamp);
        Ok(PyLaserScan { scan: s })
    }

    fn __repr__(&self) -> String {
        let s = &self.scan;
        format!(
            "LaserScan({} beams, angle_min={}, angle_increment={}, range_min={}, range_max={}, stamp={})",
            s.ranges.len(),
            s.angle_min,
            s.angle_increment,
            s.range_min,
            s.range_max,
            s.stamp
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyLaserScan>()?;
    Ok(())
}
