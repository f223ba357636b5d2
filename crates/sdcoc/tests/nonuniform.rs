//! Non-uniform axes (graded, explicit, refined): interpolation and stencils; solves whose
//! successors land on nodes are unchanged by nodes nobody reads; an explicit axis equal to a
//! uniform one changes nothing, to the bit; every method (fast, reference, Gauss-Seidel,
//! policy iteration) agrees on graded grids; separable tables are exact there; policies,
//! Monte Carlo runs, solution files, checkpoints and warm starts on non-uniform grids; and two
//! ignored reproducers of bugs these tests found (a checkpoint does not record the axes; the
//! layered methods stall at `delta = 1` on some graded grids).

#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use sdcoc::grid::{Axis, Grid, Interpolation, Stencil};
use sdcoc::montecarlo::{Disturbance, InitialDisturbance, MonteCarloConfig, RunEnd, simulate};
use sdcoc::policy::{NO_CONTROL, Policy};
use sdcoc::problem::{Problem, Transition};
use sdcoc::solver::separable::{Redeclared, SuccessorTable, check_step_dependencies};
use sdcoc::solver::{
    Config, FastBellman, GaussSeidelPlan, Method, NoObserver, Report, Start, Stencils,
    ValueIteration, find_infinite_value, reference,
};
use sdcoc::test_problems::{DeterministicDrift, RandomWalk, Synthetic, TwoStateStorm};
use sdcoc::{Termination, TransitionMatrix};

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

const METHODS: [Method; 4] = [
    Method::Fast,
    Method::Reference,
    Method::GaussSeidel,
    Method::PolicyIteration,
];

