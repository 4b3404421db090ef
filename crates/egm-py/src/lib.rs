//! The PyO3 module `egm_py._egm`: conversions, errors and GIL release only.
//! Each area has its own file with a `register` function.

use pyo3::prelude::*;

mod config;
mod errors;
mod fusion;
mod geometry;
mod nav;
mod navigator;
mod scan;
mod sim;
mod slam;
mod views;

#[pymodule]
fn _egm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    geometry::register(m)?;
    scan::register(m)?;
    slam::register(m)?;
    fusion::register(m)?;
    sim::register(m)?;
    nav::register(m)?;
    views::register(m)?;
    navigator::register(m)?;
    Ok(())
}
