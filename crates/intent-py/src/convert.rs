//! numpy ↔ slices: reading arguments without copying when their memory can
//! be borrowed, checking dtype, shape and finiteness with messages that name
//! the argument, and handing results back as numpy arrays without a copy.
//!
//! The conversion rule for real-valued inputs (documented in the stubs):
//! a C-contiguous `float32` or `float64` array is borrowed as it is; anything
//! else (other real dtypes, lists, non-contiguous or byte-swapped arrays) is
//! first converted with `numpy.ascontiguousarray(x, dtype=numpy.float64)`.
//! Complex, string and object data are refused. Routines whose kernels are
//! `float32` (PSD, VQ) narrow `float64` inside the call, with the GIL
//! released; a value beyond `float32`'s range then counts as infinite.
//!
//! Integer inputs (symbols) are borrowed in any integer dtype when
//! C-contiguous and checked against `0..=65535` (symbols are `u16` in the
//! core); floats are refused so that a symbol is never silently truncated.

use std::borrow::Cow;

use numpy::ndarray::Array2;
use numpy::{
    Element, IntoPyArray, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods,
    PyReadonlyArrayDyn, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyModule;

use crate::errors::{input_error, Failure, Outcome};

static NUMPY: PyOnceLock<Py<PyModule>> = PyOnceLock::new();

/// The imported `numpy` module.
pub fn numpy(py: Python<'_>) -> PyResult<&Bound<'_, PyModule>> {
    NUMPY
        .get_or_try_init(py, || py.import("numpy").map(Bound::unbind))
        .map(|m| m.bind(py))
}

/// `obj` as a numpy array (itself if it is one, else `numpy.asarray(obj)`),
/// refusing dtypes whose kind is not in `kinds`.
fn untyped<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    kinds: &[u8],
    expected: &str,
) -> PyResult<Bound<'py, PyUntypedArray>> {
    let py = obj.py();
    let array = match obj.cast::<PyUntypedArray>() {
        Ok(array) => array.clone(),
        Err(_) => numpy(py)?
            .call_method1("asarray", (obj,))
            .map_err(|e| input_error(format!("`{name}` cannot be read as an array: {e}")))?
            .cast_into::<PyUntypedArray>()
            .map_err(|_| input_error(format!("`{name}` cannot be read as an array")))?,
    };
    let dtype = array.dtype();
    if !kinds.contains(&dtype.kind()) {
        let shown = dtype.str().map(|s| s.to_string()).unwrap_or_default();
        return Err(input_error(format!(
            "`{name}` must hold {expected}, got dtype {shown}"
        )));
    }
    Ok(array)
}

/// Borrows `array` as a C-contiguous array of `T`, or `None` if it is not one.
fn borrow_as<'py, T: Element>(
    array: &Bound<'py, PyUntypedArray>,
    name: &str,
) -> PyResult<Option<PyReadonlyArrayDyn<'py, T>>> {
    if !array.is_c_contiguous() {
        return Ok(None);
    }
    match array.cast::<PyArrayDyn<T>>() {
        Ok(typed) => typed
            .try_readonly()
            .map(Some)
            .map_err(|e| input_error(format!("`{name}` cannot be borrowed: {e}"))),
        Err(_) => Ok(None),
    }
}

/// `numpy.ascontiguousarray(array, dtype=dtype)`.
fn contiguous<'py>(
    array: &Bound<'py, PyUntypedArray>,
    dtype: &str,
    name: &str,
) -> PyResult<Bound<'py, PyUntypedArray>> {
    let py = array.py();
    let kwargs = pyo3::types::PyDict::new(py);
    kwargs.set_item("dtype", dtype)?;
    numpy(py)?
        .call_method("ascontiguousarray", (array,), Some(&kwargs))
        .map_err(|e| input_error(format!("`{name}` cannot be converted to {dtype}: {e}")))?
        .cast_into::<PyUntypedArray>()
        .map_err(|_| input_error(format!("`{name}` cannot be converted to {dtype}")))
}

