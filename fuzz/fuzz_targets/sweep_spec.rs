#![no_main]
//! A sweep file (`suav sweep plan SWEEP.toml`): parse and check (the design's size included).
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = suav::sweep::SweepSpec::from_toml_str(text, "fuzz.toml");
    }
});
