//! Bindings of rempc-core's sets functionality.

use pyo3::prelude::*;

/// Add this module's classes and functions to `rempc._core`.
pub fn register(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
