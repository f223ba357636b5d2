#![no_main]
//! GPX, read as an elevation profile and as a track with times.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz.gpx");
    let _ = suav::mission::ElevationProfile::from_gpx_reader(data, path);
    let _ = suav::mission::read_gpx_track_from(data, path);
});
