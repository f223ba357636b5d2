#![no_main]
//! A solver checkpoint (`checkpoint.sdcoc`), resumed from: the input is the file without its
//! trailing CRC-32, which the target appends (so mutations reach the reader behind the
//! checksum), then a tiny synthetic problem is resumed from it by plain value iteration,
//! policy iteration and Gauss-Seidel at delta = 0.9, two iterations at most.
include!("resume_checkpoint.rs");

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("sdcoc-fuzz-ckpt-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let _ = resume_checkpoint(data, &dir.join("checkpoint.sdcoc"));
});
