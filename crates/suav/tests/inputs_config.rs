//! Issue 16, "physically meaningless inputs pass silently" and "unclear or wrong messages", on
//! the configuration: every floating-point key refused as NaN by its own name, the parameters'
//! physical ranges, grid axes reaching far beyond the admissible set, the start state, an
//! empty file said so, the size of the file and of the messages bounded.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use suav::Config;
use suav::params::{PARAM_RANGES, SuavParams};

/// The dotted keys of every floating-point leaf of `v` (inline tables such as `grade`
/// included), with the path as a list of table names.
fn float_keys(v: &toml::Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                path.push(k.clone());
                float_keys(v, path, out);
                path.pop();
            }
        }
        toml::Value::Float(_) => out.push(path.clone()),
        _ => {}
    }
}

/// The default configuration with every optional float key set too (the P_FC axis' `max`, the
/// grades), as a TOML value.
fn full_default() -> toml::Value {
    let mut v = toml::Value::try_from(Config::default()).unwrap();
    let p_fc = v["grid"]["p_fc"].as_table_mut().unwrap();
    p_fc.insert("max".into(), toml::Value::Float(795.0));
    p_fc.insert(
        "grade".into(),
        toml::Value::try_from(suav::grid::Grade {
            toward: suav::grid::GradeEnd::Max,
            first_step: 1.0,
            growth: 1.5,
        })
        .unwrap(),
    );
    // the full default parses as it is
    Config::from_toml_str(&toml::to_string(&v).unwrap(), "full").unwrap();
    v
}

fn set(v: &mut toml::Value, path: &[String], x: f64) {
    let mut at = v;
    for k in path {
        at = at.get_mut(k.as_str()).unwrap();
    }
    *at = toml::Value::Float(x);
}

/// The keys of the default configuration, with the value replaced by `x`, each refused with
/// a message naming it; `only` restricts to keys starting with one of the prefixes.
fn each_key_refused(x: f64, only: &[&str]) -> usize {
    let base = full_default();
    let mut keys = Vec::new();
    float_keys(&base, &mut Vec::new(), &mut keys);
    let mut checked = 0;
    for path in keys {
        let key = path.join(".");
        if !only.iter().any(|p| key.starts_with(p)) {
            continue;
        }
        let mut v = base.clone();
        set(&mut v, &path, x);
        let text = toml::to_string(&v).unwrap();
        match Config::from_toml_str(&text, "k.toml") {
            Ok(_) => panic!("`{key}` = {x} was accepted"),
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.contains(&format!("`{key}`")) || msg.contains(&format!("`{key}[")),
                    "`{key}` = {x}: the message names another key: {msg}"
                );
            }
        }
        checked += 1;
    }
    checked
}

#[test]
fn every_float_key_is_refused_as_nan_by_its_own_name() {
    // the issue's example: `grid.soc.min = nan` was blamed on `grid.soc.max`
    let e = Config::from_toml_str("[grid.soc]\nmin = nan\n", "x").unwrap_err();
    assert!(e.to_string().contains("`grid.soc.min`"), "{e}");
    let n = each_key_refused(f64::NAN, &[""]);
    assert!(n > 60, "only {n} float keys were found");
}

#[test]
fn every_float_key_is_refused_infinite_by_its_own_name() {
    assert!(each_key_refused(f64::INFINITY, &[""]) > 60);
    assert!(each_key_refused(f64::NEG_INFINITY, &[""]) > 60);
}

#[test]
fn absurd_magnitudes_are_refused_by_the_key() {
    // the parameters and the mission: 1e300 and -1e300 mean nothing for any of them
    for x in [1e300, -1e300] {
        let n = each_key_refused(x, &["params.", "mission.", "simulation."]);
        assert!(n > 45, "only {n} keys");
    }
}

#[test]
fn the_issues_mass_example_names_the_mass() {
    let e = Config::from_toml_str("[params.airframe]\nmass_kg = 1e300\n", "x")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`params.airframe.mass_kg`") && e.contains("1e300") && e.contains("(0, 1000]"),
        "{e}"
    );
    assert!(!e.contains("flight_power_w"), "{e}");
}