/// A real-valued argument, borrowed (see the module docs for the rule).
pub struct Floats<'py> {
    array: FloatArray<'py>,
    shape: Vec<usize>,
    name: String,
}

enum FloatArray<'py> {
    F32(PyReadonlyArrayDyn<'py, f32>),
    F64(PyReadonlyArrayDyn<'py, f64>),
}

/// The data of a [`Floats`], `Send`, for use without the GIL.
#[derive(Clone, Copy, Debug)]
pub enum FloatView<'a> {
    /// Borrowed `float32` data.
    F32(&'a [f32]),
    /// Borrowed `float64` data.
    F64(&'a [f64]),
}

/// Reads `obj` as a real-valued array named `name` (in messages).
pub fn floats<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Floats<'py>> {
    let array = untyped(obj, name, b"biuf", "real numbers")?;
    let shape = array.shape().to_vec();
    let read = if let Some(a) = borrow_as::<f32>(&array, name)? {
        FloatArray::F32(a)
    } else if let Some(a) = borrow_as::<f64>(&array, name)? {
        FloatArray::F64(a)
    } else {
        let converted = contiguous(&array, "float64", name)?;
        match borrow_as::<f64>(&converted, name)? {
            Some(a) => FloatArray::F64(a),
            None => {
                return Err(input_error(format!(
                    "`{name}` cannot be converted to float64"
                )))
            }
        }
    };
    Ok(Floats {
        array: read,
        shape,
        name: name.to_owned(),
    })
}

impl Floats<'_> {
    /// The array's shape.
    pub fn shape(&self) -> &[usize] {
        &self.shape
    }

    /// The data, row-major.
    pub fn view(&self) -> PyResult<FloatView<'_>> {
        let not_contiguous = |_| input_error(format!("`{}` is not contiguous", self.name));
        Ok(match &self.array {
            FloatArray::F32(a) => FloatView::F32(a.as_slice().map_err(not_contiguous)?),
            FloatArray::F64(a) => FloatView::F64(a.as_slice().map_err(not_contiguous)?),
        })
    }

    /// Checks the shape against `pattern` (`None` = any size), with the
    /// expected shape spelled `spelled` in the message.
    pub fn require(&self, pattern: &[Option<usize>], spelled: &str) -> PyResult<()> {
        require_shape(&self.name, &self.shape, pattern, spelled)
    }
}

/// Checks `shape` against `pattern` (`None` = any size).
pub fn require_shape(
    name: &str,
    shape: &[usize],
    pattern: &[Option<usize>],
    spelled: &str,
) -> PyResult<()> {
    let fits = shape.len() == pattern.len()
        && shape
            .iter()
            .zip(pattern)
            .all(|(&s, p)| p.is_none_or(|p| p == s));
    if fits {
        Ok(())
    } else {
        Err(input_error(format!(
            "`{name}` must have shape {spelled}, got {}",
            show_shape(shape)
        )))
    }
}

