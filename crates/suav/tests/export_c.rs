//! The exported C, compiled with the system C compiler (`cc`, strict C99 with warnings as
//! errors), decides as the Rust evaluator of the same export (`sdcoc_onboard`) on random
//! states in and near `G`, over every occupied cell, with and without the hysteresis; both
//! packings and both rules. Skipped, with a message, where no C compiler is installed.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::export_support;

use sdcoc_onboard::{CellFilter, Error, Packing, Rule};
use std::path::Path;
use std::process::Command;
use suav::export::{ExportOptions, PolicyExport};

const STATES: usize = 120_000;

const HARNESS: &str = r#"
#include "suav_policy.h"
#include <stdio.h>
#include <string.h>

/* Reads records (5 floats, then a uint16 w, little endian) from argv[1]; writes per record the
 * return code and control of decide (with one filter over the whole sequence), and of
 * control(x, w), one signed byte each, to argv[2]. */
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
        signed char res[4];
        int r1, r2;
        memcpy(v, rec, sizeof v);
        memcpy(&w, rec + 20, 2);
        r1 = suav_policy_decide(&f, v, v + 3, &u);
        r2 = suav_policy_control(v, w, &c);
        res[0] = (signed char)r1;
        res[1] = (signed char)(r1 == 0 ? u : 0);
        res[2] = (signed char)r2;
        res[3] = (signed char)(r2 == 0 ? c : 0);
        fwrite(res, 1, 4, out);
    }
    fclose(in);
    fclose(out);
    return 0;
}
"#;

#[test]
fn generated_c_decides_as_the_rust_evaluator() {
    let Some(cc) = export_support::compiler() else {
        eprintln!("skipped: no C compiler (cc, or $CC) found");
        return;
    };
    let (setup, sol) = export_support::small_solve();
    let tmp = tempfile::tempdir().unwrap();
    for (packing, rule) in [
        (Packing::Base3, Rule::Nearest),
        (Packing::TwoBit, Rule::Vote),
    ] {
        let opts = ExportOptions {
            packing,
            rule,
            margin: None,
            fill_tied: true,
        };
        let e =
            PolicyExport::build(&setup.problem, &sol, &setup.chain, &setup.cells, &opts).unwrap();
        assert_eq!(e.differences_from_solution(&sol).0, 0);
        let dir = tmp.path().join(format!("{packing:?}_{rule:?}"));
        std::fs::create_dir_all(&dir).unwrap();
        let c = suav::export::c::sources(&e, "suav_policy", "test");
        std::fs::write(dir.join(&c.header_name), &c.header).unwrap();
        std::fs::write(dir.join(&c.source_name), &c.source).unwrap();
        std::fs::write(dir.join("harness.c"), HARNESS).unwrap();
        let view = e.view();
        let t = view.table();
        // Random states in and near G, w cycling over every occupied cell; measurements in
        // random chain cells (and a little outside the chain's range), a few non-finite.
        let nw = e.w_cell.len();
        let edges = &e.edges;
        let states = suav::export::random_states(&e.g_lo, &e.g_hi, edges, STATES, 18);
        let mut records = Vec::with_capacity(STATES * 22);
        for s in &states {
            for v in s.x.iter().chain(&s.meas) {
                records.extend_from_slice(&v.to_le_bytes());
            }
            records.extend_from_slice(&(s.w as u16).to_le_bytes());
        }
        std::fs::write(dir.join("in.bin"), &records).unwrap();
        for opt in ["-O0", "-O2"] {
            let exe = export_support::compile(&cc, &dir, opt);
            let status = Command::new(&exe)
                .arg(dir.join("in.bin"))
                .arg(dir.join("out.bin"))
                .status()
                .unwrap();
            assert!(status.success());
            let got = std::fs::read(dir.join("out.bin")).unwrap();
            assert_eq!(got.len(), 4 * STATES);
            let mut f = CellFilter::new();
            let mut cells_hit = vec![false; nw];
            let (mut ok, mut outside, mut nan) = (0, 0, 0);
            let code = |r: Result<u8, Error>, value: &dyn Fn(u8) -> i8| -> (i8, i8) {
                match r {
                    Ok(c) => (0, value(c)),
                    Err(e) => (e.code(), 0),
                }
            };
            for (k, s) in states.iter().enumerate() {
                let (x, m, w) = (&s.x, &s.meas, &s.w);
                let d = f
                    .update(&t, &m[..edges.len()], &e.margin)
                    .inspect(|&cw| cells_hit[cw] = true)
                    .and_then(|cw| t.control(x, cw));
                let want_d = code(d, &|c| e.control_values[usize::from(c)]);
                let want_c = code(t.control(x, *w), &|c| c as i8);
                let g = &got[4 * k..4 * k + 4];
                let have_d = (g[0] as i8, g[1] as i8);
                let have_c = (g[2] as i8, g[3] as i8);
                assert_eq!(
                    have_d, want_d,
                    "{packing:?} {rule:?} {opt} record {k}: decide {x:?} {m:?}"
                );
                assert_eq!(
                    have_c, want_c,
                    "{packing:?} {rule:?} {opt} record {k}: control {x:?} w {w}"
                );
                match want_c.0 {
                    0 => ok += 1,
                    -2 => outside += 1,
                    _ => nan += 1,
                }
            }
            assert!(
                cells_hit.iter().all(|&h| h),
                "every occupied cell is chosen"
            );
            // Most states are inside G; both error returns are exercised.
            assert!(
                ok > STATES / 2 && outside > 1000 && nan > 50,
                "{ok} {outside} {nan}"
            );
        }
    }
}

