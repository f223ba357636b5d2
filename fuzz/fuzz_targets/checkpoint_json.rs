#![no_main]
//! `checkpoint.json`, the record beside a solve's checkpoint: read it, compare it with itself
//! part by part, and name the parameters and solver settings that differ from the defaults
//! (what a refused `--resume` prints).
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(r) = serde_json::from_slice::<suav::output::CheckpointRecord>(data) {
        let _ = r.fingerprint.differences(&r.fingerprint);
        let json = |v: serde_json::Result<serde_json::Value>| v.unwrap_or_default();
        let _ = suav::output::differing_keys(
            "params",
            &json(serde_json::to_value(&r.params)),
            &json(serde_json::to_value(suav::params::SuavParams::default())),
            5,
        );
        let _ = suav::output::differing_keys(
            "solver",
            &json(serde_json::to_value(suav::output::SolverPart::of(
                &r.solver,
            ))),
            &json(serde_json::to_value(suav::output::SolverPart::of(
                &sdcoc::Config::default(),
            ))),
            5,
        );
        let _ = r.solver.clone().check();
    }
});
