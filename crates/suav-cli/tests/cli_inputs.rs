//! Issue 16 on the command line: "physically meaningless inputs pass silently" and "unclear or
//! wrong messages" (the library's checks, printed), and the configuration file's size. Each
//! class with the example and more of our own.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common;
use common::{has_all, suav, write};

use predicates::prelude::*;
use std::path::Path;

/// `suav mission ARGS` in `dir` fails, its message holds every needle and leaves `absent`
/// out, and no output folder is created.
fn mission_refused(dir: &Path, args: &[&str], needles: &[&str], absent: &str) {
    let out = dir.join("out");
    let a = suav()
        .arg("mission")
        .args(args)
        .arg("--out")
        .arg(&out)
        .current_dir(dir)
        .assert()
        .failure();
    has_all(&a.get_output().stderr, needles);
    let stderr = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
    assert!(
        absent.is_empty() || !stderr.contains(absent),
        "{args:?}: {stderr}"
    );
    assert!(!out.exists(), "{args:?}: a refused run created its output");
}

/// `suav mission --speed ... ` succeeds in `dir`.
fn mission_ok(dir: &Path, args: &[&str]) {
    suav()
        .arg("mission")
        .args(args)
        .arg("--out")
        .arg(dir.join("ok"))
        .current_dir(dir)
        .assert()
        .success();
}

#[test]
fn nan_is_blamed_on_its_own_key() {
    let dir = tempfile::tempdir().unwrap();
    for (text, key) in [
        // the example (it was blamed on grid.soc.max)
        (
            "[grid.soc]\nmin = nan\nmax = 0.8\npoints = 13\n",
            "`grid.soc.min`",
        ),
        (
            "[params.limits]\nsoc_min = nan\n",
            "`params.limits.soc_min`",
        ),
        (
            "[params.battery]\ncapacity_c = nan\n",
            "`params.battery.capacity_c`",
        ),
        ("[mission]\nspeed_scale = nan\n", "`mission.speed_scale`"),
        ("[simulation]\nm_fr0_g = nan\n", "`simulation.m_fr0_g`"),
    ] {
        write(dir.path(), "c.toml", text);
        mission_refused(dir.path(), &["--config", "c.toml"], &[key, "NaN"], "");
    }
}

#[test]
fn parameters_are_checked_against_physical_ranges_by_key() {
    let dir = tempfile::tempdir().unwrap();
    // the example: "input flight_power_w is not finite" twice, the mass not named
    write(dir.path(), "c.toml", "[params.airframe]\nmass_kg = 1e300\n");
    mission_refused(
        dir.path(),
        &["--config", "c.toml"],
        &["`params.airframe.mass_kg`", "1e300", "(0, 1000] kg"],
        "flight_power_w",
    );
    for (text, needles) in [
        (
            "[params.airframe]\ngravity_mps2 = 1e300\n",
            ["`params.airframe.gravity_mps2`", "[0.1, 100] m/s^2"],
        ),
        (
            "[params.battery]\ncapacity_c = 0.0\n",
            ["`params.battery.capacity_c`", "(0, 1e9] C"],
        ),
        (
            "[params.airframe]\nwing_area_m2 = -0.09\n",
            ["`params.airframe.wing_area_m2`", "-0.09"],
        ),
        (
            "[params.fuel_cell]\ntemperature_k = 1e12\n",
            ["`params.fuel_cell.temperature_k`", "1e12"],
        ),
        (
            "[params.fuel_cell]\nbias_power_w = 1000.0\n",
            ["`params.fuel_cell.bias_power_w`", "delivers no power"],
        ),
    ] {
        write(dir.path(), "c.toml", text);
        mission_refused(dir.path(), &["--config", "c.toml"], &needles, "not finite");
    }
    // `suav power` reads the same parameters
    write(dir.path(), "c.toml", "[params.motor]\nkv_rpm_per_v = 0.0\n");
    suav()
        .args(["power", "--speed-mps", "15", "--config", "c.toml"])
        .current_dir(dir.path())
        .assert()
        .failure()
        .stderr(predicate::str::contains("`params.motor.kv_rpm_per_v`"));
}

#[test]
fn a_fuel_cell_axis_far_beyond_the_stack_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (text, needles) in [
        // the example with the default 46 nodes: 2.2e7 W apart, the fuel cell unusable
        (
            "[grid]\np_fc_max_w = 1e9\n",
            vec!["grid.p_fc", "45 of 46 outside", "[0, 795"],
        ),
        (
            "[grid.p_fc]\nmin = 0.0\nmax = 5000.0\npoints = 51\n",
            vec!["`grid.p_fc`", "admissible set"],
        ),
        (
            "[grid.soc]\nmin = 0.2\nmax = 2.0\npoints = 13\n",
            vec!["`grid.soc`", "[0.2, 0.8]"],
        ),
    ] {
        let cfg = write(dir.path(), "g.toml", text);
        let out = dir.path().join("sol");
        let a = suav()
            .args(["solve", "--quiet", "--config"])
            .arg(&cfg)
            .arg("--out")
            .arg(&out)
            .assert()
            .failure();
        has_all(&a.get_output().stderr, &needles);
        assert!(!out.exists());
    }
}

