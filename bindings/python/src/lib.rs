//! Python bindings of the radhar core: thin wrappers, one file per core module.
use pyo3::prelude::*;

/// The native module `radhar._core`.
#[pymodule]
fn _core(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
