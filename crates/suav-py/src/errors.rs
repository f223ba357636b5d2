//! The library's errors as Python exceptions, with the message the CLI prints (the error and
//! its sources, joined by `: `):
//!
//! - bad values, configurations, input files, folders and solver settings: `ValueError`;
//! - a file that cannot be read or written: `OSError` (`FileNotFoundError`,
//!   `PermissionError` where the OS error says so);
//! - a numerical failure of the solver (a value that is not finite, an infinite value):
//!   `ArithmeticError`;
//! - a solver worker that stopped: `RuntimeError`.

use pyo3::PyErr;
use pyo3::exceptions::{
    PyArithmeticError, PyFileNotFoundError, PyOSError, PyPermissionError, PyRuntimeError,
    PyValueError,
};

/// The message of an error and every source below it, as the CLI prints it (`{e:#}`).
pub fn chain_text(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let part = s.to_string();
        if !text.ends_with(&part) {
            text.push_str(": ");
            text.push_str(&part);
        }
        source = s.source();
    }
    text
}

fn os_error(e: &std::io::Error, text: String) -> PyErr {
    match e.kind() {
        std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(text),
        std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(text),
        _ => PyOSError::new_err(text),
    }
}

/// A solver error as a Python exception.
pub fn sdcoc_err(e: &sdcoc::Error, text: String) -> PyErr {
    use sdcoc::Error as E;
    match e {
        E::Io { source, .. } => os_error(source, text),
        E::Numerical { .. } | E::InfiniteValue { .. } => PyArithmeticError::new_err(text),
        E::WorkerStopped { .. } => PyRuntimeError::new_err(text),
        _ => PyValueError::new_err(text),
    }
}

/// A `suav` error as a Python exception.
pub fn to_py(e: suav::Error) -> PyErr {
    use suav::Error as E;
    use suav::output::OutputError as O;
    let text = chain_text(&e);
    match &e {
        E::Io { source, .. } | E::Output(O::Io { source, .. }) => os_error(source, text),
        E::Solver(s) => sdcoc_err(s, text),
        _ => PyValueError::new_err(text),
    }
}

/// A solver error (from `sdcoc` directly) as a Python exception.
pub fn from_sdcoc(e: sdcoc::Error) -> PyErr {
    let text = chain_text(&e);
    sdcoc_err(&e, text)
}

/// `Result` of the library, turned into a Python result.
pub trait IntoPy<T> {
    /// The error as a Python exception.
    fn py(self) -> pyo3::PyResult<T>;
}

impl<T> IntoPy<T> for suav::Result<T> {
    fn py(self) -> pyo3::PyResult<T> {
        self.map_err(to_py)
    }
}

impl<T> IntoPy<T> for Result<T, sdcoc::Error> {
    fn py(self) -> pyo3::PyResult<T> {
        self.map_err(from_sdcoc)
    }
}

/// An error of a library call that runs Python code on the way (a solve that can be stopped by
/// Ctrl-C inside [`suav::protocol::table2`]): the library's error, or the Python exception.
pub enum LibOrPy {
    /// The library's error.
    Lib(suav::Error),
    /// A Python exception (`KeyboardInterrupt`).
    Py(PyErr),
}

impl From<suav::Error> for LibOrPy {
    fn from(e: suav::Error) -> Self {
        Self::Lib(e)
    }
}

impl From<LibOrPy> for PyErr {
    fn from(e: LibOrPy) -> Self {
        match e {
            LibOrPy::Lib(e) => to_py(e),
            LibOrPy::Py(e) => e,
        }
    }
}
