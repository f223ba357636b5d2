//! Output folders that always hold the files of one run, and the fingerprint of a solution.
//!
//! A run writes every file of its folder into a staging folder inside it
//! ([`Staging::begin`], [`Staging::path`]); nothing the earlier run left is touched until
//! [`Staging::commit`], which removes the old `manifest.json`, renames the staged files into
//! place, removes the files of the earlier run that this one did not write again, and writes
//! `manifest.json` last: every file with its size and SHA-256, the command, the tool version
//! and the folder format ([`Manifest`]). A run that fails, is killed or runs out of disk before
//! the commit leaves the earlier run's files and manifest as they were (its staging folder is
//! removed on error, and by the next run after a kill); a run killed during the commit leaves
//! a folder without a manifest, which every reader refuses.
//!
//! Readers require the manifest and check every listed file ([`Manifest::read_verified`]).
//!
//! A run never overwrites a file that no earlier run of the tool wrote there (one not listed in
//! the folder's manifest) unless told to ([`StageOptions::force`]), never writes over one of its
//! own inputs ([`StageOptions::inputs`]), and refuses the file system's root.
//!
//! [`Fingerprint`] is what a solution depends on, part by part (parameters, grid, chain,
//! solver settings, folder format), so a mismatch can say which part differs.

use crate::SOLUTION_FOLDER_FORMAT;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

mod fingerprint;
mod staging;

pub use fingerprint::{
    CheckpointRecord, FINGERPRINT_PARTS, Fingerprint, SolverPart, differing_keys,
};
pub use staging::{StageOptions, Staging};

/// The manifest's file name, in the folder's root.
pub const MANIFEST_FILE: &str = "manifest.json";
/// Prefix of the staging folders (`.suav-stage-<pid>`) inside an output folder.
pub const STAGE_PREFIX: &str = ".suav-stage-";
/// The lock file of an output folder: a run holds the operating system's exclusive lock on it
/// from [`Staging::begin`] to its commit or its end, so two runs never write one folder at
/// once (the lock goes with the process, also when it is killed; the empty file stays).
pub const LOCK_FILE: &str = ".suav-lock";

/// Errors of output folders: I/O, a missing, old or mismatched manifest, a file the run may
/// not overwrite.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// Reading or writing a file failed.
    #[error("{}", path.display())]
    Io {
        /// The file or folder concerned.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The folder has no manifest.
    #[error(
        "{} has no {MANIFEST_FILE}: it was not written by suav, was written by a suav older than \
         folder format {SOLUTION_FOLDER_FORMAT}, or its last run was interrupted while writing \
         it; run the command that writes it again",
        dir.display()
    )]
    NoManifest {
        /// The folder.
        dir: PathBuf,
    },
    /// The manifest cannot be read.
    #[error("{}: {reason}; run the command that writes the folder again", path.display())]
    BadManifest {
        /// The manifest file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The folder was written by an older suav.
    #[error(
        "{}: folder format {found}, written by an older suav; this build reads format {current}: \
         run the command that wrote it again (for a solution: solve again)",
        path.display()
    )]
    OlderFormat {
        /// The file that says the format (`manifest.json` or `solve.json`).
        path: PathBuf,
        /// The folder's format.
        found: u64,
        /// The format this build writes and reads.
        current: u32,
    },
    /// The folder was written by a newer suav.
    #[error(
        "{}: folder format {found}, written by a newer suav; this build reads format {current} \
         (update suav, or run the command again with this one)",
        path.display()
    )]
    NewerFormat {
        /// The manifest.
        path: PathBuf,
        /// The folder's format.
        found: u64,
        /// The format this build writes and reads.
        current: u32,
    },
    /// A listed file is missing or differs from what the manifest says.
    #[error(
        "{}: {reason}, not the file {MANIFEST_FILE} lists (the folder mixes files of different \
         runs, or was edited after it was written); run the command that writes it again",
        path.display()
    )]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// How it differs.
        reason: String,
    },
    /// The run would overwrite a file no earlier run of the tool wrote there.
    #[error(
        "{} exists and was not written by an earlier run of suav (it is not listed in {}); \
         choose another output folder, or pass --force to overwrite it",
        path.display(),
        manifest.display()
    )]
    Foreign {
        /// The file.
        path: PathBuf,
        /// The manifest that does not list it.
        manifest: PathBuf,
    },
    /// The folder holds another command's output, which the run would remove.
    #[error(
        "{} holds the output of `suav {earlier}`, which writing `suav {command}` there would \
         remove: choose another output folder, or pass --force to replace it",
        dir.display()
    )]
    OtherCommand {
        /// The folder.
        dir: PathBuf,
        /// The command of the earlier run.
        earlier: String,
        /// The command of this run.
        command: String,
    },
    /// The run would overwrite, or remove, one of its own inputs.
    #[error(
        "{} is an input of this run ({what}); writing the output folder {} would replace it: \
         choose another output folder",
        path.display(),
        dir.display()
    )]
    OwnInput {
        /// The input.
        path: PathBuf,
        /// Which input it is (the flag that named it).
        what: String,
        /// The output folder.
        dir: PathBuf,
    },
    /// Another run is writing the folder (it holds [`LOCK_FILE`]).
    #[error(
        "output folder {} is being written by another run of suav; wait until it has \
         finished, or choose another output folder",
        dir.display()
    )]
    Busy {
        /// The folder.
        dir: PathBuf,
    },
    /// The output folder is one the tool never writes into.
    #[error("output folder {}: {reason}; choose another output folder", dir.display())]
    Refused {
        /// The folder.
        dir: PathBuf,
        /// Why.
        reason: String,
    },
}

