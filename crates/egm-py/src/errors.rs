//! egm errors → Python exceptions, keeping the message (file, line, field, value).

use egm_core::EgmError;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    _egm,
    EgmFormatError,
    PyValueError,
    "A file's content is malformed."
);

pub fn to_py(e: EgmError) -> PyErr {
    let msg = e.to_string();
    match e {
        EgmError::Io { .. } => PyOSError::new_err(msg),
        EgmError::Parse { .. } | EgmError::BadFile { .. } => EgmFormatError::new_err(msg),
        _ => PyValueError::new_err(msg),
    }
}

/// A finite pose from a Python (x, y, θ) tuple; `what` names it in the error.
pub fn pose_of(t: (f64, f64, f64), what: &str) -> PyResult<egm_core::Pose2> {
    let p = egm_core::Pose2::new(t.0, t.1, t.2);
    if !p.is_finite() {
        return Err(to_py(EgmError::invalid(
            what,
            format!("{t:?}"),
            "must be finite",
        )));
    }
    Ok(p)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("EgmFormatError", m.py().get_type::<EgmFormatError>())?;
    Ok(())
}