/// `n` points from `lo` to `hi` (both exact) whose gaps grow geometrically by `ratio`
/// (`ratio < 1`: denser toward `hi`).
fn graded(lo: f64, hi: f64, n: usize, ratio: f64) -> Vec<f64> {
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
fn explicit(uniform: &Axis) -> Axis {
    Axis::new(uniform.points().to_vec()).unwrap()
}

/// A graded 3-D grid for [`Synthetic`] (admissible box `[0.2, 0.8] x [2, 9] x [0, B_b]`):
/// axis 0 denser near 0.2 and reaching past 0.8 (inadmissible nodes), axis 1 an irregular
/// explicit list, axis 2 denser toward the top and reaching past the largest bound 795.
fn synthetic_graded_grid() -> Grid {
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
fn synthetic() -> Synthetic {
    Synthetic::new([6, 5, 7], 3, 2, 3, 17).unwrap()
}

fn cfg(method: Method, delta: f64) -> Config {
    Config {
        delta,
        epsilon: 1e-12,
        method,
        max_iterations: 2_000_000,
        ..Config::default()
    }
}

fn cfg_with(method: Method, delta: f64, interpolation: Interpolation) -> Config {
    Config {
        interpolation,
        ..cfg(method, delta)
    }
}

fn solve<P: Problem>(p: &P, grid: &Grid, chain: &TransitionMatrix, c: Config) -> Report {
    let rep = ValueIteration::new(c.check().unwrap())
        .solve(p, grid, chain, Start::Zero, &mut NoObserver)
        .unwrap();
    assert_eq!(rep.solution.termination, Termination::Converged);
    rep
}

fn random_values(n: usize, seed: u64, scale: f64) -> Vec<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| rng.random_range(0.0..scale)).collect()
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

fn vmax(a: &[f64]) -> f64 {
    a.iter().copied().fold(0.0, f64::max)
}

/// Two reports of the same solve are the same to the bit: value, policy, iterations,
/// residuals, termination, bounds.
fn assert_identical(a: &Report, b: &Report, what: &str) {
    let (x, y) = (&a.solution, &b.solution);
    assert!(same_bits(&x.value, &y.value), "{what}: values differ");
    assert_eq!(x.policy, y.policy, "{what}: policies differ");
    assert_eq!(x.iterations, y.iterations, "{what}: iterations differ");
    assert!(same_bits(&x.residuals, &y.residuals), "{what}: residuals");
    assert_eq!(x.termination, y.termination, "{what}");
    assert_eq!(a.bounds, b.bounds, "{what}: bounds differ");
    assert_eq!(a.sweeps.to_bits(), b.sweeps.to_bits(), "{what}: sweeps");
}

// ---------------------------------------------------------------------------------------------
// 1. Interpolation and stencils
// ---------------------------------------------------------------------------------------------

fn graded_3d() -> Grid {
    Grid::new(vec![
        Axis::new(graded(-1.0, 2.0, 6, 1.9)).unwrap(),
        Axis::new(vec![0.0, 1e-3, 0.01, 0.5, 4.0]).unwrap(),
        Axis::new(graded(10.0, 11.0, 4, 0.3)).unwrap(),
    ])
    .unwrap()
}

/// Query points of a grid: every node, cell midpoints, points at fractions of each cell and
/// points outside the box (which are clamped).
fn query_points(grid: &Grid) -> Vec<Vec<f64>> {
    let per_axis: Vec<Vec<f64>> = grid
        .axes()
        .iter()
        .map(|a| {
            let p = a.points();
            let mut q = p.to_vec();
            for w in p.windows(2) {
                for f in [0.5, 0.013, 0.77, 0.999] {
                    q.push(w[0] + f * (w[1] - w[0]));
                }
            }
            q.push(a.min() - 0.7);
            q.push(a.max() + 3.0);
            q
        })
        .collect();
    // A deterministic sample of the product (all of it is too many for the 3-D grids).
    let mut out = Vec::new();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(99);
    for _ in 0..600 {
        out.push(
            per_axis
                .iter()
                .map(|q| q[rng.random_range(0..q.len())])
                .collect(),
        );
    }
    out
}

/// On a graded 3-D grid, linear interpolation reproduces affine functions (inside the box;
/// outside it returns the value at the clamped point); every linear stencil has `2^d`
/// corners with weights in `[0, 1]` summing to 1, and on each axis the weight of the upper
/// node is `(x - p_c) / (p_{c+1} - p_c)` of the cell that contains `x`, however unequal the
/// cells are.
#[test]
fn linear_stencils_on_a_graded_grid() {
    let g = graded_3d();
    let affine = |x: &[f64]| 1.5 - 2.0 * x[0] + 0.25 * x[1] + 3.0 * x[2];
    let v: Vec<f64> = (0..g.n_nodes()).map(|k| affine(&g.node(k))).collect();
    let clamp = |x: &[f64]| -> Vec<f64> {
        x.iter()
            .zip(g.axes())
            .map(|(&c, a)| c.clamp(a.min(), a.max()))
            .collect()
    };
    let mut s = Stencil::new();
    for x in query_points(&g) {
        let xc = clamp(&x);
        let f = g.interpolate(&v, &x, Interpolation::Linear);
        assert!((f - affine(&xc)).abs() <= 1e-12 * 40.0, "{x:?}: {f}");
        g.stencil_into(&x, Interpolation::Linear, &mut s);
        assert_eq!(s.corners.len(), 8);
        assert!(s.corners.iter().all(|&(_, w)| (0.0..=1.0).contains(&w)));
        let sum: f64 = s.corners.iter().map(|c| c.1).sum();
        assert!((sum - 1.0).abs() <= 1e-15, "{x:?}: sum {sum}");
        // The stencil reproduces each coordinate: sum_c w_c node_c = clamp(x).
        for (a, (&xca, axis)) in xc.iter().zip(g.axes()).enumerate() {
            let xa: f64 = s.corners.iter().map(|&(k, w)| w * g.node(k)[a]).sum();
            let scale = axis.max().abs().max(axis.min().abs());
            assert!((xa - xca).abs() <= 1e-14 * scale, "{x:?} axis {a}");
        }
        // Per axis: the local coordinate of the cell.
        for (a, axis) in g.axes().iter().enumerate() {
            let p = axis.points();
            let (c, t) = axis.locate(x[a]);
            assert!(
                p[c] <= xc[a] && xc[a] <= p[c + 1],
                "axis {a}: {} in cell {c}",
                x[a]
            );
            let expect = (xc[a] - p[c]) / (p[c + 1] - p[c]);
            assert!((t - expect).abs() <= 1e-15, "axis {a}: t {t} vs {expect}");
        }
    }
}

/// Cubic (4-point Lagrange on the unequal nodes) reproduces every polynomial of degree <= 3
/// in each coordinate on a graded grid (axes of 4 points or more), and affine functions
/// everywhere; its weights sum to 1.
#[test]
fn cubic_stencils_on_a_graded_grid() {
    let g = Grid::new(vec![
        Axis::new(graded(-1.0, 2.0, 6, 1.9)).unwrap(),
        Axis::new(vec![0.0, 0.1, 0.15, 0.5, 1.4]).unwrap(),
    ])
    .unwrap();
    let f = |x: &[f64]| {
        let (a, b) = (x[0], x[1]);
        (1.0 - a + 0.5 * a * a - 0.2 * a * a * a) * (2.0 + b - 3.0 * b * b + b * b * b)
            + 0.3 * a * b
    };
    let v: Vec<f64> = (0..g.n_nodes()).map(|k| f(&g.node(k))).collect();
    for x in query_points(&g) {
        let xc: Vec<f64> = x
            .iter()
            .zip(g.axes())
            .map(|(&c, a)| c.clamp(a.min(), a.max()))
            .collect();
        let s = g.stencil(&x, Interpolation::Cubic);
        assert_eq!(s.corners.len(), 16);
        let sum: f64 = s.corners.iter().map(|c| c.1).sum();
        assert!((sum - 1.0).abs() <= 1e-12, "{x:?}: sum {sum}");
        let got = s.apply(&v);
        assert!((got - f(&xc)).abs() <= 1e-11, "{x:?}: {got} vs {}", f(&xc));
    }
}

/// An axis given as an explicit list of the points of `Axis::uniform` is the same axis: the
/// same points to the bit, and the same stencils (nodes and weights, bit for bit, linear and
/// cubic) and interpolated values everywhere. Also for an explicit list computed
/// independently (dyadic points `k / 8`), which `Axis::uniform` reproduces to the bit.
#[test]
fn explicit_uniform_axis_gives_the_same_stencils() {
    let uniform = Grid::new(vec![
        Axis::uniform(0.2, 0.8, 7).unwrap(),
        Axis::uniform(2.0, 9.0, 5).unwrap(),
        Axis::uniform(0.0, 1.0, 9).unwrap(),
    ])
    .unwrap();
    let dyadic = Axis::new((0..9).map(|k| k as f64 / 8.0).collect()).unwrap();
    assert!(same_bits(dyadic.points(), uniform.axes()[2].points()));
    let listed = Grid::new(vec![
        explicit(&uniform.axes()[0]),
        explicit(&uniform.axes()[1]),
        dyadic,
    ])
    .unwrap();
    assert_eq!(listed, uniform);
    for k in 0..uniform.n_nodes() {
        assert!(same_bits(&listed.node(k), &uniform.node(k)), "node {k}");
    }
    let v = random_values(uniform.n_nodes(), 5, 10.0);
    for kind in [Interpolation::Linear, Interpolation::Cubic] {
        for x in query_points(&uniform) {
            let (a, b) = (uniform.stencil(&x, kind), listed.stencil(&x, kind));
            assert_eq!(a.corners.len(), b.corners.len());
            for (ca, cb) in a.corners.iter().zip(&b.corners) {
                assert_eq!(ca.0, cb.0);
                assert_eq!(ca.1.to_bits(), cb.1.to_bits(), "{kind:?} at {x:?}");
            }
            assert_eq!(
                uniform.interpolate(&v, &x, kind).to_bits(),
                listed.interpolate(&v, &x, kind).to_bits()
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Where nodes coincide
// ---------------------------------------------------------------------------------------------

/// `uniform`'s points with `extra` inserted (sorted), and where each uniform point went.
fn with_extra(uniform: &Grid, extra: &[f64]) -> (Grid, Vec<usize>) {
    let base = uniform.axes()[0].points();
    let mut pts: Vec<f64> = base.iter().chain(extra).copied().collect();
    pts.sort_by(f64::total_cmp);
    let at: Vec<usize> = base
        .iter()
        .map(|x| pts.iter().position(|q| q.to_bits() == x.to_bits()).unwrap())
        .collect();
    (Grid::new(vec![Axis::new(pts).unwrap()]).unwrap(), at)
}

/// Every successor of an admissible shared node is itself a shared node (or admissible for
/// no `w`): so with linear interpolation no value at a shared node can depend on an extra
/// node (it enters with weight exactly 0).
fn assert_successors_on_shared<P: Problem>(p: &P, fine: &Grid, shared: &[usize]) {
    let pts = fine.axes()[0].points();
    let mut next = [0.0];
    for &k in shared {
        let x = [pts[k]];
        for w in 0..p.n_disturbances() {
            if !p.admissible(&x, w) {
                continue;
            }
            for u in 0..p.n_controls() {
                if p.step(&x, u, w, &mut next) == Transition::Next {
                    let on = shared
                        .iter()
                        .any(|&s| pts[s].to_bits() == next[0].to_bits());
                    let counts = (0..p.n_disturbances()).any(|j| p.admissible(&next, j));
                    assert!(
                        on || !counts,
                        "successor {} of {} is not shared",
                        next[0],
                        x[0]
                    );
                }
            }
        }
    }
}

/// Solves on the uniform grid and on the refined one with every method, linear and cubic,
/// and compares the values and the policy at the shared nodes (values to 1e-9 relative); with
/// linear interpolation the refined grid's bounds are certified.
fn check_extra_nodes<P: Problem>(
    p: &P,
    uniform: &Grid,
    chain: &TransitionMatrix,
    extra: &[f64],
    delta: f64,
) {
    let (fine, at) = with_extra(uniform, extra);
    assert_successors_on_shared(p, &fine, &at);
    let nu = uniform.n_nodes();
    let nf = fine.n_nodes();
    let kinds = [Interpolation::Linear, Interpolation::Cubic];
    for (method, kind) in METHODS.into_iter().flat_map(|m| kinds.map(|k| (m, k))) {
        let a = solve(p, uniform, chain, cfg_with(method, delta, kind));
        let b = solve(p, &fine, chain, cfg_with(method, delta, kind));
        for w in 0..p.n_disturbances() {
            for (k, &kf) in at.iter().enumerate() {
                let (va, vb) = (a.solution.value[w * nu + k], b.solution.value[w * nf + kf]);
                assert!(
                    (va - vb).abs() <= 1e-9 * va.abs().max(vb.abs()),
                    "{method:?} {kind:?} delta {delta}: w {w} x {}: {va} vs {vb}",
                    fine.node(kf)[0]
                );
                assert_eq!(
                    a.solution.policy[w * nu + k],
                    b.solution.policy[w * nf + kf],
                    "{method:?} {kind:?}: policy at w {w} node {k}"
                );
            }
        }
        if kind == Interpolation::Linear {
            let bounds = b.bounds.unwrap();
            assert!(bounds.verified, "{method:?}: {bounds:?}");
        }
    }
}

/// A grid that is the uniform one plus nodes that no successor of a uniform node reads gives
/// the same values and policy at the shared nodes, for every method and both
/// interpolations (a successor on a node has the weights 1 and 0 there), on the random walk
/// (exits both ends), the deterministic drift (two controls) and the two-state storm
/// (disturbance with memory), at `delta = 1` and `delta < 1`; the values there are still the
/// closed forms.
#[test]
fn extra_nodes_that_nobody_reads_change_nothing() {
    let rw = RandomWalk::new(10).unwrap();
    for delta in [1.0, 0.9] {
        check_extra_nodes(&rw, &rw.grid(), &rw.chain(), &[2.5, 7.25, 9.9], delta);
    }
    let dd = DeterministicDrift::new(8).unwrap();
    for delta in [1.0, 0.95] {
        check_extra_nodes(&dd, &dd.grid(), &dd.chain(), &[0.3, 0.51, 0.97], delta);
    }
    let st = TwoStateStorm::new(0.3, 0.4, 6).unwrap();
    for delta in [1.0, 0.8] {
        check_extra_nodes(&st, &st.grid(), &st.chain(), &[0.5, 3.5], delta);
    }
    // And the closed forms at the shared nodes of the refined grids.
    let (fine, at) = with_extra(&rw.grid(), &[2.5, 7.25, 9.9]);
    for method in METHODS {
        let s = solve(&rw, &fine, &rw.chain(), cfg(method, 1.0)).solution;
        for (k, &kf) in at.iter().enumerate() {
            let v = 0.5 * (s.value_at(0, kf) + s.value_at(1, kf));
            assert!(
                (v - rw.expected_exit_time(k)).abs() <= 1e-8,
                "{method:?} k {k}"
            );
        }
    }
    let (fine, at) = with_extra(&dd.grid(), &[0.3, 0.51, 0.97]);
    for method in METHODS {
        let s = solve(&dd, &fine, &dd.chain(), cfg(method, 1.0)).solution;
        for &kf in &at {
            let x = fine.node(kf)[0];
            assert!(
                (s.value_at(0, kf) - dd.exit_time(x)).abs() <= 1e-9,
                "{method:?} x {x}"
            );
        }
    }
}

/// The same solve with the axes given as explicit lists equal to the uniform ones is the same
/// to the bit (value, policy, iterations, residuals, bounds) for every method, linear and
/// cubic: nothing in the solver takes a different path for an axis that was not built by
/// `Axis::uniform`.
#[test]
fn explicit_uniform_grid_gives_identical_solves() {
    let rw = RandomWalk::new(10).unwrap();
    let dd = DeterministicDrift::new(8).unwrap();
    let syn = Synthetic::new([3, 4, 5], 3, 2, 3, 7).unwrap();
    let syn_grid = syn.grid().unwrap();
    let syn_listed = Grid::new(syn_grid.axes().iter().map(explicit).collect()).unwrap();
    // Integer and dyadic points also built independently of `Axis::uniform`.
    let rw_listed = Grid::new(vec![
        Axis::new((0..=10i32).map(f64::from).collect()).unwrap(),
    ])
    .unwrap();
    let dd_listed = Grid::new(vec![
        Axis::new((0..=8i32).map(|k| f64::from(k) * 0.125).collect()).unwrap(),
    ])
    .unwrap();
    assert_eq!(rw_listed, rw.grid());
    assert_eq!(dd_listed, dd.grid());
    let kinds = [Interpolation::Linear, Interpolation::Cubic];
    for (method, kind) in METHODS.into_iter().flat_map(|m| kinds.map(|k| (m, k))) {
        for delta in [1.0, 0.9] {
            let what = format!("{method:?} {kind:?} delta {delta}");
            let (c, ch) = (cfg_with(method, delta, kind), rw.chain());
            assert_identical(
                &solve(&rw, &rw.grid(), &ch, c.clone()),
                &solve(&rw, &rw_listed, &ch, c),
                &format!("random walk {what}"),
            );
            let (c, ch) = (cfg_with(method, delta, kind), dd.chain());
            assert_identical(
                &solve(&dd, &dd.grid(), &ch, c.clone()),
                &solve(&dd, &dd_listed, &ch, c),
                &format!("drift {what}"),
            );
        }
        let ch = syn.chain().unwrap();
        // Cubic weights can be negative: on this problem cubic value iteration diverges at
        // delta = 1 and is slow at 0.97 on any grid, so it is compared at 0.9.
        let deltas: &[f64] = match kind {
            Interpolation::Linear => &[1.0, 0.97],
            Interpolation::Cubic => &[0.9],
        };
        for &delta in deltas {
            let c = cfg_with(method, delta, kind);
            assert_identical(
                &solve(&syn, &syn_grid, &ch, c.clone()),
                &solve(&syn, &syn_listed, &ch, c),
                &format!("synthetic {method:?} {kind:?} delta {delta}"),
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 3. All methods agree on a graded grid
// ---------------------------------------------------------------------------------------------

/// On the graded grid, one sweep of the fast operator equals the literal nested loops (within
/// 1e-12 relative; the sums are reordered), with linear and cubic interpolation, at
/// `delta < 1` and `delta = 1`, the residual and the greedy policy included.
#[test]
fn fast_sweep_equals_reference_on_a_graded_grid() {
    let p = synthetic();
    let (g, c) = (synthetic_graded_grid(), p.chain().unwrap());
    let size = g.n_nodes() * c.n_states();
    let v = random_values(size, 3, 50.0);
    for kind in [Interpolation::Linear, Interpolation::Cubic] {
        for delta in [0.93, 1.0] {
            let fast = FastBellman::new(&p, &g, &c, kind, delta).unwrap();
            let (mut a, mut b) = (vec![0.0; size], vec![0.0; size]);
            let ra = fast.apply(&v, &mut a).unwrap();
            let rb = reference::bellman(&p, &g, &c, kind, delta, &v, &mut b).unwrap();
            for (s, (x, y)) in a.iter().zip(&b).enumerate() {
                assert!(
                    (x - y).abs() <= 1e-12 * y.abs().max(1.0),
                    "{kind:?} delta {delta} [{s}]: {x} vs {y}"
                );
            }
            assert!((ra - rb).abs() <= 1e-12 * rb.abs().max(1.0));
            // The sweep is not trivial: some values are kept, some are exits.
            assert!(a.iter().any(|&x| x > 1.0) && a.contains(&0.0));
        }
    }
}

/// On the graded grid, full solves by plain value iteration, the literal reference,
/// Gauss-Seidel and policy iteration reach the same value (within 1e-7 relative), each inside
/// the others' certified bounds, at `delta < 1` and at `delta = 1` (after checking that no
/// state has infinite value); the layered methods do use the drift order (axis 1 is monotone).
#[test]
fn all_methods_agree_on_a_graded_grid() {
    let p = synthetic();
    let (g, c) = (synthetic_graded_grid(), p.chain().unwrap());
    assert!(
        find_infinite_value(&p, &g, &c, Interpolation::Linear)
            .unwrap()
            .is_none()
    );
    let plan = GaussSeidelPlan::new(&p, &g, &c, Interpolation::Linear).unwrap();
    assert_eq!(plan.monotone_axes()[1], 1, "{:?}", plan.monotone_axes());
    for delta in [0.97, 1.0] {
        let methods: &[Method] = if delta < 1.0 {
            &METHODS
        } else {
            // The literal loops at delta = 1 take as many sweeps as plain value iteration,
            // single-threaded: the fast operator stands for them (the sweep test above).
            &[Method::Fast, Method::GaussSeidel, Method::PolicyIteration]
        };
        let reps: Vec<Report> = methods
            .iter()
            .map(|&m| solve(&p, &g, &c, cfg(m, delta)))
            .collect();
        let scale = vmax(&reps[0].solution.value).max(1.0);
        assert!(scale > 5.0, "trivial values: {scale}");
        for (ra, &ma) in reps.iter().zip(methods) {
            let b = ra.bounds.unwrap();
            assert!(b.verified, "{ma:?}: {b:?}");
            for (rb, &mb) in reps.iter().zip(methods) {
                for (s, (&x, &y)) in ra.solution.value.iter().zip(&rb.solution.value).enumerate() {
                    assert!(
                        (x - y).abs() <= 1e-7 * x.abs().max(y.abs()).max(1.0),
                        "delta {delta} [{s}]: {ma:?} {x} vs {mb:?} {y}"
                    );
                    let tol = 1e-9 * scale;
                    assert!(
                        b.lower(x) <= y + tol && y <= b.upper(x) + tol,
                        "delta {delta} [{s}]: {mb:?} {y} outside {ma:?}'s [{}, {}]",
                        b.lower(x),
                        b.upper(x)
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 4. Separable tables on a graded grid
// ---------------------------------------------------------------------------------------------

/// Synthetic's declared step dependencies are true on the graded grid (every node, control
/// and disturbance against `step`, bit for bit), and the table it builds there is smaller
/// than the triples.
#[test]
fn step_dependencies_hold_on_a_graded_grid() {
    let p = synthetic();
    let g = synthetic_graded_grid();
    check_step_dependencies(&p, &g).unwrap();
    let t = SuccessorTable::for_plan(&p, &g).unwrap().unwrap();
    assert!(t.step_calls() < g.n_nodes() * p.n_controls() * p.n_disturbances());
    // The table answers like `step` (the check above, spelled out at a few triples).
    let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
    for k in [0, 17, 101, g.n_nodes() - 1] {
        let x = g.node(k);
        for u in 0..3 {
            for w in 0..p.n_disturbances() {
                let direct = p.step(&x, u, w, &mut a);
                assert_eq!(direct, t.successor(k, u, w, &mut b));
                if direct == Transition::Next {
                    assert!(same_bits(&a, &b));
                }
            }
        }
    }
}

/// One sweep with the greedy policy: `(residual, value, policy)`.
fn sweep_with_policy<P: Problem>(op: &FastBellman<'_, P>, v: &[f64]) -> (f64, Vec<f64>, Vec<u32>) {
    let mut out = vec![0.0; v.len()];
    let mut pol = vec![0u32; v.len()];
    let r = op.apply_with_policy(v, &mut out, &mut pol, 1e-9).unwrap();
    (r, out, pol)
}

/// On the graded grid, the sweep with stencils formed from the separable tables is the sweep
/// with stored stencils, to the bit (values, residual, policy), linear and cubic; and plans
/// built from the tables and from `step` (the problem with its declaration hidden) give the
/// same sweeps, the same Gauss-Seidel plan and the same solves, to the bit.
#[test]
fn separable_tables_on_a_graded_grid() {
    let p = synthetic();
    let hidden = Redeclared::undeclared(&p);
    let (g, c) = (synthetic_graded_grid(), p.chain().unwrap());
    let size = g.n_nodes() * c.n_states();
    let v = random_values(size, 11, 40.0);
    for kind in [Interpolation::Linear, Interpolation::Cubic] {
        let stored = FastBellman::with_stencils(&p, &g, &c, kind, 0.95, Stencils::Stored).unwrap();
        let tabled =
            FastBellman::with_stencils(&p, &g, &c, kind, 0.95, Stencils::Separable).unwrap();
        let untabled =
            FastBellman::with_stencils(&hidden, &g, &c, kind, 0.95, Stencils::Stored).unwrap();
        assert_eq!(tabled.stencils(), Stencils::Separable);
        assert!(
            FastBellman::with_stencils(&hidden, &g, &c, kind, 0.95, Stencils::Separable).is_err()
        );
        let outs = [
            sweep_with_policy(&stored, &v),
            sweep_with_policy(&tabled, &v),
            sweep_with_policy(&untabled, &v),
        ];
        for (r, out, pol) in &outs[1..] {
            assert_eq!(r.to_bits(), outs[0].0.to_bits(), "{kind:?}");
            assert!(same_bits(out, &outs[0].1), "{kind:?}");
            assert_eq!(pol, &outs[0].2, "{kind:?}");
        }
    }
    // The Gauss-Seidel plan from tables and from `step`.
    let a = GaussSeidelPlan::new(&p, &g, &c, Interpolation::Linear).unwrap();
    let b = GaussSeidelPlan::new(&hidden, &g, &c, Interpolation::Linear).unwrap();
    assert_eq!(a.monotone_axes(), b.monotone_axes());
    assert_eq!(a.plan_bytes(), b.plan_bytes());
    assert_eq!(a.closed_states(), b.closed_states());
    let sa = a.solve(0.97, 1e-12, 1_000_000, None, |_, _| {}).unwrap();
    let sb = b.solve(0.97, 1e-12, 1_000_000, None, |_, _| {}).unwrap();
    assert!(sa.converged && sb.converged);
    assert!(same_bits(&sa.value, &sb.value));
    // Whole solves, every method.
    for method in METHODS {
        let c1 = cfg(method, 0.97);
        assert_identical(
            &solve(&p, &g, &c, c1.clone()),
            &solve(&hidden, &g, &c, c1),
            &format!("tables vs step, {method:?}"),
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 5. Policy and simulation on non-uniform axes
// ---------------------------------------------------------------------------------------------

/// On the graded grid, the closed-loop policy (one-step lookahead on the interpolated value)
/// picks, at every admissible grid point, the control of the solution's policy table, for
/// the fast and the layered solvers; `NO_CONTROL` marks exactly the inadmissible points.
#[test]
fn policy_matches_the_table_on_a_graded_grid() {
    let p = synthetic();
    let (g, c) = (synthetic_graded_grid(), p.chain().unwrap());
    let n = g.n_nodes();
    for method in [Method::Fast, Method::GaussSeidel, Method::PolicyIteration] {
        let sol = solve(&p, &g, &c, cfg(method, 0.95)).solution;
        let policy = Policy::from_solution(&p, &sol).unwrap();
        let mut used = [false; 3];
        for w in 0..c.n_states() {
            for k in 0..n {
                let x = g.node(k);
                let u = sol.policy[w * n + k];
                if p.admissible(&x, w) {
                    assert_eq!(u as usize, policy.control(&x, w), "{method:?} w {w} k {k}");
                    used[u as usize] = true;
                } else {
                    assert_eq!(u, NO_CONTROL);
                }
            }
        }
        assert!(
            used.iter().filter(|&&b| b).count() >= 2,
            "{method:?}: {used:?}"
        );
    }
}

/// Monte Carlo with a fixed seed under the policy of a solve on the explicit-equals-uniform
/// grid is the same, run for run and trajectory for trajectory, as under the uniform grid's.
#[test]
fn monte_carlo_is_the_same_on_an_explicit_uniform_grid() {
    let p = Synthetic::new([4, 5, 7], 3, 2, 3, 23).unwrap();
    let (g, c) = (p.grid().unwrap(), p.chain().unwrap());
    let listed = Grid::new(g.axes().iter().map(explicit).collect()).unwrap();
    let su = solve(&p, &g, &c, cfg(Method::Fast, 0.97)).solution;
    let sl = solve(&p, &listed, &c, cfg(Method::Fast, 0.97)).solution;
    let (pu, pl) = (
        Policy::from_solution(&p, &su).unwrap(),
        Policy::from_solution(&p, &sl).unwrap(),
    );
    let init = InitialDisturbance::Distribution(vec![1.0 / 6.0; 6]);
    let mc = MonteCarloConfig {
        runs: 200,
        seed: 77,
        max_steps: 3000,
        record_trajectories: true,
    };
    let d = Disturbance::Chain {
        chain: &c,
        initial: &init,
    };
    // From a node and from a point that is not one.
    for x0 in [g.node(57), vec![0.47, 6.1, 301.0]] {
        let a = simulate(&p, &pu, d, &x0, &mc).unwrap();
        let b = simulate(&p, &pl, d, &x0, &mc).unwrap();
        assert_eq!(a, b);
        assert!(a.mean > 2.0, "{}", a.mean);
    }
}

/// On non-uniform grids whose nodes are not on the trajectories, simulation agrees with the
/// closed forms from starts that are not nodes: the deterministic drift's policy keeps the
/// slow control (the interpolated value is still non-increasing) and every run exits exactly
/// at `ceil((1 - x0) / d)`; the random walk from a half-integer start exits on average at
/// `j (N - 1 - j)`, `j = x0 - 1/2`, within the Monte Carlo interval (4 standard errors).
#[test]
fn monte_carlo_matches_closed_forms_on_graded_grids() {
    let dd = DeterministicDrift::new(10).unwrap();
    let chain = dd.chain();
    let grid = Grid::new(vec![Axis::new(graded(0.0, 1.0, 9, 1.3)).unwrap()]).unwrap();
    // No node but the ends is a multiple of the drift.
    assert!(grid.axes()[0].points()[1..8].iter().all(|&x| {
        let r = x / dd.drift();
        (r - r.round()).abs() > 1e-3
    }));
    for method in [Method::Fast, Method::GaussSeidel] {
        let sol = solve(&dd, &grid, &chain, cfg(method, 1.0)).solution;
        let policy = Policy::from_solution(&dd, &sol).unwrap();
        let init = InitialDisturbance::State(0);
        for x0 in [0.0, 0.05, 0.3, 0.71, 0.99] {
            let r = simulate(
                &dd,
                &policy,
                Disturbance::Chain {
                    chain: &chain,
                    initial: &init,
                },
                &[x0],
                &MonteCarloConfig {
                    runs: 3,
                    record_trajectories: true,
                    ..Default::default()
                },
            )
            .unwrap();
            assert_eq!(r.mean, dd.exit_time(x0), "{method:?} x0 {x0}");
            assert_eq!(r.std_dev, 0.0);
            assert!(matches!(r.runs[0].end, RunEnd::Inadmissible(_)));
            let t = &r.trajectories.as_ref().unwrap()[0];
            assert!(t.u.iter().all(|&u| u == 0), "{method:?} x0 {x0}: {:?}", t.u);
        }
    }
    let rw = RandomWalk::new(10).unwrap();
    let chain = rw.chain();
    let grid = Grid::new(vec![Axis::new(graded(0.0, 10.0, 7, 0.7)).unwrap()]).unwrap();
    let sol = solve(&rw, &grid, &chain, cfg(Method::Fast, 1.0)).solution;
    let policy = Policy::from_solution(&rw, &sol).unwrap();
    let init = InitialDisturbance::Distribution(vec![0.5, 0.5]);
    let shifted = RandomWalk::new(9).unwrap();
    for (x0, j) in [(3.5, 3), (1.5, 1), (8.5, 8)] {
        let r = simulate(
            &rw,
            &policy,
            Disturbance::Chain {
                chain: &chain,
                initial: &init,
            },
            &[x0],
            &MonteCarloConfig {
                runs: 4000,
                seed: 2024,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(r.n_censored, 0);
        let truth = shifted.expected_exit_time(j);
        let half = 4.0 * r.std_dev / (r.runs.len() as f64).sqrt();
        assert!(
            (r.mean - truth).abs() <= half,
            "x0 {x0}: mean {} vs {truth} (+- {half})",
            r.mean
        );
    }
}

/// Files and restarts keep non-uniform axes exactly: a solution on the graded grid saves and
/// loads equal (axes to the bit) and its policy is unchanged; the NumPy export writes the
/// graded axes; a run stopped at a checkpoint and resumed equals the uninterrupted run, to
/// the bit; and a warm start from the loaded value, or (the refinement workflow) from a coarse
/// grid's solution interpolated onto a finer non-uniform grid, reaches the cold solve's value
/// with every method.
#[test]
fn files_and_restarts_keep_nonuniform_axes() {
    let p = synthetic();
    let (g, c) = (synthetic_graded_grid(), p.chain().unwrap());
    let sol = solve(&p, &g, &c, cfg(Method::Fast, 0.95)).solution;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("graded.sdcoc");
    sol.save(&path).unwrap();
    let back = sdcoc::Solution::load(&path).unwrap();
    assert_eq!(back, sol);
    for (a, b) in back.grid.axes().iter().zip(g.axes()) {
        assert!(same_bits(a.points(), b.points()));
    }
    let (pa, pb) = (
        Policy::from_solution(&p, &sol).unwrap(),
        Policy::from_solution(&p, &back).unwrap(),
    );
    for x in [[0.3, 2.7, 100.0], [0.61, 8.2, 600.0], [0.21, 4.0, 12.5]] {
        for w in 0..c.n_states() {
            assert_eq!(pa.control(&x, w), pb.control(&x, w));
        }
    }
    sol.write_npy(dir.path()).unwrap();
    let ax: ndarray::Array1<f64> = ndarray_npy::read_npy(dir.path().join("axis_2.npy")).unwrap();
    assert!(same_bits(&ax.to_vec(), g.axes()[2].points()));

    // Checkpoint and resume.
    let ck = dir.path().join("graded.ckpt");
    let partial = ValueIteration::new(
        Config {
            max_iterations: 60,
            checkpoint_every: 20,
            checkpoint_path: Some(ck.clone()),
            ..cfg(Method::Fast, 0.95)
        }
        .check()
        .unwrap(),
    )
    .run(&p, &g, &c, &mut NoObserver)
    .unwrap();
    assert_eq!(partial.termination, Termination::MaxIterations);
    let resumed = ValueIteration::new(cfg(Method::Fast, 0.95).check().unwrap())
        .run_from(&p, &g, &c, Start::Checkpoint(&ck), &mut NoObserver)
        .unwrap();
    assert_eq!(resumed.iterations, sol.iterations);
    assert!(same_bits(&resumed.residuals, &sol.residuals));
    assert!(same_bits(&resumed.value, &sol.value));

    // Warm starts: from the loaded value on the same grid, and from a coarse solution
    // interpolated onto a finer graded grid (its axes contain the coarse ones' and more).
    let coarse = Grid::new(vec![
        Axis::new(vec![0.2, 0.4, 0.8, 0.86]).unwrap(),
        Axis::new(vec![2.0, 3.1, 9.0]).unwrap(),
        Axis::new(vec![0.0, 551.7, 795.0, 850.0]).unwrap(),
    ])
    .unwrap();
    let cs = solve(&p, &coarse, &c, cfg(Method::Fast, 0.95)).solution;
    let n = g.n_nodes();
    let guess: Vec<f64> = (0..c.n_states() * n)
        .map(|s| {
            let x = g.node(s % n);
            if p.admissible(&x, s / n) {
                cs.interpolate(&x, s / n)
            } else {
                0.0
            }
        })
        .collect();
    for method in [Method::Fast, Method::GaussSeidel, Method::PolicyIteration] {
        let cold = if method == Method::Fast {
            sol.clone()
        } else {
            solve(&p, &g, &c, cfg(method, 0.95)).solution
        };
        for start in [Start::Value(&back.value), Start::Value(&guess)] {
            let warm = ValueIteration::new(cfg(method, 0.95).check().unwrap())
                .solve(&p, &g, &c, start, &mut NoObserver)
                .unwrap()
                .solution;
            assert_eq!(warm.termination, Termination::Converged);
            for (x, y) in warm.value.iter().zip(&cold.value) {
                assert!(
                    (x - y).abs() <= 1e-9 * y.abs().max(1.0),
                    "{method:?}: {x} vs {y}"
                );
            }
        }
    }
}

/// A checkpoint resumed on a grid of the same shape with other points (what refining by
/// moving nodes produces) must be refused, not continued (and, if it had converged, returned
/// as the other grid's solution without a sweep). Found by this test: checkpoints recorded the
/// number of nodes only; they now hold their axes.
#[test]
fn a_checkpoint_of_another_grid_of_the_same_shape_is_refused() {
    let dd = DeterministicDrift::new(8).unwrap();
    let chain = dd.chain();
    let uniform = dd.grid();
    let moved = Grid::new(vec![Axis::new(graded(0.0, 1.0, 9, 1.3)).unwrap()]).unwrap();
    assert_eq!(moved.shape(), uniform.shape());
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("uniform.ckpt");
    let c = Config {
        checkpoint_every: 1,
        checkpoint_path: Some(ck.clone()),
        ..cfg(Method::Fast, 1.0)
    };
    let done = solve(&dd, &uniform, &chain, c).solution;
    assert_eq!(done.termination, Termination::Converged);
    let resumed = ValueIteration::new(cfg(Method::Fast, 1.0).check().unwrap()).run_from(
        &dd,
        &moved,
        &chain,
        Start::Checkpoint(&ck),
        &mut NoObserver,
    );
    match resumed {
        Err(e) => assert!(
            e.to_string().contains("uniform.ckpt") && e.to_string().contains("another grid"),
            "{e}"
        ),
        Ok(s) => {
            let cold = solve(&dd, &moved, &chain, cfg(Method::Fast, 1.0)).solution;
            panic!(
                "resumed on another grid: {} iterations (cold solve {}), value {:?} vs cold {:?}",
                s.iterations, cold.iterations, s.value, cold.value
            );
        }
    }
}

/// A delta = 1 case found by a random search over graded axes for Synthetic (`[2, 2, 2]` is
/// only its own grid's shape; the grids here are given): the problem, the axes and the
/// `epsilon` of the run.
struct StallCase {
    name: &'static str,
    problem: Synthetic,
    axes: [&'static [f64]; 3],
    epsilon: f64,
}

fn stall_cases() -> Vec<StallCase> {
    vec![
        // Gauss-Seidel and policy iteration both stall (default settings).
        StallCase {
            name: "A",
            problem: Synthetic::new([2, 2, 2], 2, 2, 1, 5802519240357966898).unwrap(),
            axes: [
                &[
                    0.15,
                    0.2185386490452304,
                    0.3404657527020881,
                    0.5195411475882634,
                    0.7892267437878749,
                    0.85,
                ],
                &[
                    1.8,
                    2.4029317284270073,
                    5.21013669984614,
                    7.08743164685037,
                    9.0,
                ],
                &[
                    0.0,
                    33.82806108167342,
                    206.27770758545938,
                    546.2819482864988,
                    850.0,
                ],
            ],
            epsilon: 1e-10,
        },
        // Policy iteration stalls with a wrong value; Gauss-Seidel converges.
        StallCase {
            name: "B",
            problem: Synthetic::new([2, 2, 2], 2, 2, 1, 1339699116124584209).unwrap(),
            axes: [
                &[0.15, 0.4679868621240332, 0.85],
                &[1.8, 6.056224721204196, 9.0],
                &[
                    0.0,
                    63.82062094251259,
                    188.61662791653416,
                    703.5371457807391,
                    850.0,
                ],
            ],
            epsilon: 1e-10,
        },
        // Policy iteration stalls at the right value (only its stopping rule fails).
        StallCase {
            name: "C",
            problem: Synthetic::new([2, 2, 2], 1, 1, 3, 5367306477597513879).unwrap(),
            axes: [
                &[0.15, 0.566363724484214, 0.85],
                &[1.8, 5.179858689559105, 9.0],
                &[0.0, 59.105289586579325, 850.0],
            ],
            epsilon: 1e-10,
        },
        // Policy iteration stalls at the right value with an epsilon 100 times below the
        // default (the uniform axis [0.15, 0.5, 0.85] shows it too).
        StallCase {
            name: "D",
            problem: Synthetic::new([2, 2, 2], 1, 1, 1, 0).unwrap(),
            axes: [
                &[0.15, 0.7318722290553425, 0.85],
                &[1.8, 9.0],
                &[0.0, 850.0],
            ],
            epsilon: 1e-12,
        },
    ]
}

/// The case's grid, or (`uniform`) the uniform grid of the same shape and box.
fn stall_grid(case: &StallCase, uniform: bool) -> Grid {
    Grid::new(
        case.axes
            .iter()
            .map(|a| {
                if uniform {
                    Axis::uniform(a[0], a[a.len() - 1], a.len()).unwrap()
                } else {
                    Axis::new(a.to_vec()).unwrap()
                }
            })
            .collect(),
    )
    .unwrap()
}

/// Gauss-Seidel and policy iteration, with the default cap of 100 000 passes, against plain
/// value iteration (certified bounds): `(method, termination, passes, max |V - V_vi|, max V,
/// bounds verified, last changes)` for each method that fails to converge, to agree within
/// 1e-7 or to certify its bounds.
fn layered_failures(case: &StallCase, g: &Grid) -> Vec<String> {
    let (p, c) = (&case.problem, case.problem.chain().unwrap());
    assert!(
        find_infinite_value(p, g, &c, Interpolation::Linear)
            .unwrap()
            .is_none()
    );
    let vi = solve(p, g, &c, cfg(Method::Fast, 1.0));
    assert!(vi.bounds.unwrap().verified);
    let scale = vmax(&vi.solution.value).max(1.0);
    let mut out = Vec::new();
    for method in [Method::GaussSeidel, Method::PolicyIteration] {
        let r = ValueIteration::new(
            Config {
                method,
                epsilon: case.epsilon,
                ..Config::default()
            }
            .check()
            .unwrap(),
        )
        .solve(p, g, &c, Start::Zero, &mut NoObserver)
        .unwrap();
        let s = &r.solution;
        let d = s
            .value
            .iter()
            .zip(&vi.solution.value)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        let verified = r.bounds.as_ref().is_some_and(|b| b.verified);
        if s.termination != Termination::Converged || d > 1e-7 * scale || !verified {
            out.push(format!(
                "case {} {method:?}: {:?} after {} passes, max |V - V_vi| = {d:.3e} (max V_vi \
                 {scale:.2}), bounds verified {verified}, last changes {:?}",
                case.name,
                s.termination,
                s.iterations,
                &s.residuals[s.residuals.len().saturating_sub(4)..]
            ));
        }
    }
    out
}

/// Regression test. At `delta = 1` on graded grids the layered methods used to stall: in an
/// early layer the change of a pass settled into a cycle above `epsilon` (Gauss-Seidel: the
/// same 1.6189e-10 on every pass from about pass 107, case A; policy iteration: a cycle of 4
/// passes), so they ran to the cap, `MaxIterations`, with the later layers never solved (in A
/// a value off by the whole value, 7885; in B policy iteration off by 3128). The cause: the
/// backup with the self-loop removed, `(r + delta (sum - s V)) / (1 - delta s)`, is right to
/// about one ulp of `V` amplified by `1 / (1 - delta s)`, and a state whose step moves it by a
/// small part of a large cell (`s` near 1) flips between two roundings (forward passes re-sum
/// the expectations, backward passes update them), by more than a small `epsilon`. The fix
/// (`GaussSeidelPlan::rounding_floor`): a layer that makes no new smallest change for 256
/// passes stops at `max(epsilon, its rounding floor)`. Each case must converge, agree with
/// value iteration and have verified bounds. Found by a 300-case random search (GS failed on
/// 6, PI on 9 graded grids; 0 stalls on their uniform twins).
#[test]
fn layered_methods_converge_at_delta_one_on_graded_grids() {
    let failures: Vec<String> = stall_cases()
        .iter()
        .flat_map(|case| layered_failures(case, &stall_grid(case, false)))
        .collect();
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The control of the reproducer above: the same problems on uniform axes of the same shapes
/// and boxes, where Gauss-Seidel and policy iteration converge to value iteration's value (so
/// what the graded axes change is what makes them stall).
#[test]
fn layered_methods_converge_on_the_uniform_twins() {
    // Case D stalls on its uniform twin too, at its epsilon of 1e-12.
    for case in stall_cases().iter().filter(|c| c.epsilon >= 1e-10) {
        let failures = layered_failures(case, &stall_grid(case, true));
        assert!(failures.is_empty(), "{failures:#?}");
    }
}

// ---------------------------------------------------------------------------------------------
// 6. Property tests on random axes
// ---------------------------------------------------------------------------------------------

/// A strictly increasing axis of 2 to 8 points with gaps over three orders of magnitude.
fn random_axis() -> impl Strategy<Value = Vec<f64>> {
    (-5.0f64..5.0, prop::collection::vec(-2.0f64..1.0, 1..8)).prop_map(|(start, logs)| {
        let mut p = vec![start];
        for l in logs {
            let last = p[p.len() - 1];
            p.push(last + 10f64.powf(l));
        }
        p
    })
}

/// A grid of 1 to 3 random axes, node values in `[-100, 100]`, and fractions locating query
/// points (some outside the box).
fn grid_and_values() -> impl Strategy<Value = (Grid, Vec<f64>, Vec<Vec<f64>>)> {
    prop::collection::vec(random_axis(), 1..4).prop_flat_map(|axes| {
        let g = Grid::new(axes.into_iter().map(|p| Axis::new(p).unwrap()).collect()).unwrap();
        let (n, d) = (g.n_nodes(), g.dim());
        (
            Just(g),
            prop::collection::vec(-100.0f64..100.0, n),
            prop::collection::vec(prop::collection::vec(-0.2f64..1.2, d), 8),
        )
    })
}

/// A strictly increasing axis from `lo` to `hi` with random gaps (ratios up to 20).
fn spread_axis(lo: f64, hi: f64) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(0.05f64..1.0, 1..6).prop_map(move |gaps| {
        let total: f64 = gaps.iter().sum();
        let mut p = vec![lo];
        let mut acc = 0.0;
        for g in &gaps[..gaps.len() - 1] {
            acc += g;
            p.push(lo + (hi - lo) * acc / total);
        }
        p.push(hi);
        p
    })
}

/// The checks of `interpolant_hits_nodes_and_stays_in_range` on one grid.
fn check_interpolant(g: &Grid, v: &[f64], fracs: &[Vec<f64>]) -> Result<(), TestCaseError> {
    let d = g.dim();
    for k in 0..g.n_nodes() {
        let x = g.node(k);
        let lin = g.interpolate(v, &x, Interpolation::Linear);
        prop_assert_eq!(lin, v[k], "node {} at {:?}", k, x);
        let cub = g.interpolate(v, &x, Interpolation::Cubic);
        prop_assert!(
            (cub - v[k]).abs() <= 1e-9 * 100.0,
            "cubic at node {}: {} vs {}",
            k,
            cub,
            v[k]
        );
    }
    // An affine function of the coordinates, for the reproduction check.
    let affine = |x: &[f64]| {
        1.0 + x
            .iter()
            .enumerate()
            .map(|(a, c)| (a as f64 - 0.7) * c)
            .sum::<f64>()
    };
    let aff: Vec<f64> = (0..g.n_nodes()).map(|k| affine(&g.node(k))).collect();
    let fmax = aff.iter().fold(0.0, |m: f64, a| m.max(a.abs()));
    for f in fracs {
        let x: Vec<f64> = g
            .axes()
            .iter()
            .zip(f)
            .map(|(ax, f)| ax.min() + f * (ax.max() - ax.min()))
            .collect();
        let s = g.stencil(&x, Interpolation::Linear);
        prop_assert_eq!(s.corners.len(), 1 << d);
        prop_assert!(s.corners.iter().all(|&(_, w)| (0.0..=1.0).contains(&w)));
        let sum: f64 = s.corners.iter().map(|c| c.1).sum();
        prop_assert!((sum - 1.0).abs() <= 1e-14);
        let vals: Vec<f64> = s.corners.iter().map(|&(k, _)| v[k]).collect();
        let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let f = s.apply(v);
        prop_assert!(
            lo - 1e-12 <= f && f <= hi + 1e-12,
            "{} not in [{}, {}]",
            f,
            lo,
            hi
        );
        // Both interpolations reproduce affine functions on these unequal cells (the cubic
        // weights are those of the actual nodes); outside the box, at the clamped point. To
        // rounding: cubic weights on strongly graded cells are large and of both signs, so
        // the tolerance scales with sum |w_c| max |f|.
        let xc: Vec<f64> = x
            .iter()
            .zip(g.axes())
            .map(|(c, ax)| c.clamp(ax.min(), ax.max()))
            .collect();
        let exact = affine(&xc);
        for kind in [Interpolation::Linear, Interpolation::Cubic] {
            let st = g.stencil(&x, kind);
            let wsum: f64 = st.corners.iter().map(|c| c.1.abs()).sum();
            let got = st.apply(&aff);
            let tol = 1e-12 * wsum * fmax.max(1.0);
            prop_assert!(
                (got - exact).abs() <= tol,
                "{:?} at {:?}: {} vs {} (tol {})",
                kind,
                x,
                got,
                exact,
                tol
            );
        }
    }
    Ok(())
}

/// The checks of `solver_on_random_axes` on one problem and grid.
fn check_solver(p: &Synthetic, g: &Grid, delta: f64, seed: u64) -> Result<(), TestCaseError> {
    let c = p.chain().unwrap();
    prop_assert!(check_step_dependencies(p, g).is_ok());
    let size = g.n_nodes() * c.n_states();
    let v = random_values(size, seed ^ 0xabc, 20.0);
    for kind in [Interpolation::Linear, Interpolation::Cubic] {
        let stored = FastBellman::with_stencils(p, g, &c, kind, delta, Stencils::Stored).unwrap();
        let (mut a, mut b) = (vec![0.0; size], vec![0.0; size]);
        stored.apply(&v, &mut a).unwrap();
        reference::bellman(p, g, &c, kind, delta, &v, &mut b).unwrap();
        for (x, y) in a.iter().zip(&b) {
            prop_assert!(
                (x - y).abs() <= 1e-12 * y.abs().max(1.0),
                "{:?}: {} vs {}",
                kind,
                x,
                y
            );
        }
        // (no table when it would not be smaller than the triples)
        if let Ok(tabled) = FastBellman::with_stencils(p, g, &c, kind, delta, Stencils::Separable) {
            let mut t = vec![0.0; size];
            tabled.apply(&v, &mut t).unwrap();
            prop_assert!(same_bits(&a, &t), "{:?}: separable differs", kind);
        }
    }
    let vi = solve(p, g, &c, cfg(Method::Fast, delta));
    let scale = vmax(&vi.solution.value).max(1.0);
    for method in [Method::GaussSeidel, Method::PolicyIteration] {
        let r = solve(p, g, &c, cfg(method, delta));
        for (x, y) in r.solution.value.iter().zip(&vi.solution.value) {
            prop_assert!(
                (x - y).abs() <= 1e-8 * scale,
                "{:?} delta {}: {} vs {}",
                method,
                delta,
                x,
                y
            );
        }
        prop_assert!(r.bounds.unwrap().verified);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// On random non-uniform grids (1 to 3 axes of 2 to 8 points, gaps over three orders of
    /// magnitude) with random node values: the interpolant at every node is the node's value
    /// (exactly for linear, to rounding for cubic); at any point a linear stencil has `2^d`
    /// corners with weights in `[0, 1]` summing to 1 and the interpolant lies within the
    /// range of its corners' values; linear and cubic reproduce affine functions.
    #[test]
    fn interpolant_hits_nodes_and_stays_in_range((g, v, fracs) in grid_and_values()) {
        check_interpolant(&g, &v, &fracs)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// Synthetic on random non-uniform axes: the declaration holds; the fast sweep equals the
    /// literal one (1e-12 relative) and the separable sweep the stored one (to the bit), linear
    /// and cubic; Gauss-Seidel and policy iteration reach plain value iteration's value with
    /// verified bounds (`delta < 1`: at `delta = 1` the same search finds the stalls of
    /// `layered_methods_converge_at_delta_one_on_graded_grids`).
    #[test]
    fn solver_on_random_axes(
        s in spread_axis(0.15, 0.85),
        m in spread_axis(1.8, 9.0),
        q in spread_axis(0.0, 850.0),
        loads in 1usize..4, bounds in 1usize..3, nnz in 1usize..4,
        seed in any::<u64>(), delta in 0.5f64..0.98,
    ) {
        let p = Synthetic::new([2, 2, 2], loads, bounds, nnz, seed).unwrap();
        let axes = [s, m, q].map(|pts| Axis::new(pts).unwrap());
        check_solver(&p, &Grid::new(axes.to_vec()).unwrap(), delta, seed)?;
    }
}
