//! The property test of issue 16: random bytes, random CSV, GPX, TOML and JSON structure and
//! random numeric extremes (NaN, infinities, 1e300, -0, huge counts) thrown at every reader
//! (the configuration, the speed trace, the elevation profile, the power trace, GPX, a
//! `mission.csv`, `chain.json`, the solution file) and at what is built from what they read
//! (the mission, its chain, the grid). Each input must give a clean result or a typed error:
//! never a panic, an abort, or an allocation beyond [`LIMIT_BYTES`] of address space.
//!
//! The cases run in a child process (this test binary again, this test only) under
//! `ulimit -v`: an allocation beyond the bound fails there, which aborts the child and fails
//! this test with the child's output, instead of taking the test runner down or the machine's
//! memory. The child first checks that the limit holds (an allocation of the bound fails).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use proptest::prelude::*;
use proptest::test_runner::{Config as RunnerConfig, TestRunner};
use std::path::{Path, PathBuf};
use suav::mission::{
    ElevationProfile, Mission, MissionConfig, OperatingTrace, SpeedTrace, read_gpx_track_from,
};

/// The address space the child may use \[bytes\]: 1 GiB. Inputs of a few KiB must never need
/// more (the readers' own limits are far below it: the mission's samples are capped at
/// 20 000 here, the grid's nodes before any allocation).
const LIMIT_BYTES: u64 = 1 << 30;

/// Set in the child's environment.
const CHILD: &str = "SUAV_INPUTS_PROPS_CHILD";

/// Cases per reader.
const CASES: u32 = 256;

#[test]
fn readers_hold_under_a_memory_limit() {
    if std::env::var_os(CHILD).is_some() {
        child();
        return;
    }
    let exe = std::env::current_exe().unwrap();
    // This test's name in the test binary: its module path without the crate's name.
    let name = match module_path!().split_once("::") {
        Some((_, module)) => format!("{module}::readers_hold_under_a_memory_limit"),
        None => "readers_hold_under_a_memory_limit".to_string(),
    };
    let out = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v {} && exec \"$0\" \"$@\"",
            LIMIT_BYTES >> 10
        ))
        .arg(&exe)
        .args(["--exact", &name, "--nocapture", "--test-threads=1"])
        .env(CHILD, "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "the child failed ({}):\n{stdout}\n{stderr}",
        out.status
    );
    assert!(
        stdout.contains("limit holds") && stdout.contains("readers done"),
        "the child did not run the cases:\n{stdout}\n{stderr}"
    );
}

fn child() {
    // the limit is in force: an allocation of the whole bound fails (gracefully, with
    // `try_reserve`), so an input that needed it would fail the test
    let mut v: Vec<u8> = Vec::new();
    assert!(
        v.try_reserve_exact(LIMIT_BYTES as usize).is_err(),
        "the memory limit is not in force"
    );
    println!("limit holds");
    let dir = tempfile::tempdir().unwrap();
    // one runner per property: a runner counts its successes over all its runs
    let runner = || {
        TestRunner::new(RunnerConfig {
            cases: CASES,
            failure_persistence: None,
            ..RunnerConfig::default()
        })
    };
    let ran = std::cell::Cell::new(0u32);
    let count = || ran.set(ran.get() + 1);
    println!("property: CSV readers");
    check(
        runner().run(&(any_bytes(), csv_text()), |(bytes, csv)| {
            count();
            for text in [String::from_utf8_lossy(&bytes).into_owned(), csv] {
                csv_readers(&text, dir.path());
            }
            Ok(())
        }),
        "CSV readers",
    );
    println!("property: GPX readers");
    check(
        runner().run(&(any_bytes(), gpx_text()), |(bytes, gpx)| {
            count();
            for b in [bytes, gpx.into_bytes()] {
                gpx_readers(&b, dir.path());
            }
            Ok(())
        }),
        "GPX readers",
    );
    println!("property: configuration");
    check(
        runner().run(&(any_bytes(), toml_text()), |(bytes, toml)| {
            count();
            for text in [String::from_utf8_lossy(&bytes).into_owned(), toml] {
                config_reader(&text, dir.path());
            }
            Ok(())
        }),
        "configuration",
    );
    println!("property: grid axes");
    check(
        runner().run(&axis_text(), |toml| {
            count();
            config_reader(&toml, dir.path());
            Ok(())
        }),
        "grid axes",
    );
    let chain = seed("chain_json/small.json");
    let solution = seed("solution/small.sdcoc");
    println!("property: chain.json and solution readers");
    check(
        runner().run(
            &(any_bytes(), mutation(chain.len()), mutation(solution.len())),
            |(bytes, mc, ms)| {
                count();
                chain_reader(&bytes);
                chain_reader(&mc.apply(&chain));
                solution_reader(&bytes, dir.path());
                solution_reader(&ms.apply(&solution), dir.path());
                Ok(())
            },
        ),
        "chain.json and solution readers",
    );
    // numeric extremes in the JSON values of a valid chain file
    println!("property: chain.json extremes");
    check(
        runner().run(&json_extremes(), |text| {
            count();
            chain_reader(text.as_bytes());
            Ok(())
        }),
        "chain.json extremes",
    );
    // every property ran its cases (a runner that stopped early would test nothing)
    assert!(ran.get() >= 6 * CASES, "only {} cases ran", ran.get());
    println!("readers done: {} cases", ran.get());
}

