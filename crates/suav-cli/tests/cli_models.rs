//! CLI tests of the model commands: `config init`, `params`, `power`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common;
use common::suav;

use assert_cmd::Command;
use predicates::prelude::*;

fn json_of(cmd: &mut Command) -> serde_json::Value {
    let out = cmd.assert().success().get_output().stdout.clone();
    serde_json::from_slice(&out).expect("valid JSON on stdout")
}

#[test]
fn config_init_writes_the_documented_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.toml");
    suav()
        .args(["config", "init"])
        .arg(&path)
        .assert()
        .success();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("# m: mass of the sUAV [kg] (Table 3)"));
    let cfg = suav::Config::from_file(&path).unwrap();
    assert_eq!(cfg, suav::Config::default());
    // Refuses to overwrite without --force.
    suav()
        .args(["config", "init"])
        .arg(&path)
        .assert()
        .failure()
        .stderr(predicate::str::contains("--force"));
    suav()
        .args(["config", "init", "--force"])
        .arg(&path)
        .assert()
        .success();
    // And the written file is usable.
    suav()
        .args(["params", "--config"])
        .arg(&path)
        .assert()
        .success();
}

#[test]
fn params_json_has_the_paper_figures() {
    let v = json_of(suav().args(["params", "--json"]));
    let near = |x: &serde_json::Value, want: f64, tol: f64| {
        let x = x.as_f64().unwrap();
        assert!((x - want).abs() <= tol, "{x} vs {want}");
    };
    near(&v["u_rev_v"], 1.2297, 1e-4);
    near(&v["u_oc_v"], 0.85, 1e-12);
    near(&v["fc_max_power_w"]["0"], 795.0, 1.0);
    near(&v["fc_max_power_w"]["10"], 469.14, 4.7);
    near(&v["fc_max_power_w"]["20"], 335.71, 3.4);
    near(&v["battery_max_power_w"], 2940.0, 0.5);
    near(&v["battery_current_limited_power_w"], 1176.0, 0.5);
    near(&v["battery_usable_energy_wh"], 64.32, 0.01);
    assert!(v["hydrogen_usable_energy_wh"].as_f64().unwrap() > 100.0);
    assert!(v["hydrogen_energy_load_w"].as_f64().is_some());
}

#[test]
fn params_polarization_is_csv() {
    let out = suav()
        .args(["params", "--polarization"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let mut r = csv::Reader::from_reader(out.as_slice());
    let headers = r.headers().unwrap().clone();
    for h in [
        "current_density_acm2",
        "voltage_nonlinear_v",
        "voltage_linear_v",
        "stack_power_w",
        "aux_power_w",
    ] {
        assert!(headers.iter().any(|x| x == h), "missing column {h}");
    }
    let rows: Vec<_> = r.records().map(|x| x.unwrap()).collect();
    assert!(rows.len() > 50);
    // The linearized voltage is 0.85 V at zero current.
    let v0: f64 = rows[0][2].parse().unwrap();
    assert!((v0 - 0.85).abs() < 1e-12);
}

#[test]
fn power_json_and_climb_costs_more() {
    let level = json_of(suav().args(["power", "--speed-mps", "15", "--json"]));
    for k in [
        "motor_power_w",
        "thrust_n",
        "propeller_power_w",
        "rpm",
        "motor_current_a",
        "motor_voltage_v",
    ] {
        assert!(level[k].as_f64().is_some(), "missing {k}");
    }
    let pm = level["motor_power_w"].as_f64().unwrap();
    assert!((pm - 60.5).abs() < 1.0, "P_M = {pm}");
    let climb = json_of(suav().args([
        "power",
        "--speed-mps",
        "15",
        "--climb-deg",
        "10",
        "--accel-mps2",
        "0.5",
        "--climb-rate-degps",
        "-1",
        "--altitude-m",
        "800",
        "--json",
    ]));
    assert!(climb["motor_power_w"].as_f64().unwrap() > pm);
    // Text output works too.
    suav()
        .args(["power", "--speed-mps", "20"])
        .assert()
        .success()
        .stdout(predicate::str::contains("motor power P_M"));
}

#[test]
fn power_at_zero_speed_is_a_clear_error() {
    suav()
        .args(["power", "--speed-mps", "0"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("not positive"));
}

#[test]
fn bad_config_names_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let unknown = dir.path().join("unknown.toml");
    std::fs::write(&unknown, "[params.battery]\nn_cels = 8\n").unwrap();
    suav()
        .args(["params", "--config"])
        .arg(&unknown)
        .assert()
        .failure()
        .stderr(predicate::str::contains("n_cels").and(predicate::str::contains("unknown.toml")));

    let negative = dir.path().join("negative.toml");
    std::fs::write(&negative, "[params.airframe]\nmass_kg = -1.5\n").unwrap();
    suav()
        .args(["power", "--speed-mps", "15", "--config"])
        .arg(&negative)
        .assert()
        .failure()
        .stderr(
            predicate::str::contains("params.airframe.mass_kg")
                .and(predicate::str::contains("-1.5")),
        );

    let zero = dir.path().join("zero.toml");
    std::fs::write(&zero, "[params.fuel_cell]\nn_cells = 0\n").unwrap();
    suav()
        .args(["params", "--config"])
        .arg(&zero)
        .assert()
        .failure()
        .stderr(predicate::str::contains("params.fuel_cell.n_cells"));

    suav()
        .args(["params", "--config"])
        .arg(dir.path().join("missing.toml"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("missing.toml"));
}
