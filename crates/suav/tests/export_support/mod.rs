//! What the export tests share: a solve of `configs/small.toml` and the C compiler.

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The setup and the solution of `configs/small.toml`.
pub fn small_solve() -> (suav::experiment::Setup, sdcoc::Solution) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let cfg = suav::Config::from_file(&root.join("configs/small.toml")).unwrap();
    let setup = suav::experiment::Setup::build(&cfg).unwrap();
    let sol = sdcoc::ValueIteration::new(cfg.solver.to_sdcoc().check().unwrap())
        .run(
            &setup.problem,
            &setup.grid,
            &setup.transitions,
            &mut sdcoc::solver::NoObserver,
        )
        .unwrap();
    (setup, sol)
}

/// The system C compiler (`$CC` or `cc`), if one runs.
pub fn compiler() -> Option<String> {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    Command::new(&cc)
        .arg("--version")
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|_| cc)
}

/// Compiles `dir/suav_policy.c` and `dir/harness.c` (strict C99, warnings as errors) at
/// optimisation `opt`; returns the executable.
pub fn compile(cc: &str, dir: &Path, opt: &str) -> PathBuf {
    let exe = dir.join(format!("harness{opt}"));
    let out = Command::new(cc)
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", opt])
        .arg(dir.join("suav_policy.c"))
        .arg(dir.join("harness.c"))
        .arg("-o")
        .arg(&exe)
        .arg("-lm")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "cc failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}