#[test]
fn a_start_outside_the_admissible_set_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let sol = dir.path().join("sol");
    suav()
        .args(["solve", "--quiet", "--config"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/small.toml"))
        .arg("--out")
        .arg(&sol)
        .assert()
        .success();
    for (args, needles) in [
        // the example: it reported a mean exit of 0.0 s
        (vec!["--soc0", "1.5"], vec!["`SOC_0`", "1.5", "[0.2, 0.8]"]),
        (vec!["--soc0", "0.1"], vec!["`SOC_0`", "0.1"]),
        (vec!["--mfr0", "12"], vec!["`M_FR,0 [g]`", "[2, 9] g"]),
        (vec!["--pfc0", "900"], vec!["`P_FC,0 [W]`", "[0, 795"]),
        // negative numbers are read as numbers, then refused by the model's bounds
        (vec!["--soc0", "-0.3"], vec!["`SOC_0`", "-0.3"]),
        (vec!["--pfc0", "-10"], vec!["`P_FC,0 [W]`", "-10"]),
    ] {
        let out = dir.path().join("sim");
        let a = suav()
            .args(["simulate", "--solution"])
            .arg(&sol)
            .args(&args)
            .arg("--out")
            .arg(&out)
            .assert()
            .failure();
        has_all(&a.get_output().stderr, &needles);
        has_all(
            &a.get_output().stderr,
            &["the start state", "admissible set"],
        );
        assert!(!out.exists(), "{args:?}: the refused run wrote its output");
    }
}

#[test]
fn a_configuration_that_sets_nothing_is_announced() {
    let dir = tempfile::tempdir().unwrap();
    for (text, why) in [
        ("", "the file is empty"),
        ("# nothing yet\n\n", "only comments"),
        ("[params]\n[mission]\n", "only comments or empty tables"),
    ] {
        write(dir.path(), "c.toml", text);
        suav()
            .args(["power", "--speed-mps", "15", "--config", "c.toml"])
            .current_dir(dir.path())
            .assert()
            .success()
            .stderr(
                predicate::str::contains("warning: c.toml sets no value")
                    .and(predicate::str::contains(why))
                    .and(predicate::str::contains("default")),
            );
    }
    write(dir.path(), "c.toml", "[params.airframe]\nmass_kg = 1.6\n");
    suav()
        .args(["power", "--speed-mps", "15", "--config", "c.toml"])
        .current_dir(dir.path())
        .assert()
        .success()
        .stderr(predicate::str::contains("sets no value").not());
}

#[test]
fn configuration_files_are_read_up_to_a_size() {
    let dir = tempfile::tempdir().unwrap();
    // the example: --config /dev/zero read until memory ran out
    if Path::new("/dev/zero").exists() {
        suav()
            .args(["power", "--speed-mps", "15", "--config", "/dev/zero"])
            .timeout(std::time::Duration::from_secs(60))
            .assert()
            .failure()
            .stderr(predicate::str::contains("binary data"));
    }
    // larger than the limit, the limit said
    let big = "#".repeat((16 << 20) + 1);
    write(dir.path(), "big.toml", &big);
    suav()
        .args(["power", "--speed-mps", "15", "--config", "big.toml"])
        .current_dir(dir.path())
        .assert()
        .failure()
        .stderr(predicate::str::contains("larger than the 16 MiB"));
    // a one-line file of 8 MB that fails to parse: a short message (it printed 157 MB for
    // 50 MB), the line cut
    for text in [
        format!("mass = {}", "9".repeat(8 << 20)),
        format!("[params.airframe]\nmass_kg = \"{}\n", "x".repeat(8 << 20)),
    ] {
        write(dir.path(), "long.toml", &text);
        let a = suav()
            .args(["power", "--speed-mps", "15", "--config", "long.toml"])
            .current_dir(dir.path())
            .assert()
            .failure();
        let err = &a.get_output().stderr;
        assert!(err.len() < 4096, "{} bytes of error", err.len());
        assert!(
            String::from_utf8_lossy(err).contains("more characters"),
            "{}",
            String::from_utf8_lossy(err)
        );
    }
}

#[test]
fn csv_delimiters_and_decimal_commas_get_a_hint() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "semi.csv", "time_s;speed_mps\n0;15\n100;16\n");
    mission_refused(
        dir.path(),
        &["--speed", "semi.csv"],
        &["semi.csv:1", "looks semicolon-delimited; expected comma"],
        "",
    );
    write(
        dir.path(),
        "tab.csv",
        "distance_m\televation_m\n0\t1\n100\t2\n",
    );
    mission_refused(
        dir.path(),
        &["--elevation", "tab.csv"],
        &["tab.csv:1", "looks tab-delimited"],
        "",
    );
    write(dir.path(), "dc.csv", "time_s,speed_mps\n0,15,5\n100,16,5\n");
    mission_refused(
        dir.path(),
        &["--speed", "dc.csv"],
        &["dc.csv:2", "decimal commas?"],
        "",
    );
    write(
        dir.path(),
        "p.csv",
        "time_s;motor_power_w;gamma_deg\n0;100,5;0\n1;101,5;0\n",
    );
    mission_refused(
        dir.path(),
        &["--power-trace", "p.csv"],
        &["p.csv:1", "semicolon-delimited with decimal commas"],
        "",
    );
}

