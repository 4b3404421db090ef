//! egm errors → Python exceptions, keeping the message (file, line, field, value); the
//! panic guard of the binding boundary; numpy arguments converted with clear messages.

use egm_core::EgmError;
use numpy::{Element, PyArrayDescrMethods, PyReadonlyArray, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use std::panic::AssertUnwindSafe;
use std::sync::Mutex;

pyo3::create_exception!(
    _egm,
    EgmFormatError,
    PyValueError,
    "A file's content is malformed."
);

pyo3::create_exception!(
    _egm,
    EgmInternalError,
    PyRuntimeError,
    "A bug inside egm (a Rust panic caught at the binding boundary); the message names the call."
);

pub fn to_py(e: EgmError) -> PyErr {
    let msg = e.to_string();
    match e {
        EgmError::Io { .. } => PyOSError::new_err(msg),
        EgmError::Parse { .. } | EgmError::BadFile { .. } => EgmFormatError::new_err(msg),
        _ => PyValueError::new_err(msg),
    }
}

/// A wrong array shape (ValueError): `what` names the dimension and its meaning.
pub fn shape_err(what: &str, expected: usize, got: usize) -> PyErr {
    to_py(EgmError::ShapeMismatch {
        what: what.to_string(),
        expected,
        got,
    })
}

/// `Ok` when a 2-D array has `expected` columns; else [`shape_err`] naming `what`
/// ("path columns (x, y, θ)").
pub fn columns(cols: usize, expected: usize, what: &str) -> PyResult<()> {
    if cols == expected {
        Ok(())
    } else {
        Err(shape_err(what, expected, cols))
    }
}

/// Where the last panic happened (set by the hook, read by [`guard`]).
static LAST_PANIC: Mutex<Option<String>> = Mutex::new(None);

/// Installs the panic hook once: the default hook's report goes to stderr only with
/// `EGM_DEBUG` set; the location is kept for the Python exception.
fn install_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if let Ok(mut last) = LAST_PANIC.lock() {
                *last = info
                    .location()
                    .map(|l| format!("{}:{}", l.file(), l.line()));
            }
            if std::env::var_os("EGM_DEBUG").is_some_and(|v| !v.is_empty() && v != "0") {
                default(info);
            }
        }));
    });
}

/// Runs `f`, turning a panic inside it (also one raised in a rayon worker) into an
/// [`EgmInternalError`] naming `call`, instead of pyo3's PanicException (a BaseException
/// that `except Exception` does not catch).
pub fn guard<T>(call: &str, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            let at = LAST_PANIC
                .lock()
                .ok()
                .and_then(|mut l| l.take())
                .map(|l| format!(" at {l}"))
                .unwrap_or_default();
            Err(EgmInternalError::new_err(format!(
                "{call}: internal error (Rust panic{at}: {what}); the input is not at fault \
                 for the crash itself, please report it"
            )))
        }
    }
}

/// A numpy argument as a read-only array of element type `T` and dimension `D`: an array
/// of another numeric dtype (or a list) is converted like `numpy.asarray(x, dtype)`; other
/// input is a TypeError/ValueError naming `what`, its dtype and shape.
pub fn array_arg<'py, T: Element, D: numpy::ndarray::Dimension>(
    obj: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<PyReadonlyArray<'py, T, D>> {
    if let Ok(a) = obj.extract::<PyReadonlyArray<'py, T, D>>() {
        return Ok(a);
    }
    let py = obj.py();
    let want = T::get_dtype(py);
    let want_name = want.str().map(|s| s.to_string()).unwrap_or_default();
    let ndim = D::NDIM;
    let describe = |o: &Bound<'py, PyAny>| -> String {
        match o.cast::<PyUntypedArray>() {
            Ok(a) => format!(
                "an array of dtype {} and shape {:?}",
                a.dtype().str().map(|s| s.to_string()).unwrap_or_default(),
                a.shape()
            ),
            Err(_) => format!(
                "a {}",
                o.get_type()
                    .name()
                    .map(|s| s.to_string())
                    .unwrap_or_default()
            ),
        }
    };
    let shape_word = ndim.map_or("an".to_string(), |n| format!("a {n}-D"));
    let expected = format!("{what}: expected {shape_word} array of {want_name}");
    let np = py.import("numpy")?;
    let kind_ok = match obj.cast::<PyUntypedArray>() {
        // Only real numbers convert: bool, ints, unsigned, floats.
        Ok(a) => {
            let k = a.dtype().kind();
            matches!(k, b'b' | b'i' | b'u' | b'f')
        }
        Err(_) => true,
    };
    if !kind_ok {
        return Err(PyTypeError::new_err(format!(
            "{expected}, got {}",
            describe(obj)
        )));
    }
    let converted = np
        .call_method1("asarray", (obj, want))
        .map_err(|e| PyTypeError::new_err(format!("{expected}, got {} ({e})", describe(obj))))?;
    converted
        .extract::<PyReadonlyArray<'py, T, D>>()
        .map_err(|_| PyValueError::new_err(format!("{expected}, got {}", describe(&converted))))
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

/// Checks the panic guard end to end (tests only): panics in this thread, or in a rayon
/// thread it spawns with `in_worker`, inside [`guard`].
#[pyfunction]
#[pyo3(signature = (in_worker=false))]
fn _guard_selftest(py: Python<'_>, in_worker: bool) -> PyResult<()> {
    guard("_guard_selftest", || {
        py.detach(|| {
            if in_worker {
                std::thread::scope(|s| {
                    s.spawn(|| panic!("selftest panic in a worker"));
                });
            }
            let v: Vec<u8> = Vec::new();
            let k = v.len() + 3;
            // An index out of bounds, as the grid once did.
            std::hint::black_box(v.get(k).copied())
                .map_or_else(|| panic!("selftest index {k}"), |_| ());
        });
        Ok(())
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    install_hook();
    m.add("EgmFormatError", m.py().get_type::<EgmFormatError>())?;
    m.add("EgmInternalError", m.py().get_type::<EgmInternalError>())?;
    m.add_function(wrap_pyfunction!(_guard_selftest, m)?)?;
    Ok(())
}
