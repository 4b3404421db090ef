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

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("EgmFormatError", m.py().get_type::<EgmFormatError>())?;
    Ok(())
}
