//! The shipped user mission: the EPA city cycle (UDDS, `data/udds_1hz.csv`) over the default
//! terrain, as `configs/missions/udds.toml` sets it up (docs/robustness.md, "A user mission").
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use approx::assert_relative_eq;
use std::path::PathBuf;
use suav::config::Config;
use suav::mission::{MPS_PER_MPH, Mission, SpeedTrace};

const M_PER_MILE: f64 = 1609.344;

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

#[test]
fn udds_matches_the_epa_figures() {
    let t = SpeedTrace::from_csv_path(&repo("data/udds_1hz.csv")).unwrap();
    assert_eq!(t.time_s().len(), 1370);
    assert_relative_eq!(t.duration_s(), 1369.0);
    // EPA: 7.45 mi, mean 19.59 mph, max 56.7 mph (rounded figures: half a unit of the last
    // digit).
    let miles = t.distance_m() / M_PER_MILE;
    assert!((miles - 7.45).abs() < 0.005, "{miles}");
    let mean = t.mean_speed_mps() / MPS_PER_MPH;
    assert!((mean - 19.59).abs() < 0.005, "{mean}");
    assert!((t.max_speed_mps() / MPS_PER_MPH - 56.7).abs() < 1e-9);
    // City traffic: the vehicle stands still for a good part of the cycle.
    let stopped = t.speed_mps().iter().filter(|&&v| v == 0.0).count();
    assert!(stopped > 200, "{stopped}");
}

#[test]
fn the_shipped_user_mission_builds_five_city_cycles() {
    let cfg = Config::from_file(&repo("configs/missions/udds.toml")).unwrap();
    assert_eq!(cfg.mission.repetitions, 5);
    assert_eq!(cfg.mission.sources.len(), 1);
    let m = Mission::from_config(&cfg.params, &cfg.mission).unwrap();
    let s = m.summary();
    assert_eq!(s.n_samples, 5 * 1369 + 1);
    // The stops are flown at the stall floor: the aircraft never slows below it, and its mean
    // airspeed is 12.0 m/s (docs/robustness.md, "A user mission").
    let floor = cfg.mission.stall_floor_mps;
    assert!(m.speed_mps.iter().all(|&v| v >= floor));
    assert!(
        (s.mean_speed_mps - 12.0).abs() < 0.05,
        "{}",
        s.mean_speed_mps
    );
    // The data-sufficiency study cuts it into its five cycles.
    assert_eq!(suav::robustness::blocks_in(&cfg), Some(5));
    // A lighter mission than the highway one: less motor power on average.
    let highway = Mission::build_default(&cfg.params, &Config::default().mission).unwrap();
    assert!(
        s.mean_motor_power_w < highway.summary().mean_motor_power_w,
        "{} against {}",
        s.mean_motor_power_w,
        highway.summary().mean_motor_power_w
    );
}
