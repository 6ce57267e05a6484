//! Python bindings of the radhar core: thin wrappers, one file per core module.
//!
//! Every core error becomes a named Python exception (see [`errors`]); numpy input is
//! checked for shape, dtype and finiteness before the core sees it (see [`arrays`]);
//! no panic crosses into Python.
use pyo3::prelude::*;

mod arrays;
mod assist;
mod bench;
mod collision;
mod control;
mod errors;
mod geometry;
mod grid;
mod kernel;
mod map;
mod paths;
mod recognition;
mod reference;
mod sim;

/// The native module `radhar._core`.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<geometry::PyFootprint>()?;
    m.add_class::<paths::PyPathSet>()?;
    m.add_class::<grid::PyGridSpec>()?;
    m.add_class::<collision::PyCollisionTable>()?;
    m.add_class::<map::PyOccupancyMap>()?;
    sim::register(m)?;
    recognition::register(m)?;
    control::register(m)?;
    assist::register(m)?;
    m.add_function(wrap_pyfunction!(reference::first_contact, m)?)?;
    m.add_function(wrap_pyfunction!(bench::time_queries, m)?)?;
    m.add_function(wrap_pyfunction!(bench::time_build, m)?)?;
    m.add_function(wrap_pyfunction!(bench::cache_eviction_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(bench::time_plain_queries, m)?)?;
    m.add_function(wrap_pyfunction!(kernel::kernel, m)?)?;
    m.add_function(wrap_pyfunction!(kernel::kernels, m)?)?;
    m.add_function(wrap_pyfunction!(kernel::set_kernel, m)?)?;
    m.add_function(wrap_pyfunction!(kernel::kernel_from_env, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