/// `(3, 2)` / `(5,)` / `()`.
pub fn show_shape(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The multi-index of flat position `flat` in an array of `shape`.
pub fn show_index(flat: usize, shape: &[usize]) -> String {
    let mut rest = flat;
    let mut index = vec![0usize; shape.len()];
    for (slot, &size) in index.iter_mut().zip(shape).rev() {
        if size > 0 {
            *slot = rest % size;
            rest /= size;
        }
    }
    show_shape(&index)
}

fn non_finite(name: &str, flat: usize, shape: &[usize], too_large_for_f32: bool) -> Failure {
    let what = if too_large_for_f32 {
        "a value beyond float32's range (about ±3.4e38)"
    } else {
        "a NaN or infinite value"
    };
    Failure::input(format!(
        "`{name}` holds {what} at index {}",
        show_index(flat, shape)
    ))
}

impl<'a> FloatView<'a> {
    /// The values as `f32` (borrowed for `float32` data, narrowed for
    /// `float64`), all finite.
    ///
    /// # Errors
    /// A NaN or infinite value (after narrowing), naming `name` and the
    /// multi-index in `shape`.
    pub fn to_f32(self, name: &str, shape: &[usize]) -> Outcome<Cow<'a, [f32]>> {
        match self {
            FloatView::F32(s) => {
                if let Some(i) = first_non_finite_f32(s) {
                    return Err(non_finite(name, i, shape, false));
                }
                Ok(Cow::Borrowed(s))
            }
            FloatView::F64(s) => {
                let narrowed: Vec<f32> = s.iter().map(|&v| v as f32).collect();
                if let Some(i) = first_non_finite_f32(&narrowed) {
                    return Err(non_finite(name, i, shape, s[i].is_finite()));
                }
                Ok(Cow::Owned(narrowed))
            }
        }
    }

    /// The values as `f64` (borrowed for `float64` data, widened for
    /// `float32`), all finite.
    ///
    /// # Errors
    /// As [`FloatView::to_f32`].
    pub fn to_f64(self, name: &str, shape: &[usize]) -> Outcome<Cow<'a, [f64]>> {
        let values: Cow<'a, [f64]> = match self {
            FloatView::F64(s) => Cow::Borrowed(s),
            FloatView::F32(s) => Cow::Owned(s.iter().map(|&v| f64::from(v)).collect()),
        };
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(non_finite(name, i, shape, false));
        }
        Ok(values)
    }
}

impl<'a> FloatView<'a> {
    /// The values as `f64` without a finiteness check (for the arbiter,
    /// whose contract is "NaN in, zero force and a flag out").
    pub fn to_f64_lenient(self) -> Cow<'a, [f64]> {
        match self {
            FloatView::F64(s) => Cow::Borrowed(s),
            FloatView::F32(s) => Cow::Owned(s.iter().map(|&v| f64::from(v)).collect()),
        }
    }
}

/// Reads an integer array as C-contiguous `int64` (borrowed when it is one).
pub fn i64_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, i64>> {
    let array = untyped(obj, name, b"iu", "integers")?;
    if let Some(a) = borrow_as::<i64>(&array, name)? {
        return Ok(a);
    }
    let converted = contiguous(&array, "int64", name)?;
    borrow_as::<i64>(&converted, name)?
        .ok_or_else(|| input_error(format!("`{name}` cannot be converted to int64")))
}

/// Position of the first NaN or infinity; blocks are scanned branch-free so
/// the common (all finite) case vectorises.
fn first_non_finite_f32(values: &[f32]) -> Option<usize> {
    const BLOCK: usize = 256;
    for (b, block) in values.chunks(BLOCK).enumerate() {
        if !block.iter().fold(true, |all, v| all & v.is_finite()) {
            return block
                .iter()
                .position(|v| !v.is_finite())
                .map(|i| b * BLOCK + i);
        }
    }
    None
}

/// Reads a small real-valued parameter array as finite `f64` values with
/// the GIL held (for model parameters, scenes and single states).
pub fn small_f64(
    obj: &Bound<'_, PyAny>,
    name: &str,
    pattern: &[Option<usize>],
    spelled: &str,
) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let array = floats(obj, name)?;
    array.require(pattern, spelled)?;
    let shape = array.shape().to_vec();
    let values = array.view()?.to_f64(name, &shape)?.into_owned();
    Ok((values, shape))
}