/// The result alias of this module.
pub type Result<T, E = OutputError> = std::result::Result<T, E>;

pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// One file of a manifest: its size and SHA-256.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileEntry {
    /// Size in bytes.
    pub size: u64,
    /// SHA-256 of the contents, lower-case hex.
    pub sha256: String,
}

/// Size and SHA-256 of a file, read in blocks.
pub fn hash_file(path: &Path) -> Result<FileEntry> {
    let mut f = std::fs::File::open(path).map_err(io_err(path))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut size = 0u64;
    loop {
        let n = f.read(&mut buf).map_err(io_err(path))?;
        if n == 0 {
            break;
        }
        size += n as u64;
        h.update(&buf[..n]);
    }
    Ok(FileEntry {
        size,
        sha256: hex(&h.finalize()),
    })
}

/// Whether `rel` is a path inside a folder as a manifest lists it: `/`-separated names, none
/// empty, `.` or `..`, not absolute, no NUL.
pub fn is_folder_path(rel: &str) -> bool {
    !rel.is_empty()
        && !rel.contains('\0')
        && rel
            .split('/')
            .all(|c| !c.is_empty() && c != "." && c != "..")
        && Path::new(rel)
            .components()
            .all(|c| matches!(c, std::path::Component::Normal(_)))
}

pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

pub(crate) fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// The manifest of an output folder: every file the run wrote, with its size and hash.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The folder format ([`SOLUTION_FOLDER_FORMAT`]).
    pub folder_format: u64,
    /// The tool and its version (`suav 0.1.0`).
    pub tool: String,
    /// The command that wrote the folder (`solve`, `simulate`, ...).
    pub command: String,
    /// The files, by path relative to the folder (`/`-separated), the manifest itself
    /// excluded.
    pub files: BTreeMap<String, FileEntry>,
    /// The fingerprint of the solution the folder holds, where it holds one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fingerprint: Option<Fingerprint>,
    /// Why the result is not verified (an unconverged solve, uncertified bounds); empty when
    /// it is.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub unverified: Vec<String>,
}

