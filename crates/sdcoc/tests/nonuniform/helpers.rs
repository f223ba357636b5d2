//! The shared set-up of the non-uniform tests: graded and explicit axes, the graded grid of
//! `Synthetic`, solver settings, and comparisons of values and reports.

use rand::{RngExt, SeedableRng};
use sdcoc::grid::{Axis, Grid, Interpolation};
use sdcoc::problem::Problem;
use sdcoc::solver::{Config, Method, NoObserver, Report, Start, ValueIteration};
use sdcoc::test_problems::Synthetic;
use sdcoc::{Termination, TransitionMatrix};

pub const METHODS: [Method; 4] = [
    Method::Fast,
    Method::Reference,
    Method::GaussSeidel,
    Method::PolicyIteration,
];

/// `n` points from `lo` to `hi` (both exact) whose gaps grow geometrically by `ratio`
/// (`ratio < 1`: denser toward `hi`).
pub fn graded(lo: f64, hi: f64, n: usize, ratio: f64) -> Vec<f64> {
    let gaps: Vec<f64> = (0..n - 1).map(|k| ratio.powi(k as i32)).collect();
    let total: f64 = gaps.iter().sum();
    let mut pts = vec![lo];
    let mut acc = 0.0;
    for g in &gaps[..n - 2] {
        acc += g;
        pts.push(lo + (hi - lo) * acc / total);
    }
    pts.push(hi);
    pts
}

/// The axis `uniform` spelled out as an explicit list of its points.
pub fn explicit(uniform: &Axis) -> Axis {
    Axis::new(uniform.points().to_vec()).unwrap()
}

/// A graded 3-D grid for [`Synthetic`] (admissible box `[0.2, 0.8] x [2, 9] x [0, B_b]`):
/// axis 0 denser near 0.2 and reaching past 0.8 (inadmissible nodes), axis 1 an irregular
/// explicit list, axis 2 denser toward the top and reaching past the largest bound 795.
pub fn synthetic_graded_grid() -> Grid {
    let mut s = graded(0.2, 0.8, 5, 1.8);
    s.push(0.86);
    Grid::new(vec![
        Axis::new(s).unwrap(),
        Axis::new(vec![2.0, 2.3, 3.1, 5.0, 9.0]).unwrap(),
        Axis::new({
            let mut p = graded(0.0, 795.0, 6, 0.6);
            p.push(850.0);
            p
        })
        .unwrap(),
    ])
    .unwrap()
}

/// The problem that goes with [`synthetic_graded_grid`] (3 loads, 2 bounds, 3 non-zeros per
/// row: 6 disturbances in two admissibility groups).
pub fn synthetic() -> Synthetic {
    Synthetic::new([6, 5, 7], 3, 2, 3, 17).unwrap()
}

pub fn cfg(method: Method, delta: f64) -> Config {
    Config {
        delta,
        epsilon: 1e-12,
        method,
        max_iterations: 2_000_000,
        ..Config::default()
    }
}

pub fn cfg_with(method: Method, delta: f64, interpolation: Interpolation) -> Config {
    Config {
        interpolation,
        ..cfg(method, delta)
    }
}

pub fn solve<P: Problem>(p: &P, grid: &Grid, chain: &TransitionMatrix, c: Config) -> Report {
    let rep = ValueIteration::new(c.check().unwrap())
        .solve(p, grid, chain, Start::Zero, &mut NoObserver)
        .unwrap();
    assert_eq!(rep.solution.termination, Termination::Converged);
    rep
}

pub fn random_values(n: usize, seed: u64, scale: f64) -> Vec<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| rng.random_range(0.0..scale)).collect()
}

pub fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

pub fn vmax(a: &[f64]) -> f64 {
    a.iter().copied().fold(0.0, f64::max)
}

/// Two reports of the same solve are the same to the bit: value, policy, iterations,
/// residuals, termination, bounds.
pub fn assert_identical(a: &Report, b: &Report, what: &str) {
    let (x, y) = (&a.solution, &b.solution);
    assert!(same_bits(&x.value, &y.value), "{what}: values differ");
    assert_eq!(x.policy, y.policy, "{what}: policies differ");
    assert_eq!(x.iterations, y.iterations, "{what}: iterations differ");
    assert!(same_bits(&x.residuals, &y.residuals), "{what}: residuals");
    assert_eq!(x.termination, y.termination, "{what}");
    assert_eq!(a.bounds, b.bounds, "{what}: bounds differ");
    assert_eq!(a.sweeps.to_bits(), b.sweeps.to_bits(), "{what}: sweeps");
}
