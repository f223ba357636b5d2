//! PX4 ULog reader: the shipped real log (a VTOL in multicopter mode, refused for forward flight),
//! the synthetic fixed-wing log (read, segmented, compared with what was written), the
//! ground-speed fallback, one test per class of bad input checking the message, and a property
//! test that no byte string panics the reader.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::needless_range_loop,
    missing_docs
)]

use proptest::prelude::*;
use std::path::{Path, PathBuf};
use suav::mission::ulog::{
    FlightLog, SYNTHETIC_FIELD_ELEVATION_M, SyntheticFlight, forward_flight_segments, read_ulog,
    read_ulog_bytes, read_ulog_bytes_with_step, write_synthetic_fixed_wing,
};

fn shipped_log() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/ulog/yule_log_sample_log_small.ulg")
}

fn synthetic(cruise_s: f64, omit: &[&str]) -> (SyntheticFlight, Vec<u8>) {
    let flight = SyntheticFlight {
        cruise_s,
        omit_topics: omit.iter().map(|s| s.to_string()).collect(),
        ..SyntheticFlight::default()
    };
    let bytes = write_synthetic_fixed_wing(&flight);
    (flight, bytes)
}

fn read_err(bytes: &[u8], name: &str) -> String {
    read_ulog_bytes(bytes, Path::new(name))
        .unwrap_err()
        .to_string()
}

#[test]
fn shipped_log_is_read_and_refused_for_forward_flight() {
    let path = shipped_log();
    let log = read_ulog(&path).unwrap();
    assert!(!log.speed_is_ground_speed, "{:?}", log.notes);
    assert!(
        log.notes
            .iter()
            .any(|n| n.contains("airspeed_validated.true_airspeed_m_s"))
    );
    // No global position in this log: altitude from the local position, said so.
    assert!(
        log.notes
            .iter()
            .any(|n| n.contains("-vehicle_local_position.z"))
    );
    // Two batteries: instance 0 used, said so.
    assert!(
        log.notes
            .iter()
            .any(|n| n.contains("battery_status.voltage_v (instance 0 of 2)"))
    );
    assert!(log.armed.as_ref().unwrap().iter().any(|&a| a));
    assert!(log.landed.is_some());
    assert!(log.electrical_power_w().is_some());
    assert!((5..=8).contains(&log.len()), "{} points", log.len());
    assert!(log.t_s.windows(2).all(|w| w[1] - w[0] == 1.0));
    let (lo, hi) = log.speed_range_mps().unwrap();
    assert!(hi < 10.0 && lo > -5.0, "{lo} {hi}");

    let msg = log.longest_segment(10.0, 5.0).unwrap_err().to_string();
    assert!(msg.contains("yule_log_sample_log_small.ulg"), "{msg}");
    assert!(
        msg.contains(
            "no forward-flight segment: airspeed never reaches the stall floor 10 m/s (range "
        ),
        "{msg}"
    );
    assert!(log.segments(10.0, 5.0).is_err());
    // At a floor below its (negative) airspeeds, the 6 s armed hover is not "forward flight" while
    // landed; whatever is left is segmented without error or panic.
    let _ = log.segments(-10.0, 0.0);
}

