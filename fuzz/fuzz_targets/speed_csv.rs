#![no_main]
//! The speed trace CSV, then the mission built from it over the built-in terrain.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = std::path::Path::new("fuzz.csv");
    if let Ok(trace) = suav::mission::SpeedTrace::from_csv_str(text, path)
        && let Ok(profile) = suav::mission::ElevationProfile::appalachian()
    {
        let cfg = suav::mission::MissionConfig {
            repetitions: 1,
            max_samples: 20_000,
            ..Default::default()
        };
        let _ = suav::mission::Mission::build(&Default::default(), &cfg, &trace, &profile);
    }
});
