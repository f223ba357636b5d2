#![no_main]
//! The measured power trace CSV, then its mission and chain.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = std::path::Path::new("fuzz.csv");
    if let Ok(trace) = suav::mission::OperatingTrace::from_csv_str(text, path) {
        let cfg = suav::mission::MissionConfig {
            max_samples: 20_000,
            ..Default::default()
        };
        if let Ok(m) = suav::mission::Mission::from_operating_trace(&cfg, &trace) {
            let _ = m.chain(&cfg.chain);
        }
    }
});
