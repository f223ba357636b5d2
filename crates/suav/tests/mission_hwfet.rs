//! The default mission data and the nine-fold HWFET mission (paper Section 5.1).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use approx::assert_relative_eq;
use sdcoc::markov::ROW_SUM_TOLERANCE;
use suav::mission::{ElevationProfile, MPS_PER_MPH, Mission, MissionConfig, SpeedTrace};
use suav::params::SuavParams;

const M_PER_MILE: f64 = 1609.344;

#[test]
fn hwfet_matches_the_epa_figures() {
    let t = SpeedTrace::hwfet().unwrap();
    assert_eq!(t.time_s().len(), 766);
    assert_relative_eq!(t.duration_s(), 765.0);
    // EPA: 10.26 mi, mean 48.3 mph, max 59.9 mph (rounded figures: half a unit of the last digit).
    assert!(
        (t.distance_m() / M_PER_MILE - 10.26).abs() < 0.005,
        "{}",
        t.distance_m()
    );
    assert!((t.mean_speed_mps() / MPS_PER_MPH - 48.3).abs() < 0.05);
    assert!((t.max_speed_mps() / MPS_PER_MPH - 59.9).abs() < 1e-9);
}

#[test]
fn nine_cycles_last_6885_s() {
    let t = SpeedTrace::hwfet().unwrap().repeat(9);
    assert_eq!(t.time_s().len(), 6886);
    assert_relative_eq!(t.duration_s(), 6885.0);
    let one = SpeedTrace::hwfet().unwrap();
    assert_relative_eq!(t.distance_m(), 9.0 * one.distance_m(), max_relative = 1e-12);
}

#[test]
fn terrain_profile_matches_its_readme() {
    let p = ElevationProfile::appalachian().unwrap();
    assert_eq!(p.distance_m().len(), 7345);
    assert!((p.length_m() - 220_500.0).abs() < 100.0, "{}", p.length_m());
}

#[test]
fn default_mission_and_chain() {
    let params = SuavParams::default();
    let cfg = MissionConfig::default();
    let m = Mission::build_default(&params, &cfg).unwrap();
    let s = m.summary();
    assert_eq!(s.n_samples, 6886);
    assert_relative_eq!(s.duration_s, 6885.0);
    // The default terrain is long enough for nine cycles: no back-and-forth.
    assert!(!s.back_and_forth);
    assert!(s.distance_m < s.profile_length_m);
    assert!(m.speed_mps.iter().all(|&v| v >= cfg.stall_floor_mps));
    assert!(m.motor_power_w.iter().all(|p| p.is_finite()));
    assert!(
        s.gamma_range_deg.0 < -5.0 && s.gamma_range_deg.1 > 5.0,
        "{:?}",
        s.gamma_range_deg
    );
    let c = m.chain(&cfg.chain).unwrap();
    assert_eq!(c.cells().len(), 20 * 9);
    for row in c.transitions().rows() {
        let sum: f64 = row.iter().map(|&(_, p)| p).sum();
        assert!((sum - 1.0).abs() <= ROW_SUM_TOLERANCE);
    }
    let total: usize = c.cells().iter().map(|x| x.count).sum();
    assert_eq!(total, 6886);
}

#[test]
fn gamma_zero_mission_is_level_and_one_dimensional() {
    let params = SuavParams::default();
    let cfg = MissionConfig {
        gamma_zero: true,
        ..MissionConfig::default()
    };
    let m = Mission::build_default(&params, &cfg).unwrap();
    assert!(m.gamma_deg.iter().all(|&g| g == 0.0));
    let (lo, hi) = m.summary().altitude_range_m;
    assert_relative_eq!(lo, hi);
    let c = m.chain(&cfg.chain).unwrap();
    assert_eq!(c.grid().n_axes(), 1);
    assert_eq!(c.cells().len(), 20);
}
