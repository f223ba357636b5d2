//! Output files and folders: files written atomically (a temporary file in the same folder,
//! then a rename), and output folders opened and committed through [`suav::output::Staging`]
//! (every file staged, then committed with `manifest.json` last), and the exit status of an
//! unverified solve.

use crate::args::{AcceptArg, ForceArg};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically (temporary sibling, fsync, rename;
/// [`suav::output::write_file_atomic`]).
///
/// For the tests of a run that fails part-way: when the environment variable
/// `SUAV_TEST_FAIL_WRITE` names the file (`solve.json`), the write fails as a full disk would.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(name) = std::env::var_os("SUAV_TEST_FAIL_WRITE")
        && path.file_name() == Some(name.as_os_str())
    {
        anyhow::bail!(
            "cannot write {}: failure injected by SUAV_TEST_FAIL_WRITE",
            path.display()
        );
    }
    suav::output::write_file_atomic(path, bytes)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Loads the configuration from `path`, or the tool's defaults when `None` (the paper's setup
/// with the SOC grid graded toward both bounds and the fuel grid toward M_FR,min;
/// `suav::Config::paper()` is
/// the paper's exact one).
pub fn load_config(path: Option<&Path>) -> Result<suav::Config> {
    match path {
        Some(p) => {
            let (cfg, warnings) =
                suav::Config::from_file_noted(p).context("loading the configuration")?;
            warnings.iter().for_each(|w| eprintln!("warning: {w}"));
            Ok(cfg)
        }
        None => Ok(suav::Config::default()),
    }
}

/// The input files of a run with configuration `cfg` (read from `config`, if given): the
/// configuration file and every mission source file, each with the flag that names it.
pub fn inputs_of(cfg: &suav::Config, config: Option<&Path>) -> Vec<(PathBuf, String)> {
    use suav::mission::SourceSpec;
    let mut out: Vec<(PathBuf, String)> = config
        .map(|p| (p.to_path_buf(), "--config".to_string()))
        .into_iter()
        .collect();
    for s in &cfg.mission.sources {
        match s {
            SourceSpec::SpeedElevation {
                speed, elevation, ..
            } => {
                out.extend(speed.iter().map(|p| (p.clone(), "--speed".into())));
                out.extend(elevation.iter().map(|p| (p.clone(), "--elevation".into())));
            }
            SourceSpec::GpxTrack { path, .. } => out.push((path.clone(), "--gpx-track".into())),
            SourceSpec::PowerTrace { path, .. } => {
                out.push((path.clone(), "--power-trace".into()));
            }
            SourceSpec::Px4Ulog { path, .. } => out.push((path.clone(), "--ulog".into())),
            SourceSpec::Builtin { .. } => {}
        }
    }
    out
}

/// Opens the output folder `out` of a run of `command` ([`suav::output::Staging::begin`]):
/// every file goes into its staging folder until [`commit`].
pub fn open_out(
    out: &Path,
    command: &str,
    force: ForceArg,
    inputs: Vec<(PathBuf, String)>,
) -> Result<suav::output::Staging> {
    suav::output::Staging::begin(
        out,
        suav::output::StageOptions {
            command: command.into(),
            force: force.force,
            inputs,
        },
    )
    .map_err(Into::into)
}

/// [`open_out`] for a run whose inputs are its configuration and mission sources
/// ([`inputs_of`]).
pub fn open_out_of(
    out: &Path,
    command: &str,
    force: ForceArg,
    cfg: &suav::Config,
    config: Option<&Path>,
) -> Result<suav::output::Staging> {
    open_out(out, command, force, inputs_of(cfg, config))
}

/// Commits a run's output folder without a fingerprint.
pub fn commit(st: suav::output::Staging) -> Result<()> {
    let dir = st.dir().to_path_buf();
    st.commit(None, Vec::new())
        .with_context(|| format!("writing output folder {}", dir.display()))?;
    Ok(())
}

/// Exit status of a solve that did not converge or whose bounds are not certified (its
/// solution is written, marked unverified), unless `--accept-unconverged` is given.
pub const EXIT_UNVERIFIED: u8 = 3;

/// The error of a run whose result is written but not verified; the process exits with
/// [`EXIT_UNVERIFIED`].
#[derive(Debug)]
pub struct Unverified(pub String);

impl std::fmt::Display for Unverified {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Unverified {}

/// After a run that wrote solution folders under `out` (each with its own `manifest.json`):
/// an [`Unverified`] error naming every one whose manifest marks it unverified, unless
/// `accept` (`--accept-unconverged`).
pub fn check_solutions(out: &Path, accept: AcceptArg) -> Result<()> {
    let mut found = Vec::new();
    collect_unverified(out, out, &mut found)?;
    if found.is_empty() || accept.accept_unconverged {
        return Ok(());
    }
    Err(Unverified(format!(
        "{} solution(s) not verified: {}; everything was written to {}, the solutions marked \
         unverified (pass --accept-unconverged to exit 0 with them)",
        found.len(),
        found.join("; "),
        out.display()
    ))
    .into())
}

fn collect_unverified(root: &Path, dir: &Path, found: &mut Vec<String>) -> Result<()> {
    if dir.join("solution.sdcoc").is_file() {
        let m = suav::output::Manifest::read(dir)
            .with_context(|| format!("reading the manifest of {}", dir.display()))?;
        if !m.unverified.is_empty() {
            let rel = dir.strip_prefix(root).unwrap_or(dir);
            found.push(format!("{}: {}", rel.display(), m.unverified.join(", ")));
        }
    }
    let mut subs: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("listing {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    subs.sort();
    for s in subs {
        collect_unverified(root, &s, found)?;
    }
    Ok(())
}

/// A number as JSON writes it (`1.0`, `0.21`, `null` for not a number), as the tables and
/// figure titles show the numbers they take from the JSON documents.
pub fn json_number(x: f64) -> String {
    serde_json::to_string(&x).unwrap_or_else(|_| "null".to_string())
}
