//! Output files, written atomically: a temporary file in the same folder, then a rename, so a
//! reader never sees a half-written file and a failed run leaves the earlier file intact.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically (temporary sibling file, fsync, rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .with_context(|| format!("{} is not a file path", path.display()))?;
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| -> Result<()> {
        let mut f = std::fs::File::create(&tmp)
            .with_context(|| format!("cannot create {}", tmp.display()))?;
        f.write_all(bytes)
            .with_context(|| format!("cannot write {}", tmp.display()))?;
        f.sync_all()
            .with_context(|| format!("cannot sync {}", tmp.display()))?;
        std::fs::rename(&tmp, path)
            .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Loads the configuration from `path`, or the tool's defaults when `None` (the paper's setup
/// with the SOC and fuel grids graded toward SOC_min and M_FR,min; `suav::Config::paper()` is
/// the paper's exact one).
pub fn load_config(path: Option<&Path>) -> Result<suav::Config> {
    match path {
        Some(p) => {
            let (cfg, warnings) = suav::Config::from_file_noted(p)
                .with_context(|| format!("loading configuration {}", p.display()))?;
            warnings.iter().for_each(|w| eprintln!("warning: {w}"));
            Ok(cfg)
        }
        None => Ok(suav::Config::default()),
    }
}
