//! Property tests of the mission builder: for any non-negative speed trace and any terrain,
//! the airspeed stays at or above the stall floor and within the acceleration limit, the motor
//! power is finite, every sample is counted in one cell, and the chain's rows sum to 1.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use proptest::prelude::*;
use sdcoc::markov::ROW_SUM_TOLERANCE;
use suav::mission::{ElevationProfile, Mission, MissionConfig, SpeedTrace};
use suav::params::SuavParams;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn mission_invariants(
        speeds in prop::collection::vec(0.0..35.0f64, 2..80),
        elev in prop::collection::vec(0.0..300.0f64, 2..20),
        spacing in 50.0..2000.0f64,
        window in 0.0..3000.0f64,
        reps in 1usize..4,
    ) {
        let n = speeds.len();
        let trace = SpeedTrace::new("p", (0..n).map(|k| 2.0 * k as f64).collect(), speeds).unwrap();
        let m_e = elev.len();
        let profile = ElevationProfile::new(
            "p",
            (0..m_e).map(|k| spacing * k as f64).collect(),
            elev,
        ).unwrap();
        let cfg = MissionConfig {
            repetitions: reps,
            terrain_smoothing_window_m: window,
            ..MissionConfig::default()
        };
        let m = Mission::build(&SuavParams::default(), &cfg, &trace, &profile).unwrap();
        prop_assert_eq!(m.len(), 2 * (n - 1) * reps + 1);
        for w in m.speed_mps.windows(2) {
            prop_assert!(w[0] >= cfg.stall_floor_mps && w[1] >= cfg.stall_floor_mps);
            prop_assert!((w[1] - w[0]).abs() <= cfg.accel_limit_mps2 * cfg.time_step_s + 1e-9);
        }
        prop_assert!(m.motor_power_w.iter().all(|p| p.is_finite()));
        prop_assert!(m.gamma_deg.iter().all(|g| g.abs() < 90.0));
        let c = m.chain(&cfg.chain).unwrap();
        let total: usize = c.cells().iter().map(|x| x.count).sum();
        prop_assert_eq!(total, m.len());
        for row in c.transitions().rows() {
            let s: f64 = row.iter().map(|&(_, p)| p).sum();
            prop_assert!((s - 1.0).abs() <= ROW_SUM_TOLERANCE);
        }
    }
}

/// The minimal failing input a CI run of `mission_invariants` found: a two-sample flight
/// that sees one climb angle (up to rounding); its chain must still be built.
#[test]
fn one_climb_angle_up_to_rounding_still_gives_a_chain() {
    let trace = SpeedTrace::new("p", vec![0.0, 2.0], vec![33.041300726849165, 0.0]).unwrap();
    let spacing = 321.9072780975982;
    let elev = vec![0.0, 37.7710411405288, 0.0, 0.0, 0.0, 0.0];
    let profile =
        ElevationProfile::new("p", (0..6).map(|k| spacing * k as f64).collect(), elev).unwrap();
    let cfg = MissionConfig {
        repetitions: 1,
        terrain_smoothing_window_m: 0.0,
        ..MissionConfig::default()
    };
    let m = Mission::build(&SuavParams::default(), &cfg, &trace, &profile).unwrap();
    let c = m.chain(&cfg.chain).unwrap();
    let total: usize = c.cells().iter().map(|x| x.count).sum();
    assert_eq!(total, m.len());
}