/// Fails with the minimal failing input of a property.
fn check<T: std::fmt::Debug>(r: Result<(), proptest::test_runner::TestError<T>>, what: &str) {
    if let Err(e) = r {
        panic!("{what}: {e}");
    }
}

/// A small mission configuration: the allocation of anything built is bounded by the
/// sample cap checked before building.
fn mission_cfg() -> MissionConfig {
    MissionConfig {
        repetitions: 1,
        max_samples: 20_000,
        ..MissionConfig::default()
    }
}

fn csv_readers(text: &str, dir: &Path) {
    let params = suav::params::SuavParams::default();
    let cfg = mission_cfg();
    let f = Path::new("p.csv");
    if let Ok(t) = SpeedTrace::from_csv_str(text, f) {
        let profile = ElevationProfile::appalachian().unwrap();
        if let Ok(m) = Mission::build(&params, &cfg, &t, &profile) {
            let _ = m.chain(&cfg.chain);
        }
    }
    if let Ok(p) = ElevationProfile::from_csv_str(text, f) {
        let trace = SpeedTrace::hwfet().unwrap();
        let _ = Mission::build(&params, &cfg, &trace, &p);
    }
    if let Ok(t) = OperatingTrace::from_csv_str(text, f)
        && let Ok(m) = Mission::from_operating_trace(&cfg, &t)
    {
        let _ = m.chain(&cfg.chain);
        let _ = suav::mission::unflyable_warning(&params, &m);
    }
    let path = dir.join("mission.csv");
    std::fs::write(&path, text).unwrap();
    if let Ok(m) = Mission::from_mission_csv(&path) {
        let _ = m.chain(&cfg.chain);
    }
}

fn gpx_readers(bytes: &[u8], dir: &Path) {
    let params = suav::params::SuavParams::default();
    let cfg = mission_cfg();
    let f = Path::new("t.gpx");
    if let Ok(p) = ElevationProfile::from_gpx_reader(bytes, f) {
        let trace = SpeedTrace::hwfet().unwrap();
        let _ = Mission::build(&params, &cfg, &trace, &p);
    }
    if let Ok((t, p)) = read_gpx_track_from(bytes, f) {
        let _ = Mission::build(&params, &cfg, &t, &p);
    }
    // and through the path, where the content decides GPX or CSV
    let path = dir.join("route");
    std::fs::write(&path, bytes).unwrap();
    let _ = ElevationProfile::from_path(&path);
}

fn config_reader(text: &str, dir: &Path) {
    if let Ok(cfg) = suav::Config::from_toml_str(text, "p.toml") {
        let _ = cfg.grid.grid(&cfg.params);
        let _ = cfg.grid.describe(&cfg.params);
    }
    let path = dir.join("p.toml");
    std::fs::write(&path, text).unwrap();
    let _ = suav::Config::from_file_noted(&path);
}

