//! Readers of user speed traces and elevation profiles (CSV, GPX), and one test per class of
//! bad input checking the message: the file name, the line and the reason.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use approx::assert_relative_eq;
use std::path::PathBuf;
use suav::mission::{ElevationProfile, MPS_PER_MPH, SpeedTrace, haversine_m};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("fixtures")
        .join(name)
}

fn trace_err(name: &str) -> String {
    SpeedTrace::from_csv_path(&fixture(name))
        .unwrap_err()
        .to_string()
}

fn profile_err(name: &str) -> String {
    ElevationProfile::from_path(&fixture(name))
        .unwrap_err()
        .to_string()
}

#[test]
fn csv_trace_in_mph() {
    let t = SpeedTrace::from_csv_path(&fixture("trace_mph.csv")).unwrap();
    assert_eq!(t.time_s(), &[0.0, 1.0, 2.0, 3.0, 4.0]);
    assert_relative_eq!(t.speed_mps()[2], 20.0 * MPS_PER_MPH);
    assert_relative_eq!(t.max_speed_mps(), 20.0 * MPS_PER_MPH);
}

#[test]
fn csv_trace_in_mps_with_comment_and_extra_column() {
    let t = SpeedTrace::from_csv_path(&fixture("trace_mps.csv")).unwrap();
    assert_eq!(t.speed_mps(), &[0.0, 1.0, 2.0]);
    assert_relative_eq!(t.distance_m(), 1.0);
}

#[test]
fn csv_profile() {
    let p = ElevationProfile::from_path(&fixture("profile_small.csv")).unwrap();
    assert_relative_eq!(p.length_m(), 1000.0);
    let s = p.smoothed(10.0, 0.0);
    assert_relative_eq!(s.elevation_at(250.0), 125.0, epsilon = 1e-9);
    assert_relative_eq!(
        s.gamma_deg_at(100.0),
        0.1f64.atan().to_degrees(),
        epsilon = 1e-9
    );
}

#[test]
fn gpx_profile() {
    let p = ElevationProfile::from_path(&fixture("track.gpx")).unwrap();
    // The repeated point is merged: three points.
    assert_eq!(p.elevation_m(), &[400.0, 420.0, 410.0]);
    let leg = haversine_m(36.7, -84.40, 36.7, -84.39);
    assert!((leg - 892.5).abs() < 1.0, "{leg}");
    assert_relative_eq!(p.distance_m()[2], 2.0 * leg, max_relative = 1e-9);
}

#[test]
fn missing_file() {
    let e = trace_err("no_such_file.csv");
    assert!(
        e.contains("no_such_file.csv") && e.contains("cannot read"),
        "{e}"
    );
    let e = profile_err("no_such_file.gpx");
    assert!(
        e.contains("no_such_file.gpx") && e.contains("cannot read"),
        "{e}"
    );
}

#[test]
fn empty_file() {
    let e = trace_err("empty.csv");
    assert!(e.contains("empty.csv") && e.contains("empty"), "{e}");
    let e = trace_err("header_only.csv");
    assert!(
        e.contains("header_only.csv") && e.contains("no data rows"),
        "{e}"
    );
}

#[test]
fn non_numeric_field() {
    let e = trace_err("bad_non_numeric.csv");
    assert!(
        e.contains("bad_non_numeric.csv:3") && e.contains("\"abc\" is not a number"),
        "{e}"
    );
}

#[test]
fn nan_field() {
    let e = trace_err("bad_nan.csv");
    assert!(
        e.contains("bad_nan.csv:4") && e.contains("not a finite number"),
        "{e}"
    );
}

#[test]
fn negative_speed() {
    let e = trace_err("bad_negative_speed.csv");
    assert!(
        e.contains("bad_negative_speed.csv:3") && e.contains("negative speed"),
        "{e}"
    );
}

#[test]
fn time_not_increasing() {
    let e = trace_err("bad_time_not_increasing.csv");
    assert!(
        e.contains("bad_time_not_increasing.csv:4") && e.contains("`time_s` does not increase"),
        "{e}"
    );
}

#[test]
fn distance_not_increasing() {
    let e = profile_err("bad_distance_not_increasing.csv");
    assert!(
        e.contains("bad_distance_not_increasing.csv:4")
            && e.contains("`distance_m` does not increase"),
        "{e}"
    );
}

#[test]
fn unidentified_columns() {
    let e = trace_err("bad_columns.csv");
    assert!(
        e.contains("bad_columns.csv:1") && e.contains("no `time_s` column"),
        "{e}"
    );
    let e = profile_err("bad_columns.csv");
    assert!(e.contains("no `distance_m` column"), "{e}");
}

#[test]
fn gpx_without_elevation() {
    let e = profile_err("track_no_ele.gpx");
    assert!(
        e.contains("track_no_ele.gpx") && e.contains("point 2") && e.contains("no elevation"),
        "{e}"
    );
    let e = profile_err("trace_mph.csv");
    assert!(e.contains("no `distance_m` column"), "{e}");
}
