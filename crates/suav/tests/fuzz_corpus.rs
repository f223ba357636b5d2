//! Replays the fuzz corpus (`fuzz/corpus/<target>/`, the seeds and every input the fuzz
//! targets found worth keeping) through the same readers as the targets: each must give a
//! clean result or a typed error, never a panic. The fuzzing itself runs outside the test
//! suite (`bash fuzz/run.sh SECONDS`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

fn corpus(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(target);
    let mut out: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| {
            let p = e.unwrap().path();
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect();
    out.sort();
    assert!(!out.is_empty(), "{}: empty corpus", dir.display());
    out
}

fn mission_cfg() -> suav::mission::MissionConfig {
    suav::mission::MissionConfig {
        repetitions: 1,
        max_samples: 20_000,
        ..Default::default()
    }
}

#[test]
fn config_corpus() {
    for (p, b) in corpus("config") {
        if let Ok(text) = std::str::from_utf8(&b)
            && let Ok(cfg) = suav::Config::from_toml_str(text, &p.display().to_string())
            && cfg.validate().is_ok()
        {
            let _ = cfg.grid.grid(&cfg.params);
        }
    }
}

#[test]
fn mission_reader_corpora() {
    let params = suav::params::SuavParams::default();
    for (p, b) in corpus("speed_csv") {
        let Ok(text) = std::str::from_utf8(&b) else {
            continue;
        };
        if let Ok(t) = suav::mission::SpeedTrace::from_csv_str(text, &p) {
            let profile = suav::mission::ElevationProfile::appalachian().unwrap();
            let _ = suav::mission::Mission::build(&params, &mission_cfg(), &t, &profile);
        }
    }
    for (p, b) in corpus("elevation_csv") {
        let Ok(text) = std::str::from_utf8(&b) else {
            continue;
        };
        if let Ok(e) = suav::mission::ElevationProfile::from_csv_str(text, &p) {
            let trace = suav::mission::SpeedTrace::hwfet().unwrap();
            let _ = suav::mission::Mission::build(&params, &mission_cfg(), &trace, &e);
        }
    }
    for (p, b) in corpus("power_trace") {
        let Ok(text) = std::str::from_utf8(&b) else {
            continue;
        };
        if let Ok(t) = suav::mission::OperatingTrace::from_csv_str(text, &p)
            && let Ok(m) = suav::mission::Mission::from_operating_trace(&mission_cfg(), &t)
        {
            let _ = m.chain(&mission_cfg().chain);
        }
    }
    for (p, b) in corpus("gpx") {
        let _ = suav::mission::ElevationProfile::from_gpx_reader(&b[..], &p);
        let _ = suav::mission::read_gpx_track_from(&b[..], &p);
    }
    for (p, b) in corpus("ulog") {
        if let Ok(log) = suav::mission::ulog::read_ulog_bytes(&b, &p) {
            let _ = log.segments(10.0, 30.0);
        }
    }
}

#[test]
fn file_corpora() {
    for (_, b) in corpus("chain_json") {
        if let Ok(file) = serde_json::from_slice::<sdcoc::markov::ChainFile>(&b) {
            let _ = sdcoc::markov::EstimatedChain::from_file(file);
        }
    }
    for (p, _) in corpus("solution") {
        let _ = sdcoc::Solution::load(&p);
    }
}

#[test]
fn folder_record_corpora() {
    for (p, b) in corpus("sweep_spec") {
        if let Ok(text) = std::str::from_utf8(&b) {
            let _ = suav::sweep::SweepSpec::from_toml_str(text, &p.display().to_string());
        }
    }
    // each manifest against a folder of two files, as the target reads it
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("sub")).unwrap();
    std::fs::write(dir.path().join("a.txt"), "1").unwrap();
    std::fs::write(dir.path().join("sub/b.txt"), "2").unwrap();
    let mut verified = 0;
    for (_, b) in corpus("manifest") {
        std::fs::write(dir.path().join("manifest.json"), &b).unwrap();
        if let Ok(m) = suav::output::Manifest::read(dir.path()) {
            verified += usize::from(m.verify(dir.path()).is_ok());
        }
    }
    assert!(
        verified >= 1,
        "no manifest seed matches the target's folder"
    );
    for (_, b) in corpus("checkpoint_json") {
        if let Ok(r) = serde_json::from_slice::<suav::output::CheckpointRecord>(&b) {
            assert!(r.fingerprint.differences(&r.fingerprint).is_empty());
            let _ = r.solver.check();
        }
    }
}

// `resume_checkpoint`, the checkpoint target's body.
include!("../../../fuzz/fuzz_targets/resume_checkpoint.rs");

/// The checkpoint target's inputs are checkpoints without their trailing CRC-32 (the target
/// appends it); each is resumed from as the target does.
#[test]
fn checkpoint_corpus() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("checkpoint.sdcoc");
    let mut resumed = 0;
    for (_, b) in corpus("checkpoint") {
        resumed += resume_checkpoint(&b, &path);
    }
    // the seeds are real checkpoints of the three methods: each resumes with its own
    assert!(resumed >= 3, "only {resumed} seeds resumed");
}
