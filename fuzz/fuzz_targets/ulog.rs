#![no_main]
//! PX4 flight logs (ULog), read and segmented.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz.ulg");
    if let Ok(log) = suav::mission::ulog::read_ulog_bytes(data, path) {
        let _ = log.segments(10.0, 30.0);
    }
});
