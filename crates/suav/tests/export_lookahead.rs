//! The lookahead export decides as the in-memory policy (`sdcoc::policy::Policy`) on 100,000
//! random states in and near `G` over every disturbance state, except where two Q-values are
//! within the quantization's documented bound of the tie-break's threshold (counted and
//! printed); its errors are the documented ones. On a solve of `configs/small.toml`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::export_support;

use sdcoc::Problem;
use sdcoc::policy::Policy;
use sdcoc_onboard::Error;
use suav::export::lookahead::{LookaheadExport, near_tie};

const STATES: usize = 100_000;

#[test]
fn lookahead_decides_as_the_in_memory_policy() {
    let (setup, sol) = export_support::small_solve();
    let e = LookaheadExport::build(&setup.problem, &sol, &setup.chain, &setup.cells, None).unwrap();
    let view = e.view();
    let l = view.lookahead();
    let policy = Policy::from_solution(&setup.problem, &sol).unwrap();
    let (eps, bound) = (sol.config.policy_epsilon, e.bound());
    let c = &e.cells;
    let states = suav::export::random_states(&c.g_lo, &c.g_hi, &c.edges, STATES, 18);
    let (mut same, mut near, mut near_differ, mut outside, mut nan) = (0, 0, 0, 0, 0);
    let mut tied = 0;
    let mut q = vec![0.0; 3];
    for s in &states {
        // The state the evaluator takes: the f32 rounding of a bound of G is the bound.
        let x: Vec<f64> = l.state_of(&s.x, s.w)[..3].to_vec();
        let got = l.control(&s.x, s.w);
        if s.x.iter().any(|v| !v.is_finite()) {
            assert_eq!(got, Err(Error::NotANumber));
            nan += 1;
            continue;
        }
        if !setup.problem.admissible(&x, s.w) {
            assert_eq!(got, Err(Error::OutsideG), "{x:?} {}", s.w);
            outside += 1;
            continue;
        }
        policy.q_values(&x, s.w, &mut q);
        let want = policy.control(&x, s.w) as u8;
        let spread = q.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b))
            - q.iter().fold(f64::INFINITY, |a, &b| a.min(b));
        if spread <= eps {
            // Every control ties (typically every one exits): the tie-break decides, alike.
            assert_eq!(got, Ok(want), "{x:?} w {} q {q:?}", s.w);
            tied += 1;
        } else if near_tie(&q, eps, bound) {
            near += 1;
            near_differ += usize::from(got != Ok(want));
        } else {
            assert_eq!(got, Ok(want), "{x:?} w {} q {q:?}", s.w);
            same += 1;
        }
    }
    eprintln!(
        "lookahead vs in-memory on {STATES} states: {same} equal, {tied} all-tied and equal, {near} near ties (bound \
         {bound:.3e}; {near_differ} of them differ), {outside} outside G, {nan} non-finite"
    );
    assert!(same + tied > STATES / 2 && outside > 1000 && nan > 50);
    // A full battery and tank at rest, SOC = SOC_max = 0.8 (0.800000012 as f32), is in G.
    for w in 0..setup.cells.len() {
        let x = [c.g_hi[3 * w], c.g_hi[3 * w + 1], 0.0];
        assert!(l.control(&x, w).is_ok(), "w {w}: {:?}", l.control(&x, w));
    }
    assert!(near * 10 < STATES, "{near} near ties");
}

const C_STATES: usize = 100_000;

const HARNESS: &str = r#"
#include "suav_policy.h"
#include <stdio.h>
#include <string.h>

/* Reads records (5 floats, then a uint16 w) from argv[1]; writes per record the return code
 * and control of control(x, w) and of decide (one filter over the whole sequence), then the
 * three Q-values of q_values(x, w) (zeros on an error), to argv[2]. */
