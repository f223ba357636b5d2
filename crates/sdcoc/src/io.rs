//! The crate's binary container format and atomic writes (solutions and checkpoints of the
//! value iteration of paper Section 4).
//!
//! # Format (version 1)
//!
//! All integers and floats little-endian.
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic: `SDCOCSOL` (solution) or `SDCOCCKP` (checkpoint) |
//! | 4 | format version, `u32` (= [`FORMAT_VERSION`]) |
//! | 8 | length `L` of the metadata, `u64` |
//! | `L` | metadata: a UTF-8 JSON object; its `"arrays"` member lists `{"name", "len"}` in file order |
//! | `8 * sum(len)` | the arrays, `f64` each, in the listed order |
//! | 4 | CRC32 (IEEE) of all preceding bytes, `u32` |
//!
//! A file that is truncated, has trailing bytes, a wrong magic or version, or whose checksum
//! does not match is refused with an error naming the file. Files are written to a temporary
//! file in the same directory and renamed into place, so a crash never leaves a half-written
//! file under the final name.

use crate::{Error, Result};
use serde_json::Value;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Version of the container format written by this crate.
pub const FORMAT_VERSION: u32 = 1;

/// A container read back: metadata and named arrays.
#[derive(Debug, Clone)]
pub(crate) struct Container {
    pub meta: Value,
    pub arrays: Vec<(String, Vec<f64>)>,
}

impl Container {
    /// Removes and returns the named array.
    pub fn take(&mut self, path: &Path, name: &str) -> Result<Vec<f64>> {
        match self.arrays.iter().position(|(n, _)| n == name) {
            Some(k) => Ok(self.arrays.swap_remove(k).1),
            None => Err(Error::Format {
                path: path.to_path_buf(),
                reason: format!("array `{name}` is missing"),
            }),
        }
    }
}

fn io_err(path: &Path, source: std::io::Error) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn temp_path(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(format!(".tmp{}", std::process::id()));
    path.with_file_name(name)
}

/// Removes the temporary files that atomic writes of `path` by other processes left behind
/// (`<name>.tmp<pid>`, as [`write_atomic`] names them): a run killed between creating its
/// temporary file and renaming it leaves one. Only names of exactly that form are touched;
/// returns how many were removed. Checkpoint writers call it before every write, since a
/// killed solve is the usual way a checkpoint's temporary is left.
pub(crate) fn remove_stale_temporaries(path: &Path) -> usize {
    let (Some(dir), Some(name)) = (path.parent(), path.file_name().and_then(|n| n.to_str())) else {
        return 0;
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    let prefix = format!("{name}.tmp");
    let own = std::process::id().to_string();
    let mut removed = 0;
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(pid) = file.to_str().and_then(|f| f.strip_prefix(&prefix)) else {
            continue;
        };
        let stale = !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()) && pid != own;
        if stale
            && entry.file_type().is_ok_and(|t| t.is_file())
            && fs::remove_file(entry.path()).is_ok()
        {
            removed += 1;
        }
    }
    removed
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, synced, then
/// renamed over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |f| f.write_all(bytes))
}

/// Atomic write through a callback that writes the whole content to the temporary file.
pub(crate) fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut fs::File) -> std::io::Result<()>,
) -> Result<()> {
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        write(&mut f)?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(io_err(path, e));
    }
    Ok(())
}

/// Writes a container atomically.
pub(crate) fn write_container(
    path: &Path,
    magic: &[u8; 8],
    mut meta: Value,
    arrays: &[(&str, &[f64])],
) -> Result<()> {
    let list: Vec<Value> = arrays
        .iter()
        .map(|(n, a)| serde_json::json!({"name": n, "len": a.len()}))
        .collect();
    match meta.as_object_mut() {
        Some(obj) => {
            obj.insert("arrays".into(), Value::Array(list));
        }
        None => {
            return Err(Error::InvalidInput(
                "container metadata must be a JSON object".into(),
            ));
        }
    }
    let json = serde_json::to_vec(&meta).map_err(|e| Error::Format {
        path: path.to_path_buf(),
        reason: format!("cannot encode metadata: {e}"),
    })?;
    let total: usize = arrays.iter().map(|(_, a)| a.len()).sum();
    let mut buf = Vec::with_capacity(24 + json.len() + 8 * total);
    buf.extend_from_slice(magic);
    buf.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    buf.extend_from_slice(&(json.len() as u64).to_le_bytes());
    buf.extend_from_slice(&json);
    for (_, a) in arrays {
        for x in a.iter() {
            buf.extend_from_slice(&x.to_le_bytes());
        }
    }
    let crc = crc32fast::hash(&buf);
    buf.extend_from_slice(&crc.to_le_bytes());
    write_atomic(path, &buf)
}