macro_rules! int_arrays {
    ($($variant:ident: $t:ty),* $(,)?) => {
        enum IntArray<'py> { $($variant(PyReadonlyArrayDyn<'py, $t>),)* }

        /// The data of an [`Ints`], `Send`, for use without the GIL.
        #[derive(Clone, Copy, Debug)]
        pub enum IntView<'a> { $(#[doc = concat!("Borrowed `", stringify!($t), "` data.")] $variant(&'a [$t]),)* }

        fn borrow_ints<'py>(array: &Bound<'py, PyUntypedArray>, name: &str) -> PyResult<Option<IntArray<'py>>> {
            $(if let Some(a) = borrow_as::<$t>(array, name)? {
                return Ok(Some(IntArray::$variant(a)));
            })*
            Ok(None)
        }

        impl IntArray<'_> {
            fn view(&self) -> Result<IntView<'_>, numpy::AsSliceError> {
                Ok(match self { $(IntArray::$variant(a) => IntView::$variant(a.as_slice()?),)* })
            }
        }

        impl<'a> IntView<'a> {
            /// Values `start..end`.
            pub fn slice(&self, start: usize, end: usize) -> IntView<'a> {
                match self { $(IntView::$variant(s) => IntView::$variant(&s[start..end]),)* }
            }

            /// Appends the values to `out` as symbols (`0..=65535`).
            ///
            /// # Errors
            /// A negative or too large value, naming `name` and its
            /// multi-index in `shape`.
            pub fn append_symbols(&self, out: &mut Vec<u16>, name: &str, shape: &[usize]) -> Outcome<()> {
                match self { $(IntView::$variant(s) => append_symbols(s, out, name, shape),)* }
            }
        }
    };
}

int_arrays!(U16: u16, I64: i64, I32: i32, U8: u8, I8: i8, I16: i16, U32: u32, U64: u64);

fn append_symbols<T>(values: &[T], out: &mut Vec<u16>, name: &str, shape: &[usize]) -> Outcome<()>
where
    T: Copy + TryInto<u16> + std::fmt::Display,
{
    out.reserve(values.len());
    for (i, &v) in values.iter().enumerate() {
        match v.try_into() {
            Ok(symbol) => out.push(symbol),
            Err(_) => {
                return Err(Failure::input(format!(
                    "`{name}` holds {v} at index {}, which is not a symbol (0 to 65535)",
                    show_index(i, shape)
                )))
            }
        }
    }
    Ok(())
}

/// An integer argument (symbols), borrowed.
pub struct Ints<'py> {
    array: IntArray<'py>,
    shape: Vec<usize>,
}

/// Reads `obj` as an integer array named `name` (in messages).
pub fn ints<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Ints<'py>> {
    let array = untyped(obj, name, b"iu", "integers (symbols)")?;
    let shape = array.shape().to_vec();
    let read = match borrow_ints(&array, name)? {
        Some(read) => read,
        None => {
            let kind = array.dtype().kind();
            let converted =
                contiguous(&array, if kind == b'u' { "uint64" } else { "int64" }, name)?;
            borrow_ints(&converted, name)?
                .ok_or_else(|| input_error(format!("`{name}` cannot be read as integers")))?
        }
    };
    Ok(Ints { array: read, shape })
}

impl Ints<'_> {
    /// The array's shape.
    pub fn shape(&self) -> &[usize] {
        &self.shape
    }

    /// The data, row-major.
    pub fn view(&self, name: &str) -> PyResult<IntView<'_>> {
        self.array
            .view()
            .map_err(|_| input_error(format!("`{name}` is not contiguous")))
    }
}

/// What `__reduce__` returns: the class, its constructor arguments and the
/// state for `__setstate__`.
pub type Reduced<'py, A> = (Bound<'py, PyAny>, A, Bound<'py, pyo3::types::PyDict>);

/// A new 1-D array that owns `values` (no copy).
pub fn array1<T: Element>(py: Python<'_>, values: Vec<T>) -> Bound<'_, PyArray1<T>> {
    PyArray1::from_vec(py, values)
}

/// A new `rows × cols` array that owns `values` (row-major, no copy).
pub fn array2<T: Element>(
    py: Python<'_>,
    values: Vec<T>,
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'_, PyArray2<T>>> {
    Array2::from_shape_vec((rows, cols), values)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| {
            pyo3::exceptions::PyRuntimeError::new_err(format!("internal shape error: {e}"))
        })
}

/// Planar points as a numpy array of shape (n, 2).
pub(crate) fn rows2(
    py: Python<'_>,
    points: impl Iterator<Item = intent_core::Vec2>,
) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let mut values = Vec::new();
    for p in points {
        values.push(p.x);
        values.push(p.y);
    }
    let n = values.len() / 2;
    array2(py, values, n, 2)
}
