#![no_main]
//! A chain file (`chain.json`).
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(file) = serde_json::from_slice::<sdcoc::markov::ChainFile>(data) {
        let _ = sdcoc::markov::EstimatedChain::from_file(file);
    }
});