#[test]
fn synthetic_fixed_wing_round_trips_and_is_segmented() {
    let (flight, bytes) = synthetic(600.0, &[]);
    let log = read_ulog_bytes(&bytes, Path::new("synthetic.ulg")).unwrap();
    assert!(!log.speed_is_ground_speed);
    assert_eq!(log.step_s, 1.0);
    assert!(log.t_s.windows(2).all(|w| w[1] - w[0] == 1.0));
    let boot = flight.boot_offset_s;
    assert!((log.duration_s() - flight.duration_s()).abs() < 1.1);

    let seg = log.longest_segment(10.0, 60.0).unwrap();
    assert_eq!(log.segments(10.0, 60.0).unwrap().len(), 1);
    // Take-off roll (before lift-off) and landing roll-out (after touchdown) are cut.
    let start = seg.log_start_s - boot;
    let end = start + seg.duration_s();
    assert!(
        start >= flight.lift_off_s() && start < flight.lift_off_s() + 1.0,
        "start {start}"
    );
    assert!(
        end < flight.touchdown_s() && end > flight.touchdown_s() - 1.0,
        "end {end}"
    );
    assert_eq!(seg.t_s[0], 0.0);
    assert!(seg.armed.as_ref().unwrap().iter().all(|&a| a));
    assert!(seg.landed.as_ref().unwrap().iter().all(|&l| !l));

    let power = seg.electrical_power_w().unwrap();
    let (mut max_dv, mut max_dg, mut max_dh, mut max_dp) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..seg.len() {
        let s = flight.state_at(seg.log_start_s - boot + seg.t_s[i]);
        max_dv = max_dv.max((seg.speed_mps[i] - s.airspeed_mps).abs());
        max_dg = max_dg.max((seg.gamma_deg[i] - s.gamma_deg).abs());
        max_dh = max_dh.max((seg.altitude_m[i] - s.altitude_m).abs());
        max_dp =
            max_dp.max((power[i] - s.voltage_v * s.current_a).abs() / (s.voltage_v * s.current_a));
    }
    assert!(max_dv < 0.05, "speed off by {max_dv} m/s");
    assert!(max_dg < 0.2, "gamma off by {max_dg} deg");
    assert!(max_dh < 0.2, "altitude off by {max_dh} m");
    assert!(max_dp < 0.01, "power off by {max_dp} (relative)");
    // The cruise holds 15-25 m/s with climbs and descents of a few degrees; the take-off climb
    // is steeper.
    let (lo, hi) = seg.speed_range_mps().unwrap();
    assert!(lo >= 10.0 && hi <= 25.01, "{lo} {hi}");
    let climb = seg.gamma_deg.iter().cloned().fold(f64::MIN, f64::max);
    assert!(climb > 10.0 && climb < 20.0, "{climb}");
    assert!(
        seg.altitude_m
            .iter()
            .all(|&h| h > SYNTHETIC_FIELD_ELEVATION_M - 0.5)
    );
}

#[test]
fn synthetic_log_at_another_step() {
    let (flight, bytes) = synthetic(120.0, &[]);
    let log = read_ulog_bytes_with_step(&bytes, Path::new("s.ulg"), 0.5).unwrap();
    assert!(
        log.t_s
            .windows(2)
            .all(|w| (w[1] - w[0] - 0.5).abs() < 1e-12)
    );
    let seg = log.longest_segment(10.0, 30.0).unwrap();
    let expected = flight.touchdown_s() - flight.lift_off_s();
    assert!(
        (seg.duration_s() - expected).abs() <= 1.0,
        "{} vs {expected}",
        seg.duration_s()
    );
    assert!(read_ulog_bytes_with_step(&bytes, Path::new("s.ulg"), 0.0).is_err());
    assert!(read_ulog_bytes_with_step(&bytes, Path::new("s.ulg"), f64::NAN).is_err());
}

#[test]
fn ground_speed_fallback_is_flagged() {
    let (flight, bytes) = synthetic(300.0, &["airspeed_validated"]);
    let log = read_ulog_bytes(&bytes, Path::new("no_airspeed.ulg")).unwrap();
    assert!(log.speed_is_ground_speed);
    assert!(
        log.notes.iter().any(|n| n.contains("GROUND speed")),
        "{:?}",
        log.notes
    );
    let seg = log.longest_segment(10.0, 60.0).unwrap();
    for i in 0..seg.len() {
        let s = flight.state_at(seg.log_start_s - flight.boot_offset_s + seg.t_s[i]);
        let ground = s.airspeed_mps * s.gamma_deg.to_radians().cos();
        assert!(
            (seg.speed_mps[i] - ground).abs() < 0.05,
            "{} vs {ground}",
            seg.speed_mps[i]
        );
    }
    // The refusal message says which speed it is.
    let msg = log.longest_segment(30.0, 0.0).unwrap_err().to_string();
    assert!(
        msg.contains("ground speed never reaches the stall floor 30 m/s"),
        "{msg}"
    );
}

