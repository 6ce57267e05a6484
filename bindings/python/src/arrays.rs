//! numpy input and output: shape, dtype and finiteness checks done before the core
//! sees the data, with messages that name the argument and the offending index.
//!
//! Large inputs (cell lists, masks, point clouds) are read in place when they already
//! have the right dtype and are C-contiguous; anything else is converted once by numpy.

use numpy::{
    Element, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyModule;

/// Makes the exception for a bad argument from its message.
pub type Mk = fn(String) -> PyErr;

/// The `numpy` module, imported once.
pub fn numpy(py: Python<'_>) -> PyResult<&Bound<'_, PyModule>> {
    static NUMPY: PyOnceLock<Py<PyModule>> = PyOnceLock::new();
    NUMPY
        .get_or_try_init(py, || py.import("numpy").map(Bound::unbind))
        .map(|m| m.bind(py))
}

/// `shape (a, b)` as Python writes it, for messages.
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [a] => format!("({a},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// `obj` as a C-contiguous numpy array of `T` (no copy when it already is one), or the
/// error `mk` naming `name` when numpy cannot convert it.
fn contiguous<'py, T: Element>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    mk: Mk,
) -> PyResult<Bound<'py, PyUntypedArray>> {
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        if a.is_c_contiguous() && a.dtype().is_equiv_to(&numpy::dtype::<T>(obj.py())) {
            return Ok(a.clone());
        }
    }
    let py = obj.py();
    let conv = numpy(py)?
        .call_method1("ascontiguousarray", (obj, numpy::dtype::<T>(py)))
        .map_err(|e| {
            mk(format!(
                "{name}: cannot read as an array of {}: {e}",
                std::any::type_name::<T>()
            ))
        })?;
    conv.cast_into::<PyUntypedArray>()
        .map_err(|_| mk(format!("{name}: numpy did not return an array")))
}

/// A C-contiguous float64 array of shape `(n, cols)` read from an array-like; an empty
/// sequence counts as `(0, cols)`.
pub fn float_matrix<'py>(
    obj: &Bound<'py, PyAny>,
    cols: usize,
    name: &str,
    what: &str,
    mk: Mk,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let a = contiguous::<f64>(obj, name, mk)?;
    let shape = a.shape().to_vec();
    let a = if shape.len() == 1 && shape[0] == 0 {
        a.call_method1("reshape", (0, cols))?
            .cast_into::<PyUntypedArray>()
            .map_err(PyErr::from)?
    } else {
        a
    };
    if a.ndim() != 2 || a.shape()[1] != cols {
        return Err(mk(format!(
            "{name}: array of shape {}; give shape (n, {cols}) of {what}",
            shape_str(&shape)
        )));
    }
    a.cast_into::<PyArray2<f64>>().map_err(PyErr::from)
}

/// Rows of an `(n, N)` float array-like, copied (for small inputs: vertices, paths,
/// boxes).
pub fn float_rows<const N: usize>(
    obj: &Bound<'_, PyAny>,
    name: &str,
    what: &str,
    mk: Mk,
) -> PyResult<Vec<[f64; N]>> {
    let a = float_matrix(obj, N, name, what, mk)?;
    let r = a.try_readonly().map_err(|e| mk(format!("{name}: {e}")))?;
    let s = r.as_slice().map_err(|e| mk(format!("{name}: {e}")))?;
    Ok(s.chunks_exact(N)
        .map(|c| std::array::from_fn(|k| c[k]))
        .collect())
}

/// Checks that every value is finite, naming the first that is not as `name[row, col]`.
pub fn check_finite(values: &[f64], cols: usize, name: &str, mk: Mk) -> PyResult<()> {
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(mk(format!(
            "{name}[{}, {}] = {} is not finite",
            k / cols,
            k % cols,
            values[k]
        )));
    }
    Ok(())
}

/// Calls `f` with the points of an `(n, 2)` float64 array-like [m], read in place when
/// it is already a C-contiguous float64 array.
pub fn with_points<R>(
    obj: &Bound<'_, PyAny>,
    name: &str,
    mk: Mk,
    f: impl FnOnce(&[[f64; 2]]) -> R,
) -> PyResult<R> {
    let a = float_matrix(obj, 2, name, "points [x m, y m]", mk)?;
    let r = a.try_readonly().map_err(|e| mk(format!("{name}: {e}")))?;
    let s = r.as_slice().map_err(|e| mk(format!("{name}: {e}")))?;
    Ok(f(bytemuck::cast_slice(s)))
}