fn chain_reader(bytes: &[u8]) {
    if let Ok(file) = serde_json::from_slice::<sdcoc::markov::ChainFile>(bytes) {
        let _ = sdcoc::markov::EstimatedChain::from_file(file);
    }
}

fn solution_reader(bytes: &[u8], dir: &Path) {
    let path = dir.join("solution.sdcoc");
    std::fs::write(&path, bytes).unwrap();
    let _ = sdcoc::Solution::load(&path);
}

/// A committed seed of the fuzz corpus (a valid file of each binary format).
fn seed(name: &str) -> Vec<u8> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(name);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn any_bytes() -> impl Strategy<Value = Vec<u8>> {
    proptest::collection::vec(any::<u8>(), 0..1024)
}

/// Numbers as text, the extremes first.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => prop::sample::select(vec![
            "NaN", "nan", "inf", "-inf", "1e300", "-1e300", "-0", "0", "1e19", "1e25", "1e9",
            "-1e19", "5e-324", "1e-320", "1.7976931348623157e308", "18446744073709551616",
            "99999999999999999999999", "15,5", "", " ", "abc", "0x10", "1e", "--1", "+3",
        ])
        .prop_map(String::from),
        2 => any::<f64>().prop_map(|x| x.to_string()),
        2 => (-1000.0f64..1000.0).prop_map(|x| format!("{x:.3}")),
        1 => (0u64..100_000).prop_map(|x| x.to_string()),
    ]
}

/// CSV with the readers' column names, a random delimiter and random fields.
fn csv_text() -> impl Strategy<Value = String> {
    let names = prop::sample::subsequence(
        vec![
            "time_s",
            "t_s",
            "speed_mps",
            "speed_mph",
            "distance_m",
            "elevation_m",
            "motor_power_w",
            "gamma_deg",
            "altitude_m",
            "accel_mps2",
            "gamma_rate_degps",
            "rho_kgpm3",
            "thrust_n",
            "junk",
        ],
        0..10,
    );
    let delim = prop::sample::select(vec![",", ",", ",", ";", "\t", " "]);
    (
        names,
        delim,
        proptest::collection::vec(proptest::collection::vec(number(), 0..10), 0..24),
        any::<bool>(),
    )
        .prop_map(|(names, d, rows, increasing_time)| {
            let mut s = names.join(d);
            s.push('\n');
            for (k, row) in rows.iter().enumerate() {
                let mut fields = row.clone();
                // often a plausible time column, so that the later checks are reached
                if increasing_time && !fields.is_empty() {
                    fields[0] = (k * 7).to_string();
                }
                s.push_str(&fields.join(d));
                s.push('\n');
            }
            s
        })
}