/// The Rust output compiles as a `no_std` module with warnings denied, against the
/// sdcoc-onboard crate built from source by `rustc`. Skipped, with a message, without rustc.
#[test]
fn generated_rust_compiles_no_std() {
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    if Command::new(&rustc).arg("--version").output().is_err() {
        eprintln!("skipped: no rustc found");
        return;
    }
    let (setup, sol) = export_support::small_solve();
    let e = PolicyExport::build(
        &setup.problem,
        &sol,
        &setup.chain,
        &setup.cells,
        &ExportOptions::default(),
    )
    .unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("policy.rs"), suav::export::rust::source(&e, "test")).unwrap();
    std::fs::write(
        d.join("user.rs"),
        "#![no_std]\nmod policy { include!(\"policy.rs\"); }\n\
         pub fn decide(x: &[f32; 3], m: &[f32; 2]) -> Result<u8, sdcoc_onboard::Error> {\n\
         policy::TABLE.decide(x, m)\n}\n\
         pub fn margin() -> f32 { policy::MARGIN[0] + f32::from(policy::CONTROL_VALUE[0]) }\n",
    )
    .unwrap();
    std::fs::write(
        d.join("look.rs"),
        suav::export::lookahead::rust_source(
            &suav::export::lookahead::LookaheadExport::build(
                &setup.problem,
                &sol,
                &setup.chain,
                &setup.cells,
                None,
            )
            .unwrap(),
            "test",
        ),
    )
    .unwrap();
    std::fs::write(
        d.join("user2.rs"),
        "#![no_std]\nmod look { include!(\"look.rs\"); }\n\
         pub fn decide(x: &[f32; 3], m: &[f32; 2]) -> Result<u8, sdcoc_onboard::Error> {\n\
         look::LOOKAHEAD.decide(x, m)\n}\n\
         pub fn margin() -> f32 { look::MARGIN[0] + f32::from(look::CONTROL_VALUE[0]) }\n",
    )
    .unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let lib = root.join("crates/sdcoc-onboard/src/lib.rs");
    // sdcoc-onboard's one dependency, libm, as cargo built it beside this test.
    let deps = std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .to_path_buf();
    let libm = std::fs::read_dir(&deps)
        .unwrap()
        .filter_map(|f| f.ok().map(|f| f.path()))
        .find(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("liblibm-") && n.ends_with(".rlib"))
        })
        .expect("libm's rlib beside the test executable");
    let mut libm_arg = std::ffi::OsString::from("libm=");
    libm_arg.push(&libm);
    let mut dep_arg = std::ffi::OsString::from("dependency=");
    dep_arg.push(&deps);
    let run = |args: &[&std::ffi::OsStr]| {
        let o = Command::new(&rustc)
            .args(args)
            .current_dir(d)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&[
        "--edition".as_ref(),
        "2024".as_ref(),
        "--crate-type".as_ref(),
        "rlib".as_ref(),
        "--crate-name".as_ref(),
        "sdcoc_onboard".as_ref(),
        "--extern".as_ref(),
        libm_arg.as_os_str(),
        lib.as_os_str(),
        "-o".as_ref(),
        "libsdcoc_onboard.rlib".as_ref(),
    ]);
    run(&[
        "--edition".as_ref(),
        "2024".as_ref(),
        "--crate-type".as_ref(),
        "rlib".as_ref(),
        "-D".as_ref(),
        "warnings".as_ref(),
        "user.rs".as_ref(),
        "--extern".as_ref(),
        "sdcoc_onboard=libsdcoc_onboard.rlib".as_ref(),
        "-L".as_ref(),
        dep_arg.as_os_str(),
        "-o".as_ref(),
        "libuser.rlib".as_ref(),
    ]);
    run(&[
        "--edition".as_ref(),
        "2024".as_ref(),
        "--crate-type".as_ref(),
        "rlib".as_ref(),
        "-D".as_ref(),
        "warnings".as_ref(),
        "user2.rs".as_ref(),
        "--extern".as_ref(),
        "sdcoc_onboard=libsdcoc_onboard.rlib".as_ref(),
        "-L".as_ref(),
        dep_arg.as_os_str(),
        "-o".as_ref(),
        "libuser2.rlib".as_ref(),
    ]);
}