const HEAD: &str = "<?xml version=\"1.0\"?>\n<gpx version=\"1.1\" creator=\"t\">\n<trk><trkseg>\n";

/// A GPX track of `n` points 10 s and 0.001 deg of latitude apart (line 4 onwards), with
/// point `bad` (1-based) replaced by `replacement`.
fn track(n: usize, bad: usize, replacement: &str) -> String {
    let mut s = String::from(HEAD);
    for k in 0..n {
        if k + 1 == bad {
            s.push_str(replacement);
        } else {
            s.push_str(&format!(
                "<trkpt lat=\"{}\" lon=\"0\"><ele>{}</ele><time>2026-01-01T00:{:02}:{:02}Z</time></trkpt>",
                0.001 * k as f64,
                100 + k,
                (10 * k) / 60,
                (10 * k) % 60
            ));
        }
        s.push('\n');
    }
    s.push_str("</trkseg></trk>\n</gpx>\n");
    s
}

#[test]
fn gpx_errors_name_the_line_and_the_point() {
    let dir = tempfile::tempdir().unwrap();
    for (bad, replacement, needles) in [
        // the class: a latitude that is not a number said only "error while casting"
        (
            3,
            "<trkpt lat=\"abc\" lon=\"0\"><ele>1</ele><time>2026-01-01T00:00:20Z</time></trkpt>",
            vec!["t.gpx:6", "track point 3", "not a number"],
        ),
        (
            5,
            "<trkpt lat=\"0.004\" lon=\"0\"><time>2026-01-01T00:00:40Z</time></trkpt>",
            vec!["t.gpx:8", "track point 5", "no elevation"],
        ),
        (
            2,
            "<trkpt lat=\"0.001\" lon=\"0\"><ele>1</ele></trkpt>",
            vec!["t.gpx:5", "track point 2", "no time"],
        ),
        (
            4,
            "<trkpt lat=\"0.003\" lon=\"0\"><ele>1</ele><time>12:00</time></trkpt>",
            vec!["t.gpx:7", "track point 4", "ISO 8601"],
        ),
        (
            2,
            "<trkpt lat=\"95\" lon=\"0\"><ele>1</ele><time>2026-01-01T00:00:10Z</time></trkpt>",
            vec!["t.gpx:5", "track point 2", "95"],
        ),
    ] {
        write(dir.path(), "t.gpx", &track(6, bad, replacement));
        mission_refused(dir.path(), &["--gpx-track", "t.gpx"], &needles, "");
        // the same as an elevation profile (a missing time is no error there)
        if !needles.contains(&"no time") && !needles.contains(&"ISO 8601") {
            mission_refused(dir.path(), &["--elevation", "t.gpx"], &needles[..2], "");
        }
    }
}

#[test]
fn gpx_is_recognised_by_its_content() {
    let dir = tempfile::tempdir().unwrap();
    let text = track(30, 0, "");
    // the example: a GPX profile without the extension was read as CSV
    for name in ["route", "route.xml", "route.txt"] {
        write(dir.path(), name, &text);
        mission_ok(dir.path(), &["--elevation", name]);
        mission_ok(dir.path(), &["--gpx-track", name]);
    }
    // GPX where only CSV is read: said so
    write(dir.path(), "speed.csv", &text);
    mission_refused(
        dir.path(),
        &["--speed", "speed.csv"],
        &["speed.csv:1", "looks like XML"],
        "",
    );
    mission_refused(
        dir.path(),
        &["--power-trace", "speed.csv"],
        &["speed.csv:1", "looks like XML"],
        "",
    );
    // a CSV given as a GPX track: said so
    write(dir.path(), "t.gpx", "time_s,speed_mps\n0,15\n10,15\n");
    mission_refused(dir.path(), &["--gpx-track", "t.gpx"], &["is it a CSV"], "");
}

