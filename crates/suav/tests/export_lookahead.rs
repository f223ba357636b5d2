//! The lookahead export decides as the in-memory policy (`sdcoc::policy::Policy`) on 100,000
//! random states in and near `G` over every disturbance state, except where two Q-values are
//! within the quantization's documented bound of the tie-break's threshold (counted and
//! printed); its errors are the documented ones. On a solve of `configs/small.toml`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod export_support;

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
        let x: Vec<f64> = s.x.iter().map(|&v| f64::from(v)).collect();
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
    assert!(near * 10 < STATES, "{near} near ties");
}
