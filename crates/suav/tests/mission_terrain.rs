//! Terrain following: smoothing, climb angle as the angle of the smoothed profile, and a
//! profile shorter than the mission flown back and forth.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use approx::assert_relative_eq;
use suav::mission::{ElevationProfile, Mission, MissionConfig, SpeedTrace};
use suav::params::SuavParams;

/// A ridge: up 10 % for 1 km, down 10 % for 1 km.
fn ridge() -> ElevationProfile {
    ElevationProfile::new("ridge", vec![0.0, 1000.0, 2000.0], vec![0.0, 100.0, 0.0]).unwrap()
}

#[test]
fn back_and_forth_reverses_the_climb_angle() {
    let s = ElevationProfile::new("ramp", vec![0.0, 1000.0], vec![0.0, 100.0])
        .unwrap()
        .smoothed(10.0, 0.0);
    let up = 0.1f64.atan().to_degrees();
    assert_relative_eq!(s.gamma_deg_at(500.0), up, epsilon = 1e-9);
    // Second pass: flown back, downhill.
    assert_relative_eq!(s.gamma_deg_at(1500.0), -up, epsilon = 1e-9);
    assert_relative_eq!(s.elevation_at(1500.0), 50.0, epsilon = 1e-9);
    assert_relative_eq!(s.gamma_deg_at(2500.0), up, epsilon = 1e-9);
    assert_relative_eq!(s.elevation_at(2000.0), 0.0, epsilon = 1e-9);
}

#[test]
fn smoothing_flattens_the_ridge_top() {
    let raw = ridge().smoothed(10.0, 0.0);
    let smooth = ridge().smoothed(10.0, 400.0);
    assert!(smooth.elevation_at(1000.0) < raw.elevation_at(1000.0) - 5.0);
    assert_relative_eq!(
        smooth.elevation_at(500.0),
        raw.elevation_at(500.0),
        epsilon = 1e-9
    );
}

#[test]
fn short_profile_mission_reports_back_and_forth() {
    let trace = SpeedTrace::new("steady", vec![0.0, 600.0], vec![15.0, 15.0]).unwrap();
    let cfg = MissionConfig {
        repetitions: 1,
        terrain_smoothing_window_m: 0.0,
        terrain_resample_step_m: 10.0,
        ..MissionConfig::default()
    };
    let m = Mission::build(&SuavParams::default(), &cfg, &trace, &ridge()).unwrap();
    let s = m.summary();
    // 600 s at 15 m/s = 9 km over a 2 km ridge: five passes.
    assert_relative_eq!(s.distance_m, 9000.0, epsilon = 1e-6);
    assert!(s.back_and_forth);
    assert_eq!(s.profile_passes, 5);
    let up = 0.1f64.atan().to_degrees();
    assert_relative_eq!(s.gamma_range_deg.0, -up, epsilon = 1e-9);
    assert_relative_eq!(s.gamma_range_deg.1, up, epsilon = 1e-9);
    // Climbing costs more than descending.
    let climb = m.motor_power_w[10];
    let descend = m.motor_power_w[80];
    assert!(m.gamma_deg[10] > 0.0 && m.gamma_deg[80] < 0.0);
    assert!(climb > descend);
}

#[test]
fn invalid_config_is_named() {
    let trace = SpeedTrace::hwfet().unwrap();
    let cfg = MissionConfig {
        accel_limit_mps2: -1.0,
        ..MissionConfig::default()
    };
    let e = Mission::build(&SuavParams::default(), &cfg, &trace, &ridge())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("mission.accel_limit_mps2") && e.contains("-1"),
        "{e}"
    );
}
