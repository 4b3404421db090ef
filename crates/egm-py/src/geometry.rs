//! `Pose2` (egm_core::geometry::Pose2) bound as a class, `wrap_angle`, the pose argument
//! every binding takes (a `Pose2` or an (x, y, θ) tuple) and the `GridMap` map triple.

use crate::errors::to_py;
use egm_core::geometry::normalize_angle;
use egm_core::{EgmError, Pose2};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

/// A planar pose (x, y, θ): metres and radians. `a * b` composes (b given in a's frame,
/// moved to a's parent), `inverse()` inverts; θ of a result is wrapped to (-π, π].
/// Iterates as (x, y, θ), so `tuple(p)` and `x, y, th = p` work.
#[pyclass(
    module = "egm_py._egm",
    name = "Pose2",
    frozen,
    eq,
    skip_from_py_object
)]
#[derive(Clone, PartialEq)]
pub struct PyPose2 {
    pub p: Pose2,
}

#[pymethods]
impl PyPose2 {
    #[new]
    #[pyo3(signature = (x=0.0, y=0.0, theta=0.0))]
    fn new(x: f64, y: f64, theta: f64) -> PyResult<Self> {
        Ok(PyPose2 {
            p: finite(Pose2::new(x, y, theta), "Pose2")?,
        })
    }

    #[getter]
    fn x(&self) -> f64 {
        self.p.x
    }

    #[getter]
    fn y(&self) -> f64 {
        self.p.y
    }

    #[getter]
    fn theta(&self) -> f64 {
        self.p.theta
    }

    /// `self ⊕ other` (other: a Pose2 or an (x, y, θ) tuple).
    fn __mul__(&self, other: PoseArg) -> PyPose2 {
        PyPose2 {
            p: self.p.compose(&other.0),
        }
    }

    /// `other ⊕ self`, for a tuple on the left: `(x, y, θ) * pose`.
    fn __rmul__(&self, other: PoseArg) -> PyPose2 {
        PyPose2 {
            p: other.0.compose(&self.p),
        }
    }

    /// The inverse transform: `p * p.inverse()` is the identity.
    fn inverse(&self) -> PyPose2 {
        PyPose2 {
            p: self.p.inverse(),
        }
    }

    /// The pose a fraction `t` of the way to `other`: position linearly, heading along
    /// the shorter turn (t = 0: this pose, t = 1: `other`).
    fn interpolate(&self, other: PoseArg, t: f64) -> PyPose2 {
        PyPose2 {
            p: self.p.interpolate(&other.0, t),
        }
    }

    /// (x, y, θ) as a tuple.
    fn to_tuple(&self) -> (f64, f64, f64) {
        tuple(&self.p)
    }

    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        tuple(&self.p)
            .into_pyobject(py)?
            .into_any()
            .try_iter()
            .map(|i| i.into_any())
    }

    fn __len__(&self) -> usize {
        3
    }

    fn __getitem__(&self, i: isize) -> PyResult<f64> {
        let k = if i < 0 { i + 3 } else { i };
        match k {
            0 => Ok(self.p.x),
            1 => Ok(self.p.y),
            2 => Ok(self.p.theta),
            _ => Err(pyo3::exceptions::PyIndexError::new_err(
                "Pose2 index out of range",
            )),
        }
    }

    /// numpy defers to `Pose2`'s operators (`array * pose` composes, not broadcasts).
    #[classattr]
    fn __array_ufunc__(py: Python<'_>) -> Py<PyAny> {
        py.None()
    }

    fn __repr__(&self) -> String {
        format!("Pose2({:?}, {:?}, {:?})", self.p.x, self.p.y, self.p.theta)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyType>, (f64, f64, f64))> {
        Ok((slf.get_type(), tuple(&slf.get().p)))
    }
}

/// `a` wrapped to (-π, π] (the Rust core's convention).
#[pyfunction]
fn wrap_angle(a: f64) -> f64 {
    normalize_angle(a)
}

pub fn tuple(p: &Pose2) -> (f64, f64, f64) {
    (p.x, p.y, p.theta)
}

fn finite(p: Pose2, what: &str) -> PyResult<Pose2> {
    if !p.is_finite() {
        return Err(to_py(EgmError::invalid(
            what,
            format!("({}, {}, {})", p.x, p.y, p.theta),
            "must be finite",
        )));
    }
    Ok(p)
}

/// A pose argument: a `Pose2` or a sequence (x, y, θ), not yet checked for finiteness.
pub struct PoseArg(pub Pose2);

impl<'a, 'py> FromPyObject<'a, 'py> for PoseArg {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if let Ok(p) = obj.cast::<PyPose2>() {
            return Ok(PoseArg(p.get().p));
        }
        if let Ok((x, y, theta)) = obj.extract::<(f64, f64, f64)>() {
            return Ok(PoseArg(Pose2::new(x, y, theta)));
        }
        // Any other sequence of three numbers (a list, a numpy row).
        match obj.extract::<Vec<f64>>().as_deref() {
            Ok([x, y, theta]) => Ok(PoseArg(Pose2::new(*x, *y, *theta))),
            _ => Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "expected a Pose2 or an (x, y, theta) tuple, got {}",
                obj.repr().map(|r| r.to_string()).unwrap_or_default()
            ))),
        }
    }
}

impl PoseArg {
    /// The pose, checked finite; `what` names it in the error.
    pub fn get(&self, what: &str) -> PyResult<Pose2> {
        finite(self.0, what)
    }

    /// An optional pose argument (a mount, an origin), checked; the identity when absent.
    pub fn or_identity(arg: Option<PoseArg>, what: &str) -> PyResult<Pose2> {
        arg.map_or(Ok(Pose2::IDENTITY), |p| p.get(what))
    }
}

static GRID_MAP: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// `egm_py.geometry.GridMap(grid, resolution, origin)`: the one map triple of the API.
pub fn grid_map<'py>(
    py: Python<'py>,
    grid: Bound<'py, PyAny>,
    resolution: f64,
    origin: &Pose2,
) -> PyResult<Bound<'py, PyAny>> {
    let cls = GRID_MAP.import(py, "egm_py.geometry", "GridMap")?;
    cls.call1((grid, resolution, tuple(origin)))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPose2>()?;
    m.add_function(wrap_pyfunction!(wrap_angle, m)?)?;
    Ok(())
}
