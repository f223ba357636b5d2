//! `suav bench --json`: the report's shape, and that every method reaches the same value
//! function as plain value iteration (no timing is asserted: speed lives in the numbers).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use assert_cmd::Command;
use serde_json::Value;

#[test]
fn bench_json_has_the_documented_shape_and_methods_agree() {
    let out = Command::cargo_bin("suav")
        .unwrap()
        .args(["bench", "--json", "--quick", "--epsilon", "1e-5"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: Value = serde_json::from_slice(&out).unwrap();
    for k in ["reference_s", "fast_s", "ratio"] {
        assert!(v["sweep"][k].as_f64().unwrap() > 0.0, "sweep.{k}");
    }
    assert_eq!(v["grid"]["shape"], serde_json::json!([13, 15, 51]));
    // The default grid's delta = 1 solve, beside the paper grid's.
    let d = &v["default_grid"];
    assert_eq!(d["shape"], serde_json::json!([24, 16, 46]), "{d}");
    assert_eq!(d["delta"].as_f64(), Some(1.0));
    assert_eq!(d["bounds_verified"], true, "{d}");
    assert!(d["seconds"].as_f64().unwrap() > 0.0);
    assert!(v["threads"].as_u64().unwrap() >= 1);
    let solves = v["solves"].as_array().unwrap();
    assert!(solves.len() >= 3);
    let mut deltas = std::collections::BTreeSet::new();
    for s in solves {
        for k in [
            "method",
            "delta",
            "sweeps",
            "seconds",
            "residual",
            "bound_gap",
        ] {
            assert!(!s[k].is_null(), "{k} missing in {s}");
        }
        assert!(s.get("max_abs_diff_vs_vi").is_some());
        assert_eq!(s["bounds_verified"], true, "{s}");
        deltas.insert(s["delta"].to_string());
        if let Some(d) = s["max_abs_diff_vs_vi"].as_f64() {
            // Both solved to epsilon = 1e-5 on values up to 20: they agree to well within the
            // certified gaps' order.
            assert!(
                d < 1e-3,
                "{} differs from value iteration by {d}",
                s["method"]
            );
        }
    }
    for d in ["0.95", "0.99", "1.0"] {
        assert!(deltas.contains(d), "no solve at delta {d}: {deltas:?}");
    }
    // Policy iteration runs at every delta and agrees with Gauss-Seidel where plain value
    // iteration is not run (delta = 1).
    let pi: Vec<&Value> = solves
        .iter()
        .filter(|s| s["method"] == "policy_iteration")
        .collect();
    assert!(pi.len() >= 3, "policy iteration solves: {}", pi.len());
    for s in pi {
        let d = s["max_abs_diff_vs_gauss_seidel"].as_f64().unwrap();
        // Values up to about 6000 at delta = 1, both to epsilon = 1e-5 per pass.
        assert!(
            d < 1e-1,
            "policy iteration differs from Gauss-Seidel by {d}: {s}"
        );
    }
}
