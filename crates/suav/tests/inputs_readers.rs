//! Issue 16, "unclear or wrong messages", on the mission readers: semicolon- or tab-delimited
//! CSV and decimal commas get a hint, GPX errors name the line and the point, a GPX file is
//! read as GPX whatever its name, and a file is read up to a size only.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use suav::mission::{ElevationProfile, OperatingTrace, SpeedTrace, read_gpx_track_from};

fn speed_err(text: &str) -> String {
    SpeedTrace::from_csv_str(text, Path::new("s.csv"))
        .unwrap_err()
        .to_string()
}

#[test]
fn semicolons_tabs_and_decimal_commas_are_named() {
    // the classes, each with the hint
    for (text, needles) in [
        (
            "time_s;speed_mps\n0;15\n1;16\n",
            vec!["s.csv:1", "looks semicolon-delimited; expected comma"],
        ),
        (
            "time_s;speed_mps\n0;15,5\n1;16,25\n",
            vec!["s.csv:1", "semicolon-delimited with decimal commas"],
        ),
        (
            "time_s\tspeed_mps\n0\t15\n1\t16\n",
            vec!["s.csv:1", "looks tab-delimited; expected comma"],
        ),
        (
            "time_s,speed_mps\n0,15,5\n1,16,5\n",
            vec!["s.csv:2", "decimal commas? expected a decimal point"],
        ),
        (
            "time_s,speed_mps\n0,15\n1;16\n",
            vec!["s.csv:3", "looks semicolon-delimited"],
        ),
        (
            "time_s,speed_mps\n0,\"15,5\"\n1,16\n",
            vec!["s.csv:2", "a decimal comma? expected a decimal point"],
        ),
    ] {
        let e = speed_err(text);
        for n in needles {
            assert!(e.contains(n), "{text:?}: `{n}` missing from: {e}");
        }
    }
    // the same hints in the other CSV readers
    let e = ElevationProfile::from_csv_str("distance_m;elevation_m\n0;1\n", Path::new("e.csv"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("e.csv:1") && e.contains("semicolon"), "{e}");
    let e = OperatingTrace::from_csv_str(
        "time_s\tmotor_power_w\tgamma_deg\n0\t1\t0\n",
        Path::new("p.csv"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("p.csv:1") && e.contains("tab-delimited"), "{e}");
    // a plain comma file is unaffected
    SpeedTrace::from_csv_str("time_s,speed_mps\n0,15.5\n1,16\n", Path::new("s.csv")).unwrap();
}

#[test]
fn long_fields_are_cut_in_messages() {
    let long = "x".repeat(100_000);
    let e = speed_err(&format!("time_s,speed_mps\n0,{long}\n1,2\n"));
    assert!(e.len() < 1000, "{} bytes", e.len());
    let e = speed_err(&format!("time_s,{long}\n0,1\n1,2\n"));
    assert!(e.len() < 1000, "{} bytes", e.len());
}

const HEAD: &str = "<?xml version=\"1.0\"?>\n<gpx version=\"1.1\" creator=\"t\">\n<trk><trkseg>\n";
const TAIL: &str = "</trkseg></trk>\n</gpx>\n";

fn track(points: &[(&str, &str, &str, &str)]) -> String {
    let mut s = String::from(HEAD);
    for (lat, lon, ele, time) in points {
        s.push_str(&format!("<trkpt lat=\"{lat}\" lon=\"{lon}\">"));
        if !ele.is_empty() {
            s.push_str(&format!("<ele>{ele}</ele>"));
        }
        if !time.is_empty() {
            s.push_str(&format!("<time>{time}</time>"));
        }
        s.push_str("</trkpt>\n");
    }
    s.push_str(TAIL);
    s
}

const T0: &str = "2026-01-01T00:00:00Z";
const T1: &str = "2026-01-01T00:00:10Z";
const T2: &str = "2026-01-01T00:00:20Z";

fn gpx_err(text: &str) -> (String, String) {
    let f = Path::new("t.gpx");
    let a = read_gpx_track_from(text.as_bytes(), f)
        .unwrap_err()
        .to_string();
    let b = ElevationProfile::from_gpx_reader(text.as_bytes(), f)
        .map(|_| String::new())
        .unwrap_or_else(|e| e.to_string());
    (a, b)
}

#[test]
fn gpx_errors_name_the_line_and_the_point() {
    // the points are on lines 4, 5, 6
    let ok = ("0", "0", "100", T0);
    // a latitude that is not a number (the crate said "error while casting to f64")
    let (e, p) = gpx_err(&track(&[
        ok,
        ("0.001", "0", "101", T1),
        ("abc", "0", "102", T2),
    ]));
    for m in [&e, &p] {
        assert!(m.contains("t.gpx:6") && m.contains("track point 3"), "{m}");
    }
    // a longitude out of range
    let (e, _) = gpx_err(&track(&[
        ok,
        ("0.001", "200", "101", T1),
        ("0.002", "0", "102", T2),
    ]));
    assert!(
        e.contains("t.gpx:5") && e.contains("track point 2") && e.contains("200"),
        "{e}"
    );
    // a missing elevation
    let (e, p) = gpx_err(&track(&[
        ok,
        ("0.001", "0", "", T1),
        ("0.002", "0", "102", T2),
    ]));
    for m in [&e, &p] {
        assert!(
            m.contains("t.gpx:5") && m.contains("track point 2") && m.contains("no elevation"),
            "{m}"
        );
    }
    // a missing time, a bad time, a NaN elevation, times that go back
    let (e, _) = gpx_err(&track(&[
        ok,
        ("0.001", "0", "101", ""),
        ("0.002", "0", "102", T2),
    ]));
    assert!(e.contains("t.gpx:5") && e.contains("no time"), "{e}");
    let (e, _) = gpx_err(&track(&[
        ok,
        ("0.001", "0", "101", "noon"),
        ("0.002", "0", "1", T2),
    ]));
    assert!(e.contains("t.gpx:5") && e.contains("ISO 8601"), "{e}");
    let (e, p) = gpx_err(&track(&[
        ok,
        ("0.001", "0", "NaN", T1),
        ("0.002", "0", "102", T2),
    ]));
    for m in [&e, &p] {
        assert!(m.contains("t.gpx:5") && m.contains("not finite"), "{m}");
    }
    let (e, _) = gpx_err(&track(&[
        ok,
        ("0.001", "0", "101", T2),
        ("0.002", "0", "102", T1),
    ]));
    assert!(
        e.contains("t.gpx:6") && e.contains("track point 3 is not later than track point 2"),
        "{e}"
    );
    // a decimal comma in an elevation
    let (e, _) = gpx_err(&track(&[ok, ("0.001", "0", "101,5", T1)]));
    assert!(e.contains("t.gpx:5") && e.contains("decimal point"), "{e}");
}

#[test]
fn gpx_is_read_as_gpx_whatever_its_name() {
    let dir = tempfile::tempdir().unwrap();
    let text = track(&[
        ("0", "0", "100", T0),
        ("0.001", "0", "110", T1),
        ("0.002", "0", "120", T2),
    ]);
    let want = ElevationProfile::from_gpx_reader(text.as_bytes(), Path::new("x")).unwrap();
    for name in ["route.gpx", "route.GPX", "route.xml", "route", "route.csv"] {
        let p = dir.path().join(name);
        std::fs::write(&p, &text).unwrap();
        let got = ElevationProfile::from_path(&p).unwrap();
        assert_eq!(got.elevation_m(), want.elevation_m(), "{name}");
        assert_eq!(got.distance_m(), want.distance_m(), "{name}");
    }
    // a byte-order mark and white space before the declaration
    let p = dir.path().join("bom");
    std::fs::write(&p, format!("\u{feff}\n  {text}")).unwrap();
    assert_eq!(
        ElevationProfile::from_path(&p).unwrap().elevation_m(),
        want.elevation_m()
    );
    // GPX given where only CSV is read: said so
    let e = SpeedTrace::from_csv_str(&text, Path::new("s.csv"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("looks like XML") && e.contains("gpx_track"),
        "{e}"
    );
    // a CSV given where GPX is read: said so
    let e = read_gpx_track_from(&b"time_s,speed_mps\n0,1\n"[..], Path::new("t.gpx"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("is it a CSV"), "{e}");
    // and a CSV profile still reads as CSV
    let p = dir.path().join("p.txt");
    std::fs::write(&p, "distance_m,elevation_m\n0,1\n100,2\n").unwrap();
    assert_eq!(
        ElevationProfile::from_path(&p).unwrap().elevation_m(),
        &[1.0, 2.0]
    );
}

#[test]
fn data_files_are_read_up_to_a_limit() {
    assert_eq!(suav::mission::MAX_DATA_FILE_BYTES, 1 << 30);
    // a reader of zeros without end is refused at its first byte (not read until memory runs
    // out)
    let e = ElevationProfile::from_gpx_reader(std::io::repeat(0), Path::new("zeros"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("zeros") && e.contains("binary data"), "{e}");
    let zero = Path::new("/dev/zero");
    if zero.exists() {
        for e in [
            SpeedTrace::from_csv_path(zero).unwrap_err().to_string(),
            ElevationProfile::from_path(zero).unwrap_err().to_string(),
            suav::mission::read_gpx_track(zero).unwrap_err().to_string(),
        ] {
            assert!(e.contains("binary data") && e.contains("offset 0"), "{e}");
        }
    }
    // a NUL byte further on
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.csv");
    std::fs::write(&p, b"time_s,speed_mps\n0,1\n\x001,2\n").unwrap();
    let e = SpeedTrace::from_csv_path(&p).unwrap_err().to_string();
    assert!(e.contains("offset 21"), "{e}");
}
