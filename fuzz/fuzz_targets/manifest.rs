#![no_main]
//! An output folder's `manifest.json` (a solution folder's, a sweep folder's, every output
//! folder's): read it, then check the listed files against a folder holding two files.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("suav-fuzz-manifest-{}", std::process::id()));
    if !dir.join("sub").is_dir() {
        let _ = std::fs::create_dir_all(dir.join("sub"));
        let _ = std::fs::write(dir.join("a.txt"), "1");
        let _ = std::fs::write(dir.join("sub/b.txt"), "2");
    }
    if std::fs::write(dir.join("manifest.json"), data).is_ok()
        && let Ok(m) = suav::output::Manifest::read(&dir)
    {
        let _ = m.verify(&dir);
    }
});
