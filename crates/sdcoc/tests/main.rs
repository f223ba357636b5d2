//! The sdcoc crate's integration tests, in one test binary: one module per file of this folder
//! (one binary links the crates and instantiates the library's generics once, where a binary
//! per file did it for each). Run one file's tests with `cargo test -p sdcoc --test integration
//! <module>::`.

mod absorbing;
mod checkpoint_resume;
mod fast_methods;
mod files;
mod known_answers;
mod nonuniform;
mod precision;
mod properties;
mod refine;