/// Calls `f` with cell indices read from `obj`: in place for a C-contiguous uint32
/// array (the fast path, no copy); otherwise integers are checked and copied into `buf`
/// (its allocation is reused).
pub fn with_cells<R>(
    obj: &Bound<'_, PyAny>,
    name: &str,
    mk: Mk,
    buf: &mut Vec<u32>,
    f: impl FnOnce(&[u32]) -> R,
) -> PyResult<R> {
    if let Ok(a) = obj.cast::<PyArray1<u32>>() {
        let r = a.try_readonly().map_err(|e| mk(format!("{name}: {e}")))?;
        if let Ok(s) = r.as_slice() {
            return Ok(f(s));
        }
        buf.clear();
        buf.extend(r.as_array().iter().copied());
        return Ok(f(buf));
    }
    let py = obj.py();
    let a = numpy(py)?
        .call_method1("asarray", (obj,))
        .map_err(|e| {
            mk(format!(
                "{name}: cannot read as an array of cell indices: {e}"
            ))
        })?
        .cast_into::<PyUntypedArray>()
        .map_err(|_| mk(format!("{name}: numpy did not return an array")))?;
    if a.ndim() != 1 {
        return Err(mk(format!(
            "{name}: array of shape {}; give a 1-D array of cell indices (np.uint32)",
            shape_str(a.shape())
        )));
    }
    let kind = a.dtype().kind();
    if !(kind == b'u' || kind == b'i' || a.is_empty()) {
        return Err(mk(format!(
            "{name}: dtype {}; give integer cell indices (np.uint32 is read without a copy)",
            a.dtype()
        )));
    }
    let wide = a
        .call_method1("astype", (numpy::dtype::<i64>(py),))?
        .cast_into::<PyArray1<i64>>()?;
    let r = wide
        .try_readonly()
        .map_err(|e| mk(format!("{name}: {e}")))?;
    buf.clear();
    for (k, &c) in r.as_array().iter().enumerate() {
        let c =
            u32::try_from(c).map_err(|_| mk(format!("{name}[{k}] = {c} is not a cell index")))?;
        buf.push(c);
    }
    Ok(f(buf))
}

/// The output buffer: `out` itself when it is a writeable, C-contiguous float32 array
/// of `n` values, a new zeroed one when `None`; `QueryError` otherwise.
pub fn out_f32<'py>(
    py: Python<'py>,
    out: Option<Bound<'py, PyAny>>,
    n: usize,
    mk: Mk,
) -> PyResult<Bound<'py, PyArray1<f32>>> {
    let Some(out) = out else {
        return Ok(PyArray1::<f32>::zeros(py, n, false));
    };
    let want =
        || format!("give a writeable, C-contiguous np.float32 array of {n} values (one per path)");
    match out.cast_into::<PyArray1<f32>>() {
        Ok(a) => {
            if a.len() != n {
                return Err(mk(format!("out: holds {} values; {}", a.len(), want())));
            }
            if !a.is_c_contiguous() {
                return Err(mk(format!("out: is not C-contiguous; {}", want())));
            }
            Ok(a)
        }
        Err(e) => {
            let o = e.into_inner();
            let msg = match o.cast::<PyUntypedArray>() {
                Ok(u) => format!(
                    "out: array of dtype {} and shape {}; {}",
                    u.dtype(),
                    shape_str(u.shape()),
                    want()
                ),
                Err(_) => format!(
                    "out: {} is not a numpy array; {}",
                    o.get_type().name()?,
                    want()
                ),
            };
            Err(mk(msg))
        }
    }
}

/// Calls `f` with the values of a float32 array of length `n` (per-path values such as
/// collision-free times [s]), read in place when already C-contiguous float32;
/// non-finite values are refused.
pub fn with_f32<R>(
    obj: &Bound<'_, PyAny>,
    n: usize,
    name: &str,
    mk: Mk,
    f: impl FnOnce(&[f32]) -> R,
) -> PyResult<R> {
    let a = contiguous::<f32>(obj, name, mk)?;
    if a.ndim() != 1 || a.len() != n {
        return Err(mk(format!(
            "{name}: array of shape {}; give {n} values (one per path)",
            shape_str(a.shape())
        )));
    }
    let a = a.cast_into::<PyArray1<f32>>()?;
    let r = a.try_readonly().map_err(|e| mk(format!("{name}: {e}")))?;
    let s = r.as_slice().map_err(|e| mk(format!("{name}: {e}")))?;
    if let Some(k) = s.iter().position(|v| !v.is_finite()) {
        return Err(mk(format!("{name}[{k}] = {} is not finite", s[k])));
    }
    Ok(f(s))
}

/// Calls `f` with a row-major boolean mask of shape `(ny, nx)`, read in place when it
/// is already a C-contiguous bool array; integer masks count non-zero as occupied.
pub fn with_mask<R>(
    obj: &Bound<'_, PyAny>,
    ny: usize,
    nx: usize,
    mk: Mk,
    f: impl FnOnce(&[bool]) -> R,
) -> PyResult<R> {
    let py = obj.py();
    let a = match obj.cast::<PyUntypedArray>() {
        Ok(a) => a.clone(),
        Err(_) => numpy(py)?
            .call_method1("asarray", (obj,))
            .map_err(|e| mk(format!("mask: cannot read as an array: {e}")))?
            .cast_into::<PyUntypedArray>()
            .map_err(|_| mk("mask: numpy did not return an array".into()))?,
    };
    if a.shape() != [ny, nx] {
        return Err(mk(format!(
            "mask: array of shape {}; the grid has shape (ny, nx) = ({ny}, {nx})",
            shape_str(a.shape())
        )));
    }
    let kind = a.dtype().kind();
    let a = match kind {
        b'b' => a,
        b'u' | b'i' => a
            .call_method1("__ne__", (0,))?
            .cast_into::<PyUntypedArray>()?,
        _ => {
            return Err(mk(format!(
                "mask: dtype {}; give a bool array (True = occupied)",
                a.dtype()
            )))
        }
    };
    let a = if a.is_c_contiguous() {
        a
    } else {
        numpy(py)?
            .call_method1("ascontiguousarray", (a,))?
            .cast_into::<PyUntypedArray>()?
    };
    let a = a.cast_into::<PyArray2<bool>>()?;
    let r = a.try_readonly().map_err(|e| mk(format!("mask: {e}")))?;
    let s = r.as_slice().map_err(|e| mk(format!("mask: {e}")))?;
    Ok(f(s))
}