/// Reads and verifies a container.
pub(crate) fn read_container(path: &Path, magic: &[u8; 8]) -> Result<Container> {
    let bytes = fs::read(path).map_err(|e| io_err(path, e))?;
    let bad = |reason: String| Error::Format {
        path: path.to_path_buf(),
        reason,
    };
    if bytes.len() < 24 {
        return Err(bad(format!(
            "file is truncated ({} bytes, shorter than the header)",
            bytes.len()
        )));
    }
    if &bytes[..8] != magic {
        return Err(bad(format!(
            "wrong magic {:?}, expected {:?}",
            String::from_utf8_lossy(&bytes[..8]),
            String::from_utf8_lossy(magic)
        )));
    }
    let le_u32 = |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    let version = le_u32(&bytes[8..12]);
    if version != FORMAT_VERSION {
        return Err(bad(format!(
            "format version {version} is not supported (this build reads {FORMAT_VERSION})"
        )));
    }
    let (body, tail) = bytes.split_at(bytes.len() - 4);
    let stored = le_u32(tail);
    let mut len8 = [0u8; 8];
    len8.copy_from_slice(&bytes[12..20]);
    let meta_len = u64::from_le_bytes(len8);
    if meta_len > (body.len() - 20) as u64 {
        return Err(bad("file is truncated (metadata runs past the end)".into()));
    }
    if crc32fast::hash(body) != stored {
        return Err(bad(
            "checksum mismatch: the file is truncated or altered".into()
        ));
    }
    let meta_end = 20 + meta_len as usize;
    let meta: Value = serde_json::from_slice(&body[20..meta_end])
        .map_err(|e| bad(format!("metadata is not valid JSON: {e}")))?;
    let list = meta
        .get("arrays")
        .and_then(Value::as_array)
        .ok_or_else(|| bad("metadata lacks the array list".into()))?;
    let mut arrays = Vec::with_capacity(list.len());
    let mut pos = meta_end;
    for item in list {
        let name = item
            .get("name")
            .and_then(Value::as_str)
            .ok_or_else(|| bad("array entry without a name".into()))?;
        let len = item
            .get("len")
            .and_then(Value::as_u64)
            .ok_or_else(|| bad(format!("array `{name}` without a length")))?
            as usize;
        let end = len
            .checked_mul(8)
            .and_then(|b| b.checked_add(pos))
            .filter(|&e| e <= body.len())
            .ok_or_else(|| bad(format!("file is truncated inside array `{name}`")))?;
        let a: Vec<f64> = body[pos..end]
            .chunks_exact(8)
            .map(|c| {
                let mut b = [0u8; 8];
                b.copy_from_slice(c);
                f64::from_le_bytes(b)
            })
            .collect();
        arrays.push((name.to_string(), a));
        pos = end;
    }
    if pos != body.len() {
        return Err(bad(format!(
            "{} unexpected bytes after the arrays",
            body.len() - pos
        )));
    }
    Ok(Container { meta, arrays })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roundtrip_and_refusals() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.bin");
        let a = [1.0, -2.5, f64::MIN_POSITIVE];
        write_container(
            &p,
            b"SDCOCSOL",
            serde_json::json!({"x": 1}),
            &[("a", &a), ("b", &[])],
        )
        .unwrap();
        let mut c = read_container(&p, b"SDCOCSOL").unwrap();
        assert_eq!(c.meta["x"], 1);
        assert_eq!(c.take(&p, "a").unwrap(), a.to_vec());
        assert!(c.take(&p, "zzz").is_err());
        assert!(read_container(&p, b"SDCOCCKP").is_err());
        let bytes = fs::read(&p).unwrap();
        // truncated
        fs::write(&p, &bytes[..bytes.len() - 9]).unwrap();
        let e = read_container(&p, b"SDCOCSOL").unwrap_err().to_string();
        assert!(e.contains("c.bin"), "{e}");
        // altered
        let mut alt = bytes.clone();
        let k = alt.len() - 10;
        alt[k] ^= 1;
        fs::write(&p, &alt).unwrap();
        let e = read_container(&p, b"SDCOCSOL").unwrap_err().to_string();
        assert!(e.contains("checksum") && e.contains("c.bin"), "{e}");
        // no temp file left behind
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
