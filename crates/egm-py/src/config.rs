//! Configs cross as plain dicts (or dataclass instances) with the Rust field names, both
//! ways: laid over a base config on the way in, read back as a dict on the way out.

use crate::errors::to_py;
use egm_core::EgmError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::de::DeserializeOwned;
use serde::Serialize;

/// A dict (or dataclass instance, or None) as JSON text, for serde on the Rust side.
pub fn dict_json(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<String>> {
    let Some(o) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let dataclasses = py.import("dataclasses")?;
    let o = if dataclasses
        .call_method1("is_dataclass", (o,))?
        .is_truthy()?
        && !o.is_instance_of::<pyo3::types::PyType>()
    {
        dataclasses.call_method1("asdict", (o,))?
    } else {
        o.clone()
    };
    if !(o.is_instance_of::<PyDict>() || o.is_instance_of::<pyo3::types::PyList>()) {
        return Err(to_py(EgmError::invalid(
            "config",
            o.repr().map(|r| r.to_string()).unwrap_or_default(),
            "must be a dict of field: value (or a dataclass), not a JSON string",
        )));
    }
    let kwargs = PyDict::new(py);
    kwargs.set_item("allow_nan", false)?;
    let s = py
        .import("json")?
        .call_method("dumps", (&o,), Some(&kwargs))
        .map_err(|e| {
            to_py(EgmError::invalid(
                "config",
                o.repr().map(|r| r.to_string()).unwrap_or_default(),
                format!("must be a dict of plain finite numbers/bools/strings ({e})"),
            ))
        })?;
    Ok(Some(s.extract()?))
}

/// `base` with the fields of the dict `obj` laid over it (unknown keys are errors).
pub fn overlay<T: Serialize + DeserializeOwned + Clone>(
    py: Python<'_>,
    base: &T,
    obj: Option<&Bound<'_, PyAny>>,
) -> PyResult<T> {
    match dict_json(py, obj)? {
        None => Ok(base.clone()),
        Some(json) => egm_core::overlay::overlay_json(base, &json).map_err(to_py),
    }
}

/// A config as a dict (nested structs as nested dicts).
pub fn to_dict<'py, T: Serialize>(py: Python<'py>, cfg: &T) -> PyResult<Bound<'py, PyAny>> {
    let json = serde_json::to_string(cfg)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (json,))
}