impl Manifest {
    /// Reads `dir/manifest.json`, refusing a folder without one, and one of another format
    /// (an older folder without a manifest but with a `solve.json` is named as older).
    pub fn read(dir: &Path) -> Result<Self> {
        let path = dir.join(MANIFEST_FILE);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(
                    older_solution_folder(dir).unwrap_or(OutputError::NoManifest {
                        dir: dir.to_path_buf(),
                    }),
                );
            }
            Err(source) => return Err(OutputError::Io { path, source }),
        };
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| OutputError::BadManifest {
                path: path.clone(),
                reason: format!("not JSON ({e})"),
            })?;
        let found = v["folder_format"]
            .as_u64()
            .ok_or_else(|| OutputError::BadManifest {
                path: path.clone(),
                reason: "no integer `folder_format`".into(),
            })?;
        match found.cmp(&u64::from(SOLUTION_FOLDER_FORMAT)) {
            std::cmp::Ordering::Less => {
                return Err(OutputError::OlderFormat {
                    path,
                    found,
                    current: SOLUTION_FOLDER_FORMAT,
                });
            }
            std::cmp::Ordering::Greater => {
                return Err(OutputError::NewerFormat {
                    path,
                    found,
                    current: SOLUTION_FOLDER_FORMAT,
                });
            }
            std::cmp::Ordering::Equal => {}
        }
        let m: Self = serde_json::from_value(v).map_err(|e| OutputError::BadManifest {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        for (rel, entry) in &m.files {
            let bad = |reason: String| OutputError::BadManifest {
                path: path.clone(),
                reason,
            };
            if !is_folder_path(rel) {
                // A run removes the files of the earlier run that it does not write again, and
                // readers hash every listed file: an entry outside the folder (`../x`, `/x`)
                // would be removed or read (`/dev/zero`) by the next run.
                return Err(bad(format!(
                    "the listed file `{}` is not a path inside the folder",
                    crate::text::truncate_lines(rel, 240)
                )));
            }
            if !(entry.sha256.len() == 64 && entry.sha256.bytes().all(|b| b.is_ascii_hexdigit())) {
                return Err(bad(format!(
                    "the SHA-256 of `{}` is not 64 hexadecimal digits",
                    crate::text::truncate_lines(rel, 240)
                )));
            }
        }
        Ok(m)
    }

    /// Checks every listed file of `dir` against its size and hash.
    pub fn verify(&self, dir: &Path) -> Result<()> {
        for (rel, entry) in &self.files {
            let path = dir.join(rel);
            // A device, a pipe or a folder where a file is listed would be read without end.
            if std::fs::metadata(&path).is_ok_and(|m| !m.is_file()) {
                return Err(OutputError::Mismatch {
                    path,
                    reason: "not a regular file".into(),
                });
            }
            let found = match hash_file(&path) {
                Ok(f) => f,
                Err(OutputError::Io { source, .. })
                    if source.kind() == std::io::ErrorKind::NotFound =>
                {
                    return Err(OutputError::Mismatch {
                        path,
                        reason: "missing".into(),
                    });
                }
                Err(e) => return Err(e),
            };
            if found.size != entry.size {
                return Err(OutputError::Mismatch {
                    path,
                    reason: format!("{} bytes where {} were written", found.size, entry.size),
                });
            }
            if found.sha256 != entry.sha256 {
                return Err(OutputError::Mismatch {
                    path,
                    reason: format!(
                        "SHA-256 {} where {} was written",
                        &found.sha256[..12],
                        &entry.sha256[..entry.sha256.len().min(12)]
                    ),
                });
            }
        }
        Ok(())
    }

    /// [`Manifest::read`] then [`Manifest::verify`].
    pub fn read_verified(dir: &Path) -> Result<Self> {
        let m = Self::read(dir)?;
        m.verify(dir)?;
        Ok(m)
    }

    /// The manifest of every file under `dir` (staging folders, temporaries and the manifest
    /// itself excluded), hashed now.
    pub fn of_tree(dir: &Path, command: &str) -> Result<Self> {
        let mut files = BTreeMap::new();
        for rel in walk(dir)? {
            if rel == MANIFEST_FILE {
                continue;
            }
            files.insert(rel.clone(), hash_file(&dir.join(&rel))?);
        }
        Ok(Self {
            folder_format: u64::from(SOLUTION_FOLDER_FORMAT),
            tool: format!("suav {}", env!("CARGO_PKG_VERSION")),
            command: command.into(),
            files,
            fingerprint: None,
            unverified: Vec::new(),
        })
    }

    /// Writes `dir/manifest.json` atomically (temporary sibling, fsync, rename).
    pub fn write(&self, dir: &Path) -> Result<()> {
        let bytes = serde_json::to_vec_pretty(self).map_err(|e| OutputError::BadManifest {
            path: dir.join(MANIFEST_FILE),
            reason: e.to_string(),
        })?;
        write_file_atomic(&dir.join(MANIFEST_FILE), &bytes)
    }
}