#[test]
fn optional_topics_omitted() {
    // No battery, arming or land detector: read, said so, segmented on speed alone.
    let (_, bytes) = synthetic(
        120.0,
        &["battery_status", "vehicle_status", "vehicle_land_detected"],
    );
    let log = read_ulog_bytes(&bytes, Path::new("bare.ulg")).unwrap();
    assert!(
        log.voltage_v.is_none() && log.current_a.is_none() && log.electrical_power_w().is_none()
    );
    assert!(log.armed.is_none() && log.landed.is_none());
    assert!(
        log.notes
            .iter()
            .any(|n| n.contains("battery_status not logged"))
    );
    assert!(!forward_flight_segments(&log, 10.0, 60.0).is_empty());
    // No velocity: gamma from the altitude rate (global altitude kept, local position dropped,
    // airspeed kept).
    let (flight, bytes) = synthetic(300.0, &["vehicle_local_position"]);
    let log = read_ulog_bytes(&bytes, Path::new("no_local.ulg")).unwrap();
    assert!(
        log.notes
            .iter()
            .any(|n| n.contains("gamma: from the altitude rate"))
    );
    let seg: FlightLog = log.longest_segment(10.0, 60.0).unwrap();
    let mid = seg.len() / 2;
    let s = flight.state_at(seg.log_start_s - flight.boot_offset_s + seg.t_s[mid]);
    assert!(
        (seg.gamma_deg[mid] - s.gamma_deg).abs() < 0.3,
        "{} vs {}",
        seg.gamma_deg[mid],
        s.gamma_deg
    );
}

#[test]
fn truncated_file_is_refused() {
    let (_, bytes) = synthetic(60.0, &[]);
    for cut in [bytes.len() - 5, 300, 10] {
        let msg = read_err(&bytes[..cut], "cut.ulg");
        assert!(
            msg.starts_with("cut.ulg: truncated ULog file"),
            "{cut}: {msg}"
        );
    }
}

#[test]
fn not_a_ulog_file_is_refused() {
    for bytes in [&b""[..], b"time_s,speed_mps\n0,1\n1,2\n", &[0u8; 64]] {
        let msg = read_err(bytes, "trace.csv");
        assert!(msg.starts_with("trace.csv: not a ULog file"), "{msg}");
    }
    let missing = read_ulog(Path::new("/nonexistent/flight.ulg"))
        .unwrap_err()
        .to_string();
    assert!(missing.contains("/nonexistent/flight.ulg"), "{missing}");
}

#[test]
fn no_speed_topic_is_refused() {
    let (_, bytes) = synthetic(60.0, &["airspeed_validated", "vehicle_local_position"]);
    let msg = read_err(&bytes, "nospeed.ulg");
    assert!(msg.starts_with("nospeed.ulg: no speed source"), "{msg}");
    for topic in [
        "airspeed_validated",
        "airspeed (",
        "vehicle_local_position",
        "vehicle_gps_position",
        "sensor_gps",
    ] {
        assert!(msg.contains(topic), "{topic}: {msg}");
    }
}

#[test]
fn no_altitude_topic_is_refused() {
    let (_, bytes) = synthetic(60.0, &["vehicle_global_position", "vehicle_local_position"]);
    let msg = read_err(&bytes, "noalt.ulg");
    assert!(msg.starts_with("noalt.ulg: no altitude source"), "{msg}");
    for topic in [
        "vehicle_global_position",
        "vehicle_local_position",
        "vehicle_air_data",
    ] {
        assert!(msg.contains(topic), "{topic}: {msg}");
    }
}

fn small_synthetic() -> &'static [u8] {
    static BYTES: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BYTES.get_or_init(|| synthetic(20.0, &[]).1)
}

proptest! {
    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..4096)) {
        let _ = read_ulog_bytes(&bytes, Path::new("random.ulg"));
    }

    #[test]
    fn random_bytes_after_the_magic_never_panic(tail in proptest::collection::vec(any::<u8>(), 0..4096)) {
        let mut bytes = b"ULog\x01\x12\x35\x01".to_vec();
        bytes.extend_from_slice(&[0u8; 8]);
        bytes.extend_from_slice(&tail);
        let _ = read_ulog_bytes(&bytes, Path::new("random.ulg"));
    }

    #[test]
    fn mutated_and_cut_logs_never_panic(
        flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..12),
        cut in any::<prop::sample::Index>(),
        in_head in any::<bool>(),
    ) {
        let mut bytes = small_synthetic().to_vec();
        // Half the cases flip bytes in the definitions (the first 600 bytes).
        let span = if in_head { bytes.len().min(600) } else { bytes.len() };
        for (at, v) in flips {
            let i = at.index(span);
            bytes[i] = v;
        }
        let keep = cut.index(bytes.len() + 1);
        let _ = read_ulog_bytes(&bytes[..keep], Path::new("mutated.ulg"));
    }
}