int main(int argc, char **argv) {
    FILE *in, *out;
    unsigned char rec[22];
    suav_policy_filter_t f;
    if (argc != 3) { return 2; }
    in = fopen(argv[1], "rb");
    out = fopen(argv[2], "wb");
    if (in == NULL || out == NULL) { return 2; }
    suav_policy_filter_init(&f);
    while (fread(rec, 1, sizeof rec, in) == sizeof rec) {
        float v[5];
        uint16_t w;
        int8_t u = 0;
        uint8_t c = 0;
        double q[3] = { 0.0, 0.0, 0.0 };
        signed char res[4];
        int r1, r2;
        memcpy(v, rec, sizeof v);
        memcpy(&w, rec + 20, 2);
        r1 = suav_policy_control(v, w, &c);
        r2 = suav_policy_decide(&f, v, v + 3, &u);
        if (suav_policy_q_values(v, w, q) != 0) { q[0] = q[1] = q[2] = 0.0; }
        res[0] = (signed char)r1;
        res[1] = (signed char)(r1 == 0 ? c : 0);
        res[2] = (signed char)r2;
        res[3] = (signed char)(r2 == 0 ? u : 0);
        fwrite(res, 1, 4, out);
        fwrite(q, sizeof q[0], 3, out);
    }
    fclose(in);
    fclose(out);
    return 0;
}
"#;

/// The generated C of the lookahead mode returns the Rust evaluator's codes, controls and
/// Q-values, bit for bit, on random states; skipped, with a message, without a C compiler.
#[test]
fn generated_c_lookahead_is_the_rust_evaluator() {
    let Some(cc) = export_support::compiler() else {
        eprintln!("skipped: no C compiler (cc, or $CC) found");
        return;
    };
    let (setup, sol) = export_support::small_solve();
    let e = LookaheadExport::build(&setup.problem, &sol, &setup.chain, &setup.cells, None).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let c = suav::export::lookahead::c_sources(&e, "suav_policy", "test");
    std::fs::write(dir.join(&c.header_name), &c.header).unwrap();
    std::fs::write(dir.join(&c.source_name), &c.source).unwrap();
    std::fs::write(dir.join("harness.c"), HARNESS).unwrap();
    let cm = &e.cells;
    let states = suav::export::random_states(&cm.g_lo, &cm.g_hi, &cm.edges, C_STATES, 19);
    let mut records = Vec::with_capacity(C_STATES * 22);
    for s in &states {
        for v in s.x.iter().chain(&s.meas) {
            records.extend_from_slice(&v.to_le_bytes());
        }
        records.extend_from_slice(&(s.w as u16).to_le_bytes());
    }
    std::fs::write(dir.join("in.bin"), &records).unwrap();
    let exe = export_support::compile(&cc, dir, "-O2");
    let status = std::process::Command::new(&exe)
        .arg(dir.join("in.bin"))
        .arg(dir.join("out.bin"))
        .status()
        .unwrap();
    assert!(status.success());
    let got = std::fs::read(dir.join("out.bin")).unwrap();
    assert_eq!(got.len(), 28 * C_STATES);
    let view = e.view();
    let l = view.lookahead();
    let n_meas = cm.edges.len();
    let mut f = sdcoc_onboard::CellFilter::new();
    let code = |r: Result<u8, Error>, value: &dyn Fn(u8) -> i8| match r {
        Ok(c) => (0, value(c)),
        Err(e) => (e.code(), 0),
    };
    let mut ok = 0;
    for (k, s) in states.iter().enumerate() {
        let g = &got[28 * k..28 * (k + 1)];
        let want_c = code(l.control(&s.x, s.w), &|c| c as i8);
        let d = f
            .update(&l, &s.meas[..n_meas], &cm.margin)
            .and_then(|w| l.control(&s.x, w));
        let want_d = code(d, &|c| e.control_values[usize::from(c)]);
        assert_eq!(
            (g[0] as i8, g[1] as i8),
            want_c,
            "record {k}: control {s:?}"
        );
        assert_eq!((g[2] as i8, g[3] as i8), want_d, "record {k}: decide {s:?}");
        if want_c.0 == 0 {
            ok += 1;
            let x: Vec<f64> = l.state_of(&s.x, s.w)[..3].to_vec();
            let mut q = [0.0; 3];
            l.q_values(&x, s.w, &mut q).unwrap();
            for (u, qu) in q.iter().enumerate() {
                let b: [u8; 8] = g[4 + 8 * u..12 + 8 * u].try_into().unwrap();
                assert_eq!(
                    f64::from_le_bytes(b).to_bits(),
                    qu.to_bits(),
                    "record {k} u {u}"
                );
            }
        }
    }
    assert!(ok > C_STATES / 2, "{ok}");
}
