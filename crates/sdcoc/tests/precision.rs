//! Single-precision storage of `V` in plain value iteration ([`Precision::F32`]) against
//! double precision: the error bound of the rounded iteration holds, the stopping rule stops
//! at the `f32` floor, and the bounds certified in `f64` still contain the `f64` value.

#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use sdcoc::grid::Grid;
use sdcoc::problem::Problem;
use sdcoc::solver::{Config, NoObserver, Precision, Report, Start, ValueIteration};
use sdcoc::test_problems::{RandomWalk, Synthetic};
use sdcoc::{Termination, TransitionMatrix};

fn solve<P: Problem>(
    p: &P,
    grid: &Grid,
    chain: &TransitionMatrix,
    delta: f64,
    epsilon: f64,
    precision: Precision,
) -> Report {
    let cfg = Config {
        delta,
        epsilon,
        precision,
        max_iterations: 1_000_000,
        ..Config::default()
    }
    .check()
    .unwrap();
    ValueIteration::new(cfg)
        .solve(p, grid, chain, Start::Zero, &mut NoObserver)
        .unwrap()
}

/// The `f32` run converges, every value is an `f32`, and it is within the bound of the rounded
/// iteration of the `f64` one: `|V32 - V*| <= (u / 2 + delta r) / (1 - delta)` with `u` the
/// `f32` spacing at `max |V|` and `r` the last change, and `|V64 - V*| <= delta eps / (1 - delta)`.
/// Returns the largest difference.
fn check<P: Problem>(p: &P, grid: &Grid, chain: &TransitionMatrix, delta: f64) -> f64 {
    let eps = 1e-10;
    let a = solve(p, grid, chain, delta, eps, Precision::F64);
    let b = solve(p, grid, chain, delta, eps, Precision::F32);
    assert_eq!(b.solution.termination, Termination::Converged);
    assert!(b.solution.value.iter().all(|&x| f64::from(x as f32) == x));
    let vmax = b.solution.value.iter().copied().fold(0.0, f64::max);
    let u = f64::from((vmax as f32).next_up()) - f64::from(vmax as f32);
    let r = b.solution.final_residual();
    assert!(r <= b.stop_tolerance && b.stop_tolerance <= eps.max(2.0 * u));
    let bound = (u / 2.0 + delta * r + delta * eps) / (1.0 - delta) * (1.0 + 1e-9);
    let diff = a
        .solution
        .value
        .iter()
        .zip(&b.solution.value)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(diff <= bound, "diff {diff} > bound {bound}");
    // The f64 bounds of the f32 run still contain the f64 value (up to its own tolerance).
    let bb = b.bounds.unwrap();
    let tol = delta * eps / (1.0 - delta) + 1e-9;
    for (v, l) in a.solution.value.iter().zip(&b.solution.value) {
        assert!(bb.lower(*l) <= v + tol && *v <= bb.upper(*l) + tol);
    }
    diff
}

#[test]
fn random_walk_f32_close_to_f64() {
    let w = RandomWalk::new(30).unwrap();
    let (g, c) = (w.grid(), w.chain());
    for delta in [0.9, 0.99] {
        let diff = check(&w, &g, &c, delta);
        assert!(diff < 1e-3, "{diff}");
    }
}

#[test]
fn synthetic_f32_close_to_f64() {
    let p = Synthetic::new([7, 6, 11], 4, 3, 4, 5).unwrap();
    let (g, c) = (p.grid().unwrap(), p.chain().unwrap());
    let diff = check(&p, &g, &c, 0.95);
    // Values up to 20: f32 spacing about 2e-6.
    assert!(diff < 1e-4, "{diff}");
}

#[test]
fn f32_stops_where_epsilon_is_out_of_reach() {
    // epsilon below the f32 spacing of the values: the floor applies, and says so.
    let w = RandomWalk::new(40).unwrap();
    let (g, c) = (w.grid(), w.chain());
    let b = solve(&w, &g, &c, 0.999, 1e-12, Precision::F32);
    assert_eq!(b.solution.termination, Termination::Converged);
    assert!(b.stop_tolerance > 1e-12);
    let a = solve(&w, &g, &c, 0.999, 1e-12, Precision::F64);
    assert_eq!(a.stop_tolerance, 1e-12);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]
    #[test]
    fn f32_within_the_rounding_bound(s0 in 2usize..5, s1 in 2usize..4, s2 in 2usize..7,
                                      loads in 1usize..3, bounds in 1usize..3, nnz in 1usize..4,
                                      seed in 0u64..1000, delta in 0.5f64..0.98) {
        let p = Synthetic::new([s0, s1, s2], loads, bounds, nnz, seed).unwrap();
        let (g, c) = (p.grid().unwrap(), p.chain().unwrap());
        check(&p, &g, &c, delta);
    }
}
