//! The crate's error type.

use std::path::PathBuf;

/// Errors of the `sdcoc` crate: bad configuration, bad input data, I/O and numerical breakdown.
///
/// A physically impossible step of a problem is not an error: it is an exit of the admissible
/// set, reported by the problem's transition.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter is outside its valid range.
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Name of the parameter (field, argument).
        name: String,
        /// The offending value, as text.
        value: String,
        /// What was expected.
        reason: String,
    },
    /// Input data (a matrix, a sample sequence, a grid) is malformed.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A file was read but its content is not what was expected.
    #[error("{path}: {reason}")]
    Format {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// Value iteration produced a non-finite value (the problem's step or reward returned
    /// NaN or infinity).
    #[error("numerical breakdown at iteration {iteration}: {reason}")]
    Numerical {
        /// The iteration at which it was detected.
        iteration: usize,
        /// What happened.
        reason: String,
    },
    /// At `delta = 1` some states have infinite value: some control keeps the state
    /// admissible forever (found before a layered solve; use `delta < 1`).
    #[error(
        "the value is infinite at delta = 1 on {count} grid points (e.g. w = {example_w}, \
         x = {example_x:?}): some control keeps the state admissible forever; use delta < 1"
    )]
    InfiniteValue {
        /// How many `(x_k, w_i)` grid points.
        count: usize,
        /// An example's disturbance index `i`.
        example_w: usize,
        /// The example's grid node `k`.
        example_node: usize,
        /// The example's coordinates.
        example_x: Vec<f64>,
    },
    /// The helper thread of a layered solve's split passes stopped (it panicked) before the
    /// given pass.
    #[error("the helper thread of the split passes stopped at pass {pass}")]
    WorkerStopped {
        /// The pass (1-based) that could not be completed.
        pass: usize,
    },
    /// A checkpoint does not belong to this run: it was written by another method, with other
    /// settings, or for another problem or grid (resuming would not continue the same solve).
    #[error(
        "{path}: the checkpoint does not fit this run: its {what} is {checkpoint}, this run's is \
         {run} (resume with the checkpoint's settings, or start afresh without resuming)"
    )]
    CheckpointMismatch {
        /// The checkpoint file.
        path: PathBuf,
        /// What differs (`method`, `delta`, `interpolation`, `precision`, `epsilon`, `size`,
        /// `grid axis 0`, ...).
        what: String,
        /// The checkpoint's setting, as text.
        checkpoint: String,
        /// This run's setting, as text.
        run: String,
    },
    /// A problem, grid, chain or stored state do not fit together (sizes differ).
    #[error("mismatch: {0}")]
    Mismatch(String),
}

/// The crate's result alias.
pub type Result<T, E = Error> = std::result::Result<T, E>;
