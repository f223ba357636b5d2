#![no_main]
//! A solution file (`solution.sdcoc`), read from a temporary file (the reader takes a path).
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("sdcoc-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("solution.sdcoc");
    if std::fs::write(&path, data).is_ok() {
        let _ = sdcoc::Solution::load(&path);
    }
});