#[test]
fn zero_where_the_models_divide_is_refused() {
    for (table, key) in [
        ("airframe", "wing_area_m2"),
        ("propeller", "diameter_m"),
        ("propeller", "advance_ratio"),
        ("motor", "kv_rpm_per_v"),
        ("fuel_cell", "area_cm2"),
        ("fuel_cell", "faraday_c_per_mol"),
        ("fuel_cell", "temperature_k"),
        ("fuel_cell", "ohmic_resistance_ohm"),
        ("fuel_cell", "hydrogen_molar_mass_g_per_mol"),
        ("battery", "capacity_c"),
        ("battery", "internal_resistance_ohm"),
        ("battery", "ocv_min_v"),
    ] {
        for x in ["0.0", "-0.0", "-3.0"] {
            let e = Config::from_toml_str(&format!("[params.{table}]\n{key} = {x}\n"), "x")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(&format!("`params.{table}.{key}`")) && e.contains("a number in ("),
                "{key} = {x}: {e}"
            );
        }
    }
    // a count of zero electrons would divide too
    let e = Config::from_toml_str("[params.fuel_cell]\nn_electrons = 0\n", "x")
        .unwrap_err()
        .to_string();
    assert!(e.contains("params.fuel_cell.n_electrons"), "{e}");
}

#[test]
fn every_parameter_has_a_range_and_the_defaults_lie_inside() {
    let p = SuavParams::default();
    let v = toml::Value::try_from(&p).unwrap();
    let mut keys = Vec::new();
    float_keys(&v, &mut vec!["params".to_string()], &mut keys);
    let values = p.float_values();
    assert_eq!(keys.len(), values.len());
    for path in keys {
        let key = path.join(".");
        assert!(
            values.iter().any(|(k, _)| *k == key),
            "`{key}` has no range"
        );
    }
    for (r, (k, v)) in PARAM_RANGES.iter().zip(values) {
        assert_eq!(r.key, k);
        assert!(
            r.contains(v),
            "the default {k} = {v} is outside {}",
            r.describe()
        );
    }
}

#[test]
fn a_fuel_cell_that_delivers_no_power_is_refused() {
    let e = Config::from_toml_str("[params.fuel_cell]\nbias_power_w = 5000.0\n", "x")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("params.fuel_cell.bias_power_w") && e.contains("delivers no power"),
        "{e}"
    );
}

#[test]
fn axes_far_beyond_the_admissible_set_are_refused() {
    // the issue's example: the fuel cell unusable
    let e = Config::from_toml_str("[grid]\np_fc_max_w = 1e9\n", "x")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`grid.p_fc`") && e.contains("45 of 46 outside") && e.contains("1e9"),
        "{e}"
    );
    for (text, key) in [
        (
            "[grid.p_fc]\nmin = 0.0\nmax = 2000.0\npoints = 51\n",
            "`grid.p_fc`",
        ),
        (
            "[grid.soc]\nmin = 0.2\nmax = 1.5\npoints = 13\n",
            "`grid.soc`",
        ),
        (
            "[grid.fuel_g]\nmin = -20.0\nmax = 9.0\npoints = 15\n",
            "`grid.fuel_g`",
        ),
    ] {
        let e = Config::from_toml_str(text, "x").unwrap_err().to_string();
        assert!(
            e.contains(key) && e.contains("admissible set"),
            "{text}: {e}"
        );
    }
    // a little beyond is fine (the old key's 800 W above the stack's 795 W, a SOC axis from 0)
    Config::from_toml_str("[grid]\np_fc_max_w = 800.0\np_fc_points = 21\n", "x").unwrap();
    Config::from_toml_str("[grid.soc]\nmin = 0.0\nmax = 0.8\npoints = 17\n", "x").unwrap();
}

#[test]
fn start_states_outside_the_admissible_set_are_refused() {
    let p = SuavParams::default();
    let check = |x0: [f64; 3]| suav::settings::check_start_state(&p, x0);
    check([0.8, 6.0, 0.0]).unwrap();
    check([0.2, 2.0, 795.0]).unwrap();
    // the issue's example, and more
    for (x0, name, needle) in [
        ([1.5, 6.0, 0.0], "SOC_0", "[0.2, 0.8]"),
        ([0.1, 6.0, 0.0], "SOC_0", "[0.2, 0.8]"),
        ([f64::NAN, 6.0, 0.0], "SOC_0", "NaN"),
        ([0.5, 12.0, 0.0], "M_FR,0 [g]", "[2, 9] g"),
        ([0.5, 6.0, -1.0], "P_FC,0 [W]", "[0, 795"),
        ([0.5, 6.0, 1e4], "P_FC,0 [W]", "10000"),
    ] {
        let e = check(x0).unwrap_err().to_string();
        assert!(
            e.contains(&format!("`{name}`")) && e.contains(needle) && e.contains("admissible"),
            "{x0:?}: {e}"
        );
    }
    // the configuration's start is checked with its keys
    let e = Config::from_toml_str("[simulation]\nm_fr0_g = 10.0\n", "x")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`simulation.m_fr0_g`") && e.contains("[2, 9]"),
        "{e}"
    );
    let e = Config::from_toml_str("[simulation]\np_fc0_w = 900.0\n", "x")
        .unwrap_err()
        .to_string();
    assert!(e.contains("`simulation.p_fc0_w`"), "{e}");
}

