//! The crate's error type.

use std::path::PathBuf;

/// Errors of the `suav` crate: bad configuration, bad input data and I/O.
///
/// A demand the powertrain cannot meet is not an error but a [`crate::components::Limit`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter is outside its valid range.
    #[error("invalid value for `{name}`: {value} ({expected})")]
    InvalidParameter {
        /// Dotted key of the parameter in the configuration file (`params.battery.n_cells`).
        name: String,
        /// The offending value, as text.
        value: String,
        /// What was expected.
        expected: String,
    },
    /// A configuration file could not be parsed (syntax, unknown key, wrong type).
    #[error("{file}: {message}")]
    Config {
        /// The file, or `<string>` when parsed from memory.
        file: String,
        /// The parser's message (it names the key and the line).
        message: String,
    },
    /// A data file (speed trace, elevation profile) is malformed.
    #[error("{}{}: {reason}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Input {
        /// The file concerned.
        file: PathBuf,
        /// The 1-based line number, where one applies.
        line: Option<usize>,
        /// What is wrong.
        reason: String,
    },
    /// Reading or writing a file failed (the OS error is its `source`, printed once by
    /// whoever prints the chain).
    #[error("{}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A mission sample demands what the powertrain cannot deliver.
    #[error("mission sample {sample} (t = {t_s} s): {limit}")]
    MissionLimit {
        /// Index of the sample.
        sample: usize,
        /// Its time \[s\].
        t_s: f64,
        /// The limit hit.
        #[source]
        limit: crate::components::Limit,
    },
    /// An error of the generic solver crate.
    #[error(transparent)]
    Solver(#[from] sdcoc::Error),
    /// An output folder could not be written or read (its manifest, staging).
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
}

/// The crate's result alias.
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub use crate::text::{show, truncate_lines};
