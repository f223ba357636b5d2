//! A chain with absorbing disturbance states (rows that are self-loops, as a chain estimated
//! from a short sequence gets at the cell where the sequence ends) against the closed form of
//! the grid problem, for every method at `delta = 1` and `delta = 0.95`.
//!
//! The problem: `x` on the nodes `0, 1, ..., N`; under `w` the state drifts down by `h_w` of a
//! cell per step (`h_0 = 0.001`, `h_1 = 0.002`: a step moves it by a small fraction of a cell,
//! so the self-loop weight of a node's backup is `1 - h_w`, close to 1: the self-loop-removed
//! backup `(r + delta R) / (1 - delta s)` amplifies rounding by `1 / (1 - s) = 1000` at values
//! up to 12 000, above `epsilon = 1e-10`: the case that made the layered methods run to their
//! iteration cap at `delta = 1` on a chain estimated from one HWFET cycle, issue 14); leaving
//! `[0, N]` is an exit. `w_0` and `w_1` are absorbing; `w_2` stays with probability 1/2 and
//! moves to `w_0` or `w_1` with 1/4 each. Reward 1 per step.
//! With linear interpolation the successor of node `k` lies between nodes `k - 1` and `k`, so
//! the grid problem's value solves, node by node from `k = 0` up,
//! `V_i(k) = 1 + delta sum_j p_ij ((1 - h_i) V_j(k) + h_i V_j(k - 1))` for `k >= 1`, and
//! `V_i(0) = 1` (the successor leaves `[0, N]`): a 3 x 3 linear system per node. At `delta = 1`,
//! `V_0(k) = 1 + 1000 k`, `V_1(k) = 1 + 500 k`.

#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use sdcoc::TransitionMatrix;
use sdcoc::grid::{Axis, Grid};
use sdcoc::problem::{Problem, Transition};
use sdcoc::solver::{Config, Method, NoObserver, Start, Termination, ValueIteration};

const N: usize = 12;
const H: [f64; 3] = [0.001, 0.002, 0.0015];

struct Absorbing;

impl Problem for Absorbing {
    fn dim(&self) -> usize {
        1
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn neutral_control(&self) -> usize {
        0
    }
    fn n_disturbances(&self) -> usize {
        3
    }
    fn step(&self, x: &[f64], _u: usize, w: usize, next: &mut [f64]) -> Transition {
        next[0] = x[0] - H[w];
        Transition::Next
    }
    fn admissible(&self, x: &[f64], _w: usize) -> bool {
        (0.0..=N as f64).contains(&x[0])
    }
}

fn chain() -> TransitionMatrix {
    TransitionMatrix::from_rows(vec![
        vec![(0, 1.0)],
        vec![(1, 1.0)],
        vec![(0, 0.25), (1, 0.25), (2, 0.5)],
    ])
    .unwrap()
}

/// The closed form: per node, `(I - delta P D) V(k) = 1 + delta P H V(k - 1)` with `D`
/// diagonal `1 - h_i` applied per row, solved by Cramer's rule (3 x 3).
fn exact(delta: f64) -> Vec<[f64; 3]> {
    let p = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.25, 0.25, 0.5]];
    let mut out: Vec<[f64; 3]> = Vec::new();
    // node 0: the successor leaves [0, N], an exit: one step
    out.push([1.0; 3]);
    for k in 1..=N {
        let prev = out[k - 1];
        let mut a = [[0.0; 3]; 3];
        let mut b = [0.0; 3];
        for i in 0..3 {
            b[i] = 1.0;
            for j in 0..3 {
                a[i][j] = if i == j { 1.0 } else { 0.0 } - delta * p[i][j] * (1.0 - H[i]);
                b[i] += delta * p[i][j] * H[i] * prev[j];
            }
        }
        let det = |m: &[[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let d = det(&a);
        let mut v = [0.0; 3];
        for c in 0..3 {
            let mut m = a;
            for r in 0..3 {
                m[r][c] = b[r];
            }
            v[c] = det(&m) / d;
        }
        out.push(v);
    }
    out
}

fn solve(method: Method, delta: f64) -> sdcoc::solver::Report {
    let grid = Grid::new(vec![Axis::uniform(0.0, N as f64, N + 1).unwrap()]).unwrap();
    ValueIteration::new(
        Config {
            delta,
            epsilon: 1e-10,
            method,
            ..Config::default()
        }
        .check()
        .unwrap(),
    )
    .solve(&Absorbing, &grid, &chain(), Start::Zero, &mut NoObserver)
    .unwrap()
}

#[test]
fn closed_form_at_delta_1() {
    let v = exact(1.0);
    for k in 0..=N {
        assert!(
            (v[k][0] - (1.0 + 1000.0 * k as f64)).abs() < 1e-8,
            "{k}: {:?}",
            v[k]
        );
        assert!(
            (v[k][1] - (1.0 + 500.0 * k as f64)).abs() < 1e-8,
            "{k}: {:?}",
            v[k]
        );
    }
}

#[test]
fn every_method_reaches_the_closed_form() {
    for delta in [1.0, 0.95] {
        let v = exact(delta);
        for method in [
            Method::Fast,
            Method::Reference,
            Method::GaussSeidel,
            Method::PolicyIteration,
        ] {
            let r = solve(method, delta);
            let sol = &r.solution;
            assert_eq!(
                sol.termination,
                Termination::Converged,
                "{method:?} {delta}"
            );
            let b = r.bounds.expect("bounds");
            assert!(b.verified, "{method:?} {delta}: {b:?}");
            for (k, vk) in v.iter().enumerate() {
                for (w, &exact) in vk.iter().enumerate() {
                    let got = sol.value_at(w, k);
                    assert!(
                        (got - exact).abs() <= 1e-6 * exact,
                        "{method:?} delta {delta}: V_{w}({k}) = {got}, exact {exact}"
                    );
                }
            }
        }
    }
}
