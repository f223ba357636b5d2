//! The arguments several commands share, each declared once here and flattened into the
//! commands' arguments (`#[command(flatten)]`): the configuration file, runs and seed, the
//! test-sized `--quick`, the output folder with `--quiet` and `--force`,
//! `--accept-unconverged`, the solution folder read, `--json`, `--gamma-zero` and the sweep
//! folder. (The mission's sources, `--speed` ... `--loop-mission`, are
//! [`crate::commands::source::SourceArgs`].)
//!
//! A flag keeps its name, type and default everywhere it is flattened. Where a command says
//! something of its own about a shared flag (its default there, or what it means there), the
//! command's arguments say so with `#[command(mut_arg("NAME", |a| a.help("...")))]`, which
//! replaces the help text only. Flags of the same name that differ in type or default are
//! distinct flags and stay with their commands: the `--runs` of `accuracy` (per start, default
//! 200) and `robustness` (per flight, default 300) beside [`RunsArg`] (the configuration's
//! runs), `robustness --seed` (default 17, seeding the resamples too) beside [`SeedArg`],
//! `bench --epsilon` (default 1e-10) beside `solve --epsilon` (the configuration's), and the
//! `--mission` folder of `solve` and `simulate` (solved for, or flown in).

use std::path::{Path, PathBuf};

/// `--config FILE`: the configuration file (read by [`crate::io::load_config`]).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ConfigArg {
    /// Configuration file (default: the tool's defaults, the paper's setup with the SOC grid
    /// graded toward both bounds and the fuel grid toward M_FR,min).
    #[arg(long)]
    pub config: Option<PathBuf>,
}

impl ConfigArg {
    /// The file given, if any.
    pub fn path(&self) -> Option<&Path> {
        self.config.as_deref()
    }
}

/// `--runs N` with the configuration's default (`[simulation] runs`).
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct RunsArg {
    /// Number of runs (default: the configuration's, 100).
    #[arg(long)]
    pub runs: Option<usize>,
}

/// `--seed N` with the configuration's default (`[simulation] seed`).
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct SeedArg {
    /// Seed of the random streams (default: the configuration's).
    #[arg(long)]
    pub seed: Option<u64>,
}

/// `--quick`: the test-sized run of a command (what it makes smaller is the command's help).
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct QuickArg {
    /// Coarser grids and fewer runs (for tests and CI).
    #[arg(long)]
    pub quick: bool,
}

/// `--quiet` / `-q`.
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct QuietArg {
    /// No progress output.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The flag every command that writes an output folder shares.
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct ForceArg {
    /// Overwrite files in the output folder that no earlier run of suav wrote there (files not
    /// listed in its manifest.json). The run's own inputs are never overwritten.
    #[arg(long)]
    pub force: bool,
}

/// The folder a command writes: `--out DIR` and `--force`.
#[derive(Debug, Clone, clap::Args)]
pub struct OutArgs {
    /// Output folder (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// Overwriting files of the output folder that suav did not write.
    #[command(flatten)]
    pub force: ForceArg,
}

/// The output flags of a command that writes one folder and reports its progress:
/// `--quiet`, `--out DIR`, `--force`.
#[derive(Debug, Clone, clap::Args)]
pub struct OutputArgs {
    /// No progress output.
    #[command(flatten)]
    pub quiet: QuietArg,
    /// The output folder.
    #[command(flatten)]
    pub folder: OutArgs,
}

impl OutputArgs {
    /// Whether `--quiet` was given.
    pub fn quiet(&self) -> bool {
        self.quiet.quiet
    }

    /// The output folder.
    pub fn out(&self) -> &Path {
        &self.folder.out
    }

    /// The `--force` flag.
    pub fn force(&self) -> ForceArg {
        self.folder.force
    }
}

/// The `--accept-unconverged` flag of the commands that solve (solve, and on the way compare,
/// accuracy, reproduce), read by [`crate::io::check_solutions`].
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct AcceptArg {
    /// Exit 0 even when a solve on the way did not converge or its bounds are not certified
    /// (without it the command finishes and writes everything, then exits with code 3,
    /// naming the solution folders marked unverified).
    #[arg(long)]
    pub accept_unconverged: bool,
}

/// `--solution DIR`: a solution folder read.
#[derive(Debug, Clone, clap::Args)]
pub struct SolutionArg {
    /// A folder written by `suav solve`.
    #[arg(long)]
    pub solution: PathBuf,
}

/// `--json`: one JSON object on standard output.
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct JsonArg {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `--gamma-zero`: the Table 2 variant in level flight.
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct GammaZeroArg {
    /// Level flight (gamma = 0): motor power the only operating variable (Table 2 variant).
    #[arg(long)]
    pub gamma_zero: bool,
}

/// `DIR`: the sweep folder of the `suav sweep` subcommands (positional).
#[derive(Debug, Clone, clap::Args)]
pub struct SweepDirArg {
    /// The sweep folder.
    pub dir: PathBuf,
}
