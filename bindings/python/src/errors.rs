//! Named exceptions: each core error enum becomes one Python exception that subclasses
//! the right built-in (`ValueError` for bad input, `OSError` for files), with the core's
//! `Display` text as its message.

use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::type_object::PyTypeInfo;

use radhar::collision::{BuildError as CoreBuildError, QueryError as CoreQueryError, TableIoError};
use radhar::geometry::GeometryError as CoreGeometryError;
use radhar::grid::map::MapError as CoreMapError;
use radhar::grid::GridError as CoreGridError;
use radhar::paths::PathError as CorePathError;

pyo3::create_exception!(
    radhar,
    GeometryError,
    PyValueError,
    "Bad geometric input: a polygon, a footprint, a pose or a box (units: m, rad)."
);
pyo3::create_exception!(
    radhar,
    PathError,
    PyValueError,
    "Bad path input: the message names the path index and the field (v, omega or horizon)."
);
pyo3::create_exception!(
    radhar,
    GridError,
    PyValueError,
    "Bad grid input: a grid spec, cell indices, points, a mask or timed cells."
);
pyo3::create_exception!(
    radhar,
    BuildError,
    PyValueError,
    "A collision table cannot be built for these paths, footprints and grid."
);
pyo3::create_exception!(
    radhar,
    QueryError,
    PyValueError,
    "Bad query arguments: footprint index, output buffer, collision-free times."
);
pyo3::create_exception!(
    radhar,
    KernelError,
    PyValueError,
    "A kernel path (RADHAR_KERNEL, set_kernel) that is unknown or that this CPU lacks."
);
pyo3::create_exception!(
    radhar,
    MapError,
    PyOSError,
    "A world map (map_server YAML + image) cannot be read; the message names the file."
);
pyo3::create_exception!(
    radhar,
    TableFileError,
    PyOSError,
    "A collision-table file cannot be read or written, is corrupt, or was built for other \
     parameters; the message names the file."
);

/// An exception of type `T` with message `msg`.
pub fn err<T: PyTypeInfo>(msg: impl Into<String>) -> PyErr {
    PyErr::new::<T, _>(msg.into())
}

/// An OSError-derived exception `T` whose `errno` is set when the cause has one
/// (`strerror` stays unset, so `str(e)` is the message alone).
fn os_err<T: PyTypeInfo>(msg: String, errno: Option<i32>) -> PyErr {
    let e = err::<T>(msg);
    if let Some(n) = errno {
        Python::attach(|py| {
            // Setting an attribute of a fresh exception cannot fail in practice; if it
            // did, the exception without errno is still the right one to raise.
            let _ = e.value(py).setattr("errno", n);
        });
    }
    e
}

/// `GeometryError` from the core's.
pub fn geometry(e: CoreGeometryError) -> PyErr {
    err::<GeometryError>(e.to_string())
}

/// `PathError` from the core's.
pub fn path(e: CorePathError) -> PyErr {
    err::<PathError>(e.to_string())
}

/// `GridError` from the core's, the message prefixed by the argument it concerns.
pub fn grid(arg: &str, e: CoreGridError) -> PyErr {
    if arg.is_empty() {
        err::<GridError>(e.to_string())
    } else {
        err::<GridError>(format!("{arg}: {e}"))
    }
}

/// `BuildError` from the core's.
pub fn build(e: CoreBuildError) -> PyErr {
    err::<BuildError>(e.to_string())
}

/// `QueryError` from the core's.
pub fn query(e: CoreQueryError) -> PyErr {
    err::<QueryError>(e.to_string())
}

/// `MapError` from the core's; `errno` is set when an I/O error caused it.
pub fn map(e: CoreMapError) -> PyErr {
    let errno = match &e {
        CoreMapError::YamlUnreadable { source, .. }
        | CoreMapError::ImageUnreadable { source, .. } => source.raw_os_error(),
        CoreMapError::MissingImage { .. } => Some(ENOENT),
        _ => None,
    };
    os_err::<MapError>(e.to_string(), errno)
}

/// `TableFileError` from the core's, except that a failed rebuild is a `BuildError`.
pub fn table_io(e: TableIoError) -> PyErr {
    match e {
        TableIoError::Build(b) => build(b),
        TableIoError::Io { ref source, .. } => {
            let errno = source.raw_os_error();
            os_err::<TableFileError>(e.to_string(), errno)
        }
        other => os_err::<TableFileError>(other.to_string(), None),
    }
}

/// `errno.ENOENT` (the same number on every platform Python supports).
const ENOENT: i32 = 2;

/// Runs `f`, turning a panic of the core into exception `T` instead of letting PyO3
/// raise `PanicException` (a `BaseException`) in Python.
pub fn guard<T: PyTypeInfo, R>(what: &str, f: impl FnOnce() -> PyResult<R>) -> PyResult<R> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let why = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown cause".to_string());
            Err(err::<T>(format!(
                "internal error of the radhar core in {what}: {why}; please report it"
            )))
        }
    }
}

/// Adds the exception types to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("GeometryError", py.get_type::<GeometryError>())?;
    m.add("PathError", py.get_type::<PathError>())?;
    m.add("GridError", py.get_type::<GridError>())?;
    m.add("BuildError", py.get_type::<BuildError>())?;
    m.add("QueryError", py.get_type::<QueryError>())?;
    m.add("KernelError", py.get_type::<KernelError>())?;
    m.add("MapError", py.get_type::<MapError>())?;
    m.add("TableFileError", py.get_type::<TableFileError>())?;
    Ok(())
}
