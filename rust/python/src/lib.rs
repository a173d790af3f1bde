//! pyo3 bindings of rempc-core, exposed to Python as the private module `rempc._core`.
//!
//! This crate only converts arrays and maps errors: every computation lives in
//! `rempc-core`. Errors go through the one mapping in [`errors`].

use pyo3::prelude::*;

mod errors;
mod mpc;
mod sets;

/// The private native module. Users import `rempc`, never `rempc._core`.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    sets::register(m)?;
    mpc::register(m)?;
    Ok(())
}
