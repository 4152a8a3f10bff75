//! The exception tree and the one mapping from failures to Python exceptions.
//!
//! ```text
//! IntentError(Exception)            base of everything this package raises
//! ├── InputError(IntentError, ValueError)    bad arguments: dtype, shape, NaN, sizes, ranges
//! └── IntentFileError(IntentError, OSError)  unreadable, corrupt or foreign files
//! ```
//!
//! The classes are made at import with `type(name, bases, namespace)` because
//! `pyo3::create_exception!` takes one base only and the input and file
//! classes need two (callers catch them as `ValueError` / `OSError` too).

use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

/// Which exception a [`Failure`] becomes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// An argument is wrong ([`InputError`](exceptions)).
    Input,
    /// A file cannot be read or written as asked.
    File,
}

/// A failure computed without the GIL; it becomes a Python exception when
/// the call returns to Python (`?` in a function returning `PyResult`).
#[derive(Clone, Debug)]
pub struct Failure {
    kind: Kind,
    message: String,
}

impl Failure {
    /// An input failure with `message`.
    pub fn input(message: impl Into<String>) -> Self {
        Self {
            kind: Kind::Input,
            message: message.into(),
        }
    }

    /// A file failure with `message`.
    pub fn file(message: impl Into<String>) -> Self {
        Self {
            kind: Kind::File,
            message: message.into(),
        }
    }

    /// A core error, with the caller's `context` (usually the argument name)
    /// in front of the core's own message.
    pub fn core(context: &str, error: intent_core::Error) -> Self {
        Self::input(format!("{context}: {error}"))
    }
}

impl From<intent_core::Error> for Failure {
    fn from(error: intent_core::Error) -> Self {
        Self::input(error.to_string())
    }
}

/// Shorthand for the results of code that runs without the GIL.
pub type Outcome<T> = Result<T, Failure>;

/// The three classes, created once per interpreter at import.
struct Classes {
    base: Py<PyType>,
    input: Py<PyType>,
    file: Py<PyType>,
}

static CLASSES: PyOnceLock<Classes> = PyOnceLock::new();

const BASE_DOC: &str = "Base class of every error raised by intent_assist.";
const INPUT_DOC: &str = "An argument is invalid: wrong dtype or shape, a NaN or infinite value, \
sizes that do not match, a value out of range, or data a model cannot explain. \
Also a ValueError.";
const FILE_DOC: &str = "A file cannot be read or written as asked: missing, unreadable, corrupt, \
truncated or of a foreign format. Also an OSError.";

fn make_class<'py>(
    py: Python<'py>,
    name: &str,
    doc: &str,
    bases: Bound<'py, PyTuple>,
) -> PyResult<Py<PyType>> {
    let namespace = PyDict::new(py);
    namespace.set_item("__doc__", doc)?;
    namespace.set_item("__module__", "intent_assist")?;
    let class = py
        .get_type::<PyType>()
        .call1((name, bases, namespace))?
        .cast_into::<PyType>()?;
    Ok(class.unbind())
}

fn classes(py: Python<'_>) -> PyResult<&Classes> {
    CLASSES.get_or_try_init(py, || {
        let exception = py.get_type::<pyo3::exceptions::PyException>();
        let base = make_class(py, "IntentError", BASE_DOC, PyTuple::new(py, [exception])?)?;
        let input = make_class(
            py,
            "InputError",
            INPUT_DOC,
            PyTuple::new(
                py,
                [
                    base.bind(py).clone(),
                    py.get_type::<pyo3::exceptions::PyValueError>(),
                ],
            )?,
        )?;
        let file = make_class(
            py,
            "IntentFileError",
            FILE_DOC,
            PyTuple::new(
                py,
                [
                    base.bind(py).clone(),
                    py.get_type::<pyo3::exceptions::PyOSError>(),
                ],
            )?,
        )?;
        Ok(Classes { base, input, file })
    })
}

/// Adds `IntentError`, `InputError` and `IntentFileError` to `module`.
pub fn register(module: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = module.py();
    let classes = classes(py)?;
    module.add("IntentError", classes.base.bind(py))?;
    module.add("InputError", classes.input.bind(py))?;
    module.add("IntentFileError", classes.file.bind(py))?;
    Ok(())
}

impl From<Failure> for PyErr {
    fn from(failure: Failure) -> Self {
        Python::attach(|py| match classes(py) {
            Ok(classes) => {
                let class = match failure.kind {
                    Kind::Input => &classes.input,
                    Kind::File => &classes.file,
                };
                PyErr::from_type(class.bind(py).clone(), failure.message)
            }
            Err(error) => error,
        })
    }
}

/// An [`InputError`] with `message`, ready to return.
pub fn input_error(message: impl Into<String>) -> PyErr {
    Failure::input(message).into()
}
