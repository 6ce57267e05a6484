//! The kernel paths of the core (`radhar::kernel`): which one runs, and a switch.

use pyo3::prelude::*;

use radhar::kernel::{self as core, Kernel};

use crate::errors::{self, KernelError};

/// The name of a path as Python gets it, or `KernelError` for one this CPU lacks.
pub fn kernel_arg(name: &str) -> PyResult<Kernel> {
    Kernel::parse(name).map_err(|e| errors::err::<KernelError>(e.to_string()))
}

/// The kernel path the core runs now: "avx512", "avx2" or "portable".
#[pyfunction]
pub fn kernel() -> &'static str {
    core::active().name()
}

/// The kernel paths this CPU runs, fastest first.
#[pyfunction]
pub fn kernels() -> Vec<&'static str> {
    core::available().into_iter().map(Kernel::name).collect()
}

/// Makes every later kernel call of this process run the path `name`; raises
/// `KernelError` for an unknown name or a path this CPU lacks.
#[pyfunction]
pub fn set_kernel(name: &str) -> PyResult<()> {
    core::set_active(kernel_arg(name)?).map_err(|e| errors::err::<KernelError>(e.to_string()))
}

/// The path `RADHAR_KERNEL` asks for (None when unset); raises `KernelError` when it
/// names an unknown path or one this CPU lacks (the library then warns and runs the
/// default path; the command line refuses).
#[pyfunction]
pub fn kernel_from_env() -> PyResult<Option<&'static str>> {
    core::from_env()
        .map(|k| k.map(Kernel::name))
        .map_err(|e| errors::err::<KernelError>(e.to_string()))
}