/// GPX with track or route points of random coordinates, elevations and times (any of them
/// missing or malformed).
fn gpx_text() -> impl Strategy<Value = String> {
    let time = prop_oneof![
        (0u32..100_000).prop_map(|s| format!(
            "2026-01-01T{:02}:{:02}:{:02}Z",
            (s / 3600) % 24,
            (s / 60) % 60,
            s % 60
        )),
        prop::sample::select(vec![
            "",
            "noon",
            "9999-12-31T23:59:59Z",
            "0000-01-01T00:00:00Z"
        ])
        .prop_map(String::from),
    ];
    let point = (number(), number(), number(), time, any::<bool>());
    (
        proptest::collection::vec(point, 0..16),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(|(points, route, sorted)| {
            let (open, close, tag) = if route {
                ("<rte>", "</rte>", "rtept")
            } else {
                ("<trk><trkseg>", "</trkseg></trk>", "trkpt")
            };
            let mut s =
                format!("<?xml version=\"1.0\"?>\n<gpx version=\"1.1\" creator=\"p\">\n{open}\n");
            for (k, (lat, lon, ele, time, with_ele)) in points.iter().enumerate() {
                let (lat, lon) = if sorted {
                    (format!("{}", 0.001 * k as f64), "0".to_string())
                } else {
                    (lat.clone(), lon.clone())
                };
                s.push_str(&format!("<{tag} lat=\"{lat}\" lon=\"{lon}\">"));
                if *with_ele {
                    s.push_str(&format!("<ele>{ele}</ele>"));
                }
                if !time.is_empty() {
                    s.push_str(&format!("<time>{time}</time>"));
                }
                s.push_str(&format!("</{tag}>\n"));
            }
            s.push_str(close);
            s.push_str("\n</gpx>\n");
            s
        })
}

/// TOML with the configuration's tables and keys and extreme values: numbers (as floats and
/// as huge integers), strings, arrays of nodes, grades.
fn toml_text() -> impl Strategy<Value = String> {
    let keys: Vec<(&str, &str)> = vec![
        ("params.airframe", "mass_kg"),
        ("params.airframe", "wing_area_m2"),
        ("params.battery", "capacity_c"),
        ("params.battery", "n_cells"),
        ("params.fuel_cell", "n_cells"),
        ("params.fuel_cell", "bias_power_w"),
        ("params.limits", "soc_min"),
        ("params.limits", "soc_max"),
        ("params.limits", "time_step_s"),
        ("mission", "repetitions"),
        ("mission", "time_step_s"),
        ("mission", "max_samples"),
        ("mission.chain", "power_bins"),
        ("mission.chain", "gamma_bins"),
        ("mission.chain", "power_edges_w"),
        ("grid", "max_nodes"),
        ("grid", "p_fc_points"),
        ("grid", "p_fc_max_w"),
        ("grid.soc", "min"),
        ("grid.soc", "max"),
        ("grid.soc", "points"),
        ("grid.soc", "nodes"),
        ("grid.soc", "grade"),
        ("grid.fuel_g", "points"),
        ("grid.p_fc", "points"),
        ("grid.p_fc", "max"),
        ("solver", "delta"),
        ("solver", "epsilon"),
        ("solver", "max_iterations"),
        ("simulation", "runs"),
        ("simulation", "m_fr0_g"),
        ("compare.thermostat", "soc_low"),
    ];
    let value = prop_oneof![
        4 => prop::sample::select(vec![
            "nan", "inf", "-inf", "1e300", "-1e300", "-0.0", "0", "0.0", "1", "2", "-1",
            "10000000", "9223372036854775807", "-9223372036854775808", "1e19", "0.5", "0.21",
            "\"x\"", "[]", "[0.2, 0.5, 0.8]", "[0.8, 0.2]", "[nan, 1.0]", "true",
            "{ toward = \"min\", first_step = 1e-300, growth = 1.0000001 }",
            "{ toward = \"both\", first_step = 0.0005 }",
        ])
        .prop_map(String::from),
        2 => any::<f64>().prop_map(|x| format!("{x:?}")),
        1 => any::<i64>().prop_map(|x| x.to_string()),
    ];
    proptest::collection::vec((prop::sample::select(keys), value), 0..8).prop_map(|entries| {
        let mut by_table: std::collections::BTreeMap<&str, Vec<(&str, String)>> =
            std::collections::BTreeMap::new();
        for ((table, key), v) in entries {
            let t = by_table.entry(table).or_default();
            if !t.iter().any(|(k, _)| *k == key) {
                t.push((key, v));
            }
        }
        let mut s = String::new();
        for (table, kv) in by_table {
            s.push_str(&format!("[{table}]\n"));
            for (k, v) in kv {
                s.push_str(&format!("{k} = {v}\n"));
            }
        }
        s
    })
}

/// A whole grid axis (so that the grading is reached) with extreme bounds, counts, steps and
/// growths.
fn axis_text() -> impl Strategy<Value = String> {
    let float = |extremes: Vec<&'static str>| {
        prop_oneof![
            2 => prop::sample::select(extremes).prop_map(String::from),
            1 => prop::sample::select(vec!["nan", "-0.0", "0.0", "1e300", "0.2", "10.0"])
                .prop_map(String::from),
            1 => (0.0f64..2.0).prop_map(|x| format!("{x:?}")),
        ]
    };
    // the steps and growths that would make the grading generate billions of nodes
    let step = float(vec!["1e-300", "5e-324", "1e-9", "0.0005"]);
    let growth = float(vec![
        "1.0000001",
        "1.000000000001",
        "1.0000000000000002",
        "1.5",
    ]);
    let count = prop::sample::select(vec![
        "0",
        "1",
        "2",
        "3",
        "13",
        "10000",
        "10001",
        "10000000",
        "18446744073709551615",
    ]);
    let axis = prop::sample::select(vec![
        ("grid.soc", "0.2", "0.8"),
        ("grid.fuel_g", "2.0", "9.0"),
        ("grid.p_fc", "0.0", "795.0"),
    ]);
    let toward = prop::sample::select(vec!["min", "max", "both"]);
    (axis, count, step, growth, toward, any::<bool>()).prop_map(
        |((table, lo, hi), n, h, r, toward, with_grade)| {
            let mut s = format!("[{table}]\nmin = {lo}\nmax = {hi}\npoints = {n}\n");
            if with_grade {
                s.push_str(&format!(
                    "grade = {{ toward = \"{toward}\", first_step = {h}, growth = {r} }}\n"
                ));
            }
            s
        },
    )
}

