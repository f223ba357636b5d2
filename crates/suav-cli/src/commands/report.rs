//! `suav report --from DIR`: redraws the figures and rewrites `report.html` from the files of an
//! earlier run (the folder of `suav reproduce`), without solving again. The folder's manifest is
//! required and checked first; the new figures and report replace the old ones in one commit
//! (figures not drawn again are removed, every other file of the run is kept as it is).

use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `suav report`.
#[derive(Debug, Args)]
#[command(mut_arg("quiet", |a| a.help("No summary on standard error")))]
pub struct ReportArgs {
    /// The run folder (written by `suav reproduce`).
    #[arg(long)]
    pub from: PathBuf,
    /// `--quiet`: no summary on standard error.
    #[command(flatten)]
    pub quiet: crate::args::QuietArg,
    /// Overwriting files of the folder that suav did not write.
    #[command(flatten)]
    pub force: crate::args::ForceArg,
}

/// Runs `suav report`.
pub fn run(a: ReportArgs) -> Result<()> {
    if !a.from.is_dir() {
        bail!("{} is not a folder", a.from.display());
    }
    // The figures and report.html are what this command draws again: they may be missing;
    // every other file of the run must be as reproduce wrote it.
    let redrawn = |rel: &str| rel.starts_with("figures/") || rel == "report.html";
    let mut earlier = suav::output::Manifest::read(&a.from)
        .with_context(|| format!("reading the folder {}", a.from.display()))?;
    earlier.files.retain(|rel, _| !redrawn(rel));
    earlier
        .verify(&a.from)
        .with_context(|| format!("reading the folder {}", a.from.display()))?;
    if earlier.command != "reproduce" {
        bail!(
            "{} was written by `suav {}`, not `suav reproduce`: `suav report --from` redraws the \
             figures of a reproduce run",
            a.from.display(),
            earlier.command
        );
    }
    for rel in earlier
        .files
        .keys()
        .filter(|r| r.ends_with("/manifest.json"))
    {
        let sub = a.from.join(rel.trim_end_matches("/manifest.json"));
        if let Ok(m) = suav::output::Manifest::read(&sub)
            && !m.unverified.is_empty()
        {
            eprintln!(
                "warning: the solution in {} is NOT verified: its solve {}; the figures drawn \
                 from it are not verified values",
                sub.display(),
                m.unverified.join(", ")
            );
        }
    }
    let st = suav::output::Staging::begin(
        &a.from,
        suav::output::StageOptions {
            command: "reproduce".into(),
            force: a.force.force,
            inputs: Vec::new(),
        },
    )?;
    for rel in earlier.files.keys() {
        st.keep(rel)
            .with_context(|| format!("staging {}", a.from.join(rel).display()))?;
    }
    let figures = crate::figures::render_all(st.path())?;
    crate::report::write_report(st.path(), &figures)?;
    crate::io::commit(st)?;
    if !a.quiet.quiet {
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
