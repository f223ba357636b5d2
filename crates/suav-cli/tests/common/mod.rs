//! The set-up the CLI tests share: the binary, reading a JSON output, writing an input file,
//! and checking a message.

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use assert_cmd::Command;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The `suav` binary of this build.
pub fn suav() -> Command {
    Command::cargo_bin("suav").expect("binary built")
}

/// A JSON file read whole.
pub fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Asserts that `stderr` holds every needle.
pub fn has_all(stderr: &[u8], needles: &[&str]) {
    let text = String::from_utf8_lossy(stderr);
    for n in needles {
        assert!(text.contains(n), "`{n}` missing from: {text}");
    }
}