/// A folder of format 1 or 2 (a `solve.json` before manifests existed) named as such.
fn older_solution_folder(dir: &Path) -> Option<OutputError> {
    let path = dir.join("solve.json");
    let text = std::fs::read_to_string(&path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let found = v["folder_format"].as_u64().unwrap_or(1);
    (found < u64::from(SOLUTION_FOLDER_FORMAT)).then_some(OutputError::OlderFormat {
        path,
        found,
        current: SOLUTION_FOLDER_FORMAT,
    })
}

/// Writes `bytes` to `path` through a temporary sibling (`.<name>.<pid>.tmp`), synced and
/// renamed: a reader never sees a half-written file. The temporary is removed on error.
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().ok_or_else(|| OutputError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file path"),
    })?;
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| -> Result<()> {
        let mut f = std::fs::File::create(&tmp).map_err(io_err(&tmp))?;
        f.write_all(bytes).map_err(io_err(&tmp))?;
        f.sync_all().map_err(io_err(&tmp))?;
        std::fs::rename(&tmp, path).map_err(io_err(path))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// The files under `dir`, relative, `/`-separated, sorted; staging folders and the tool's
/// temporaries are skipped.
fn walk(dir: &Path) -> Result<Vec<String>> {
    let mut out = Vec::new();
    let mut todo = vec![(dir.to_path_buf(), String::new())];
    while let Some((abs, rel)) = todo.pop() {
        for e in std::fs::read_dir(&abs).map_err(io_err(&abs))? {
            let e = e.map_err(io_err(&abs))?;
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with(STAGE_PREFIX) || is_temporary(&name) || name == LOCK_FILE {
                continue;
            }
            let r = if rel.is_empty() {
                name
            } else {
                format!("{rel}/{name}")
            };
            let ty = e.file_type().map_err(io_err(&e.path()))?;
            if ty.is_dir() {
                todo.push((e.path(), r));
            } else {
                out.push(r);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Whether a file name is a temporary of the tool: `.<name>.<pid>.tmp` (atomic writes) or
/// `<name>.tmp<pid>` (the solver's checkpoints and solution files).
pub fn is_temporary(name: &str) -> bool {
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    if let Some(inner) = name.strip_prefix('.').and_then(|n| n.strip_suffix(".tmp"))
        && let Some((_, pid)) = inner.rsplit_once('.')
        && digits(pid)
    {
        return true;
    }
    name.rsplit_once(".tmp").is_some_and(|(_, pid)| digits(pid))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn temporaries_are_recognised() {
        assert!(is_temporary(".solve.json.1234.tmp"));
        assert!(is_temporary("checkpoint.sdcoc.tmp99"));
        assert!(!is_temporary("notes.tmp"));
        assert!(!is_temporary("my.tmpfile"));
        assert!(!is_temporary("solve.json"));
    }

    fn staged(dir: &Path, files: &[(&str, &str)], opts: StageOptions) -> Result<Manifest> {
        let s = Staging::begin(
            dir,
            StageOptions {
                command: "test".into(),
                ..opts
            },
        )?;
        for (rel, text) in files {
            let p = s.path().join(rel);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, text).unwrap();
        }
        s.commit(None, Vec::new())
    }

    #[test]
    fn a_second_run_replaces_the_first_and_removes_its_leftovers() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("out");
        staged(
            &d,
            &[("a.txt", "1"), ("sub/b.txt", "2")],
            StageOptions::default(),
        )
        .unwrap();
        Manifest::read_verified(&d).unwrap();
        let m = staged(&d, &[("a.txt", "3")], StageOptions::default()).unwrap();
        assert_eq!(m.files.len(), 1);
        assert_eq!(std::fs::read_to_string(d.join("a.txt")).unwrap(), "3");
        assert!(!d.join("sub").exists());
        Manifest::read_verified(&d).unwrap();
    }

    /// Two runs into one folder at once: the second is refused while the first holds the
    /// folder (naming the folder), and its staging folder is not
    /// touched; once the first has committed, the next run goes ahead.
    #[test]
    fn a_folder_is_written_by_one_run_at_a_time() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("out");
        let opts = || StageOptions {
            command: "test".into(),
            ..StageOptions::default()
        };
        let first = Staging::begin(&d, opts()).unwrap();
        std::fs::write(first.path().join("a.txt"), "1").unwrap();
        let err = Staging::begin(&d, opts()).unwrap_err();
        assert!(matches!(err, OutputError::Busy { .. }), "{err}");
        let msg = err.to_string();
        assert!(msg.contains(&d.display().to_string()), "{msg}");
        assert!(msg.contains("another run"), "{msg}");
        // The refused run removed nothing of the first's.
        assert!(first.path().join("a.txt").is_file());
        first.commit(None, Vec::new()).unwrap();
        assert_eq!(std::fs::read_to_string(d.join("a.txt")).unwrap(), "1");
        let m = staged(&d, &[("a.txt", "2")], StageOptions::default()).unwrap();
        assert_eq!(m.files.len(), 1, "the lock file is not listed");
        Manifest::read_verified(&d).unwrap();
        // A run that fails in a folder it created leaves no folder behind, lock included.
        let fresh = t.path().join("fresh");
        drop(Staging::begin(&fresh, opts()).unwrap());
        assert!(!fresh.exists());
    }

    /// A manifest is read as the list of files its run wrote, and the next run removes those it
    /// does not write again: an entry outside the folder (found by thinking about what the
    /// manifest fuzz target would reach) would have the next run remove a file there, and
    /// readers hash it (`/dev/zero`: without end). Such entries, and a hash that is not hex
    /// (a multi-byte one made `verify` panic slicing it), are refused; the outside file stays.
    #[test]
    fn a_manifest_listing_files_outside_its_folder_is_refused_and_removes_nothing() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("out");
        staged(&d, &[("a.txt", "1")], StageOptions::default()).unwrap();
        let victim = t.path().join("victim.txt");
        std::fs::write(&victim, "the user's").unwrap();
        let good = std::fs::read_to_string(d.join(MANIFEST_FILE)).unwrap();
        let entry = r#""a.txt": {"#;
        assert!(good.contains(entry), "{good}");
        let hash = Manifest::read(&d).unwrap().files["a.txt"].sha256.clone();
        for (rel, sha) in [
            ("../victim.txt", hash.as_str()),
            (victim.to_str().unwrap(), hash.as_str()),
            ("/dev/zero", hash.as_str()),
            ("sub/../../victim.txt", hash.as_str()),
            ("./a.txt", hash.as_str()),
            ("", hash.as_str()),
            ("a.txt", "aéééééééé"),
            ("a.txt", "abc"),
        ] {
            let text = if rel == "a.txt" {
                good.replace(&hash, sha)
            } else {
                good.replace(entry, &format!(r#""{rel}": {{"#))
            };
            std::fs::write(d.join(MANIFEST_FILE), &text).unwrap();
            let e = Manifest::read(&d).unwrap_err();
            assert!(matches!(e, OutputError::BadManifest { .. }), "{rel}: {e}");
            // the next run into the folder treats it as no manifest: the outside file stays
            let r = staged(&d, &[("b.txt", "2")], StageOptions::default());
            assert!(r.is_ok(), "{rel}: {r:?}");
            assert_eq!(std::fs::read_to_string(&victim).unwrap(), "the user's");
            std::fs::remove_file(d.join("b.txt")).unwrap();
            std::fs::write(d.join(MANIFEST_FILE), &good).unwrap();
            Manifest::read_verified(&d).unwrap();
        }
        assert!(is_folder_path("a/b.txt") && !is_folder_path("a//b") && !is_folder_path("a/"));
    }

    /// A listed file that is not a regular file (a link to a device, a folder) is refused
    /// instead of read without end.
    #[cfg(unix)]
    #[test]
    fn a_listed_file_that_is_a_device_is_refused() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("out");
        staged(&d, &[("a.txt", "1")], StageOptions::default()).unwrap();
        std::fs::remove_file(d.join("a.txt")).unwrap();
        std::os::unix::fs::symlink("/dev/zero", d.join("a.txt")).unwrap();
        let e = Manifest::read_verified(&d).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
    }

    #[test]
    fn a_dropped_run_leaves_the_earlier_one_intact() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("out");
        staged(&d, &[("a.txt", "1")], StageOptions::default()).unwrap();
        {
            let opts = StageOptions {
                command: "test".into(),
                ..StageOptions::default()
            };
            let s = Staging::begin(&d, opts).unwrap();
            std::fs::write(s.path().join("a.txt"), "2").unwrap();
        }
        assert_eq!(std::fs::read_to_string(d.join("a.txt")).unwrap(), "1");
        Manifest::read_verified(&d).unwrap();
        assert_eq!(walk(&d).unwrap(), vec!["a.txt", MANIFEST_FILE]);
    }

    #[test]
    fn foreign_files_need_force_and_inputs_are_never_written() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("out");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("a.txt"), "mine").unwrap();
        let e = staged(&d, &[("a.txt", "x")], StageOptions::default()).unwrap_err();
        assert!(matches!(e, OutputError::Foreign { .. }), "{e}");
        assert_eq!(std::fs::read_to_string(d.join("a.txt")).unwrap(), "mine");
        let input = StageOptions {
            force: true,
            inputs: vec![(d.join("a.txt"), "--config".into())],
            ..StageOptions::default()
        };
        let e = staged(&d, &[("a.txt", "x")], input).unwrap_err();
        assert!(e.to_string().contains("--config"), "{e}");
        let force = StageOptions {
            force: true,
            ..StageOptions::default()
        };
        staged(&d, &[("a.txt", "x")], force).unwrap();
        assert_eq!(std::fs::read_to_string(d.join("a.txt")).unwrap(), "x");
    }

    #[test]
    fn another_commands_folder_is_replaced_only_with_force() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("out");
        staged(&d, &[("a.txt", "1")], StageOptions::default()).unwrap();
        let other = StageOptions {
            command: "other".into(),
            ..StageOptions::default()
        };
        let e = Staging::begin(&d, other.clone()).unwrap_err();
        assert!(matches!(e, OutputError::OtherCommand { .. }), "{e}");
        let s = Staging::begin(
            &d,
            StageOptions {
                force: true,
                ..other
            },
        )
        .unwrap();
        std::fs::write(s.path().join("b.txt"), "2").unwrap();
        assert_eq!(s.commit(None, Vec::new()).unwrap().command, "other");
        assert!(!d.join("a.txt").exists());
    }

    #[test]
    fn a_tampered_file_is_named() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("out");
        staged(&d, &[("a.txt", "1")], StageOptions::default()).unwrap();
        std::fs::write(d.join("a.txt"), "2").unwrap();
        let e = Manifest::read_verified(&d).unwrap_err();
        assert!(e.to_string().contains("a.txt"), "{e}");
        std::fs::remove_file(d.join(MANIFEST_FILE)).unwrap();
        assert!(matches!(
            Manifest::read(&d).unwrap_err(),
            OutputError::NoManifest { .. }
        ));
    }

    #[test]
    fn json_differences_are_named_by_key() {
        let a = serde_json::json!({"battery": {"capacity_ah": 2.5, "n": 3}});
        let b = serde_json::json!({"battery": {"capacity_ah": 3.0, "n": 3}});
        assert_eq!(
            differing_keys("params", &a, &b, 10),
            vec!["params.battery.capacity_ah: 2.5 in the solution, 3.0 here"]
        );
    }
}