/// A chain file whose numbers are replaced by extremes.
fn json_extremes() -> impl Strategy<Value = String> {
    let text = String::from_utf8(seed("chain_json/small.json")).unwrap();
    let numbers: Vec<(usize, usize)> = {
        let b = text.as_bytes();
        let mut out = Vec::new();
        let mut i = 0;
        while i < b.len() {
            if b[i].is_ascii_digit()
                || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit))
            {
                let start = i;
                i += 1;
                while i < b.len()
                    && (b[i].is_ascii_digit() || matches!(b[i], b'.' | b'e' | b'E' | b'-' | b'+'))
                {
                    i += 1;
                }
                out.push((start, i));
            } else {
                i += 1;
            }
        }
        out
    };
    let n = numbers.len();
    let repl = prop::sample::select(vec![
        "1e300",
        "-1e300",
        "-0",
        "0",
        "18446744073709551615",
        "4294967296",
        "1e19",
        "-1",
        "0.5",
        "2",
        "1000000000",
    ]);
    proptest::collection::vec((0..n.max(1), repl), 1..6).prop_map(move |edits| {
        let mut edits = edits;
        edits.sort_by_key(|(k, _)| std::cmp::Reverse(*k));
        edits.dedup_by_key(|(k, _)| *k);
        let mut t = text.clone();
        for (k, r) in edits {
            if let Some(&(a, b)) = numbers.get(k) {
                t.replace_range(a..b, r);
            }
        }
        t
    })
}

/// A change to a valid file: bytes overwritten (with 0xFF runs: huge counts and lengths),
/// bytes flipped, a truncation.
#[derive(Debug, Clone)]
struct Mutation {
    at: usize,
    bytes: Vec<u8>,
    truncate: Option<usize>,
}

impl Mutation {
    fn apply(&self, base: &[u8]) -> Vec<u8> {
        let mut b = base.to_vec();
        for (k, v) in self.bytes.iter().enumerate() {
            if let Some(x) = b.get_mut(self.at + k) {
                *x = *v;
            }
        }
        if let Some(n) = self.truncate {
            b.truncate(n);
        }
        b
    }
}

fn mutation(len: usize) -> impl Strategy<Value = Mutation> {
    let len = len.max(1);
    let bytes = prop_oneof![
        Just(vec![0xFF; 8]),
        Just(vec![0x7F, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]),
        Just(vec![0x00, 0x00, 0x00, 0x40]),
        proptest::collection::vec(any::<u8>(), 1..9),
    ];
    // most of the header is in the first bytes: aim there half the time
    let at = prop_oneof![0..64usize.min(len), 0..len];
    (at, bytes, proptest::option::weighted(0.2, 0..len)).prop_map(|(at, bytes, truncate)| {
        Mutation {
            at,
            bytes,
            truncate,
        }
    })
}
