#![no_main]
//! The configuration file: parse, check, and build the grid (never a panic, an abort or an
//! allocation beyond the checked limits).
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(cfg) = suav::Config::from_toml_str(text, "fuzz.toml")
        && cfg.validate().is_ok()
    {
        let _ = cfg.grid.grid(&cfg.params);
    }
});