#[test]
fn a_file_that_sets_nothing_says_so() {
    let dir = tempfile::tempdir().unwrap();
    for (text, why) in [
        ("", "the file is empty"),
        ("\n  \n", "the file is empty"),
        ("# only a comment\n", "only comments"),
        ("[params]\n[solver]\n", "only comments or empty tables"),
    ] {
        let p = dir.path().join("c.toml");
        std::fs::write(&p, text).unwrap();
        let (cfg, warnings) = Config::from_file_noted(&p).unwrap();
        assert_eq!(cfg, Config::default());
        assert_eq!(warnings.len(), 1, "{text:?}");
        assert!(
            warnings[0].contains("sets no value") && warnings[0].contains(why),
            "{text:?}: {warnings:?}"
        );
        // `from_file` gives the same configuration
        assert_eq!(Config::from_file(&p).unwrap(), cfg);
    }
    let p = dir.path().join("c.toml");
    std::fs::write(&p, "[solver]\ndelta = 0.9\n").unwrap();
    assert!(Config::from_file_noted(&p).unwrap().1.is_empty());
    std::fs::write(&p, suav::config::PAPER_TOML).unwrap();
    assert!(Config::from_file_noted(&p).unwrap().1.is_empty());
}

#[test]
fn oversized_files_are_refused_with_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("big.toml");
    let size = suav::config::MAX_CONFIG_BYTES as usize + 10;
    std::fs::write(&p, "#".repeat(size)).unwrap();
    let e = Config::from_file(&p).unwrap_err().to_string();
    assert!(e.contains("big.toml") && e.contains("16 MiB"), "{e}");
    // a device that never ends is read up to the limit only
    let zero = std::path::Path::new("/dev/zero");
    if zero.exists() {
        let e = Config::from_file(zero).unwrap_err().to_string();
        assert!(e.contains("binary data") && e.contains("offset 0"), "{e}");
    }
    // not UTF-8
    std::fs::write(&p, b"[solver]\ndelta = \xff\n").unwrap();
    let e = Config::from_file(&p).unwrap_err().to_string();
    assert!(e.contains("not UTF-8") && e.contains("offset 17"), "{e}");
}

#[test]
fn long_lines_in_parse_errors_are_cut() {
    // a one-line file of 1 MB that fails to parse: the message quotes the line cut short
    for text in [
        format!("x = \"{}", "a".repeat(1 << 20)),
        format!("[solver]\ndelta = 0.9{}\n", "x".repeat(1 << 20)),
        format!("{} = 1\n", "k".repeat(1 << 20)),
    ] {
        let e = Config::from_toml_str(&text, "long.toml")
            .unwrap_err()
            .to_string();
        assert!(e.len() < 4096, "a message of {} bytes", e.len());
        assert!(
            e.contains("long.toml") && e.contains("more characters"),
            "{e}"
        );
    }
}

#[test]
fn a_grading_that_would_generate_billions_of_nodes_is_refused_at_once() {
    // 1e-300 growing by 1e-7 a step: about 7e9 offsets before reaching the cell's far node
    let t = std::time::Instant::now();
    let e = Config::from_toml_str(
        "[grid.soc]\nmin = 0.2\nmax = 0.8\npoints = 13\n\
         grade = { toward = \"min\", first_step = 1e-300, growth = 1.0000001 }\n",
        "x",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("grid.soc.grade.first_step") && e.contains("10000"),
        "{e}"
    );
    assert!(t.elapsed().as_secs() < 5);
}

#[test]
fn simulation_sizes_are_bounded_up_front() {
    for (text, key, needle) in [
        (
            "[simulation]\nruns = 9223372036854775807\n",
            "`simulation.runs`",
            "1..=1000000",
        ),
        (
            "[simulation]\nruns = 0\n",
            "`simulation.runs`",
            "1..=1000000",
        ),
        (
            "[simulation]\nmax_steps = 1000000000000\n",
            "`simulation.max_steps`",
            "1..=10000000",
        ),
        (
            "[simulation]\nruns = 100000\nmax_steps = 100000\n",
            "`simulation.max_steps`",
            "GiB",
        ),
    ] {
        let e = Config::from_toml_str(text, "x").unwrap_err().to_string();
        assert!(e.contains(key) && e.contains(needle), "{text}: {e}");
    }
    Config::from_toml_str("[simulation]\nruns = 10000\nmax_steps = 100000\n", "x").unwrap();
}
