//! The `suav` binary's tests (each runs the binary of this build through `assert_cmd`), in one
//! test binary: one module per file of this folder (one binary links the crates once, where a
//! binary per file linked them for each). Run one file's tests with `cargo test -p suav-cli
//! --test integration <module>::`.

mod cli_accuracy;
mod cli_bench;
mod cli_compare;
mod cli_export;
mod cli_folders;
mod cli_inputs;
mod cli_limits;
mod cli_mission;
mod cli_mission_sources;
mod cli_models;
mod cli_prediction;
mod cli_report;
mod cli_reproduce;
mod cli_robustness;
mod cli_solve;
mod cli_sweep;
mod cli_ulog;
mod common;
