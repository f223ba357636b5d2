//! Design studies: many configurations of the whole pipeline (mission, chain, solve, closed
//! loop), planned from a sweep file, run locally or as the shards of a Slurm job array, and
//! collected into one table (docs/sweep.md).
//!
//! - [`spec`]: the sweep file (base configuration, fixed settings, axes, design, scenarios,
//!   runs, outputs); [`design`]: full factorial, Latin hypercube and Sobol designs.
//! - [`plan`]: every point's configuration built and validated before anything runs, the plan
//!   (`plan.json`) and its manifest (`manifest.csv`: index, axis values, seed, fingerprint).
//! - [`run`]: the points of a shard run with the library's pipeline
//!   ([`crate::experiment::Setup`], [`sdcoc::solver::Executor`],
//!   [`crate::experiment::closed_loop`]), each result written atomically to its own file; a
//!   rerun skips finished points; a failed point records its error and the others go on.
//! - [`collect`]: the status, the table (CSV and JSON, units in the column names), the main
//!   effects and a markdown summary.
//! - [`slurm`]: the sbatch script of a job array whose tasks run the shards.
//!
//! Each point is the same computation as `suav solve` followed by `suav simulate` on its
//! configuration: the same solver entry point, settings, seed and runs, so a point's numbers
//! do not depend on the shard, the task or the thread count that ran it.

pub mod collect;
pub mod design;
pub mod plan;
pub mod run;
pub mod slurm;
pub mod spec;

pub use collect::{Status, Table};
pub use plan::Plan;
pub use run::{PointResult, RunObserver, Selection};
pub use spec::SweepSpec;

use std::path::PathBuf;

/// Errors of planning, running and collecting a sweep.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// The sweep file is malformed or inconsistent.
    #[error("{file}: {message}")]
    Spec {
        /// The sweep file.
        file: String,
        /// What is wrong (the key, the value, what was expected).
        message: String,
    },
    /// Points whose configuration is invalid (found while planning, before anything runs).
    #[error("{count} of {total} points are invalid:\n{}", first.join("\n"))]
    BadPoints {
        /// How many.
        count: usize,
        /// Points in the sweep.
        total: usize,
        /// The first of them: index, the axis values, the error.
        first: Vec<String>,
    },
    /// A sweep folder is missing, of another format, or inconsistent.
    #[error("{}: {message}", dir.display())]
    Folder {
        /// The folder.
        dir: PathBuf,
        /// What is wrong and what to do.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// Writing an output file failed.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// The model or its configuration refused something.
    #[error(transparent)]
    Suav(#[from] crate::Error),
}

/// The error and its sources in one line (`a: b: c`).
pub fn chain_text(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(c) = src {
        let t = c.to_string();
        if !s.contains(&t) {
            s.push_str(": ");
            s.push_str(&t);
        }
        src = c.source();
    }
    s
}

/// Opens the sweep folder `dir` (planned) for a run that replaces some of its files, `own`
/// (paths relative to `dir`; one ending in `/` stands for every file below it): the folder's
/// [`Staging`](crate::output::Staging) with the earlier runs' other files kept (the plan, the
/// collected table), and `own`'s plain files checked up front (one no earlier run of the tool
/// wrote is refused unless `force`). The caller writes its files under
/// [`Staging::path`](crate::output::Staging::path) and commits.
pub fn update(
    dir: &std::path::Path,
    force: bool,
    own: &[&str],
) -> Result<crate::output::Staging, SweepError> {
    let st = crate::output::Staging::begin(
        dir,
        crate::output::StageOptions {
            command: plan::SWEEP_COMMAND.into(),
            force,
            inputs: Vec::new(),
        },
    )?;
    let files: Vec<&str> = own.iter().copied().filter(|r| !r.ends_with('/')).collect();
    st.check(&files)?;
    let earlier: Vec<String> = st
        .earlier()
        .map(|m| m.files.keys().cloned().collect())
        .unwrap_or_default();
    for rel in earlier {
        let replaced = own.iter().any(|o| {
            if o.ends_with('/') {
                rel.starts_with(o)
            } else {
                rel == *o
            }
        });
        if !replaced {
            st.keep(&rel)?;
        }
    }
    Ok(st)
}