#[test]
fn negative_solver_settings_are_numbers_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    for (flag, value, needle) in [
        ("--delta", "-1", "`solver.delta`: -1"),
        ("--epsilon", "-1e-6", "`solver.epsilon`: -0.000001"),
    ] {
        let a = suav()
            .args(["solve", "--quiet", "--config"])
            .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/small.toml"))
            .args([flag, value, "--out"])
            .arg(dir.path().join("s"))
            .assert()
            .failure();
        let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
        assert!(
            !err.contains("unexpected argument"),
            "{flag} {value}: {err}"
        );
        assert!(err.contains(needle), "{flag} {value}: {err}");
    }
}

#[test]
fn negative_numbers_are_numbers() {
    // the example: `--speed-mps -20` was read as a flag
    for (args, needle) in [
        (
            vec!["--speed-mps", "-20"],
            "airspeed -20 m/s is not positive",
        ),
        (
            vec!["--speed-mps", "-0.5"],
            "airspeed -0.5 m/s is not positive",
        ),
        (vec!["--speed-mps=-3"], "airspeed -3 m/s is not positive"),
        (
            vec!["--speed-mps", "-1e6", "--climb-deg", "-5"],
            "airspeed -1000000 m/s is not positive",
        ),
    ] {
        suav().arg("power").args(&args).assert().failure().stderr(
            predicate::str::contains(needle).and(predicate::str::contains("unexpected").not()),
        );
    }
    // and negative values where they are legal are flown
    suav()
        .args([
            "power",
            "--speed-mps",
            "15",
            "--climb-deg",
            "-3",
            "--accel-mps2",
            "-0.5",
        ])
        .assert()
        .success()
        .stdout(predicate::str::contains("motor power P_M"));
}

#[test]
fn missions_outside_the_models_envelope_are_refused_or_warned() {
    let dir = tempfile::tempdir().unwrap();
    // a profile above the troposphere: refused naming the altitude (it was clamped to 11 km)
    write(
        dir.path(),
        "high.csv",
        "distance_m,elevation_m\n0,30000\n200000,30000\n",
    );
    mission_refused(
        dir.path(),
        &["--elevation", "high.csv"],
        &["altitude_m = 30100", "outside the models' envelope"],
        "",
    );
    // the same in a power trace, with the line
    write(
        dir.path(),
        "p.csv",
        "time_s,motor_power_w,gamma_deg,altitude_m\n0,100,0,500\n1,100,0,30000\n",
    );
    mission_refused(
        dir.path(),
        &["--power-trace", "p.csv"],
        &["p.csv:3", "altitude_m", "troposphere"],
        "",
    );
    // an 80-degree wall: flown, but the samples no control can fly are said so
    let mut wall = String::from("distance_m,elevation_m\n");
    for k in 0..=2000 {
        let d = 100 * k;
        wall.push_str(&format!("{d},{}\n", if d < 100_000 { 0 } else { 8000 }));
    }
    write(dir.path(), "wall.csv", &wall);
    write(
        dir.path(),
        "c.toml",
        "[mission]\nterrain_smoothing_window_m = 0\n",
    );
    suav()
        .args([
            "mission",
            "--config",
            "c.toml",
            "--elevation",
            "wall.csv",
            "--out",
            "w",
        ])
        .current_dir(dir.path())
        .assert()
        .success()
        .stdout(predicate::str::contains("no control flies them"))
        .stdout(predicate::str::contains("89.28 deg"));
}

/// The "OS errors are printed twice": a file that cannot be read is named once, with
/// the operating system's reason once, for the configuration and for the mission's sources.
#[test]
fn an_unreadable_file_is_named_once_with_its_reason_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let missing = d.join("nowhere.toml");
    let dir_as_file = d.join("a_folder.toml");
    std::fs::create_dir_all(&dir_as_file).unwrap();
    let speed_missing = d.join("no_speed.csv");
    let cases: Vec<(Vec<std::ffi::OsString>, std::path::PathBuf)> = vec![
        (
            vec![
                "power".into(),
                "--speed-mps".into(),
                "15".into(),
                "--config".into(),
                missing.clone().into(),
            ],
            missing.clone(),
        ),
        (
            vec![
                "solve".into(),
                "--config".into(),
                dir_as_file.clone().into(),
                "--out".into(),
                d.join("o1").into(),
            ],
            dir_as_file.clone(),
        ),
        (
            vec![
                "mission".into(),
                "--speed".into(),
                speed_missing.clone().into(),
                "--out".into(),
                d.join("o2").into(),
            ],
            speed_missing.clone(),
        ),
    ];
    for (args, path) in cases {
        let o = suav().args(&args).output().unwrap();
        assert!(!o.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        let name = path.display().to_string();
        assert_eq!(err.matches(&name).count(), 1, "{args:?}: {err}");
        assert!(err.matches("os error").count() <= 1, "{args:?}: {err}");
        assert!(!d.join("o1").exists() && !d.join("o2").exists());
    }
}
