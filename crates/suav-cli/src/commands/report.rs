//! `suav report --from DIR`: redraws the figures and rewrites `report.html` from the files of an
//! earlier run (the folder of `suav reproduce`), without solving again.

use anyhow::{Result, bail};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `suav report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The run folder (written by `suav reproduce`).
    #[arg(long)]
    pub from: PathBuf,
    /// No summary on standard error.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Runs `suav report`.
pub fn run(a: ReportArgs) -> Result<()> {
    if !a.from.is_dir() {
        bail!("{} is not a folder", a.from.display());
    }
    let figures = crate::figures::render_all(&a.from)?;
    crate::report::write_report(&a.from, &figures)?;
    if !a.quiet {
        let drawn = figures.iter().filter(|f| f.missing.is_none()).count();
        let missing: Vec<&str> = figures
            .iter()
            .filter(|f| f.missing.is_some())
            .map(|f| f.name.as_str())
            .collect();
        eprintln!(
            "{drawn} figures in {}; report {}",
            crate::figures::figures_dir(&a.from).display(),
            a.from.join("report.html").display()
        );
        if !missing.is_empty() {
            eprintln!("  not drawn (input absent): {}", missing.join(", "));
        }
    }
    Ok(())
}
