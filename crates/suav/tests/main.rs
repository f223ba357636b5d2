//! The suav crate's integration tests, in one test binary: one module per file of this folder
//! (one binary links the crates and instantiates the library's generics once, where a binary
//! per file did it for each). Run one file's tests with `cargo test -p suav --test integration
//! <module>::`.

mod compare;
mod export_c;
mod export_lookahead;
mod export_support;
mod fuzz_corpus;
mod inputs_config;
mod inputs_props;
mod inputs_readers;
mod mission_hwfet;
mod mission_props;
mod mission_readers;
mod mission_terrain;
mod mission_udds;
mod mission_ulog;
mod replay_measured;
