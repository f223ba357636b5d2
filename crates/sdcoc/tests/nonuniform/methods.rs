//! Every method agrees on a graded grid; separable tables are exact there; the solver on
//! random axes (property test).

use super::helpers::*;
use proptest::prelude::*;
use sdcoc::grid::{Axis, Grid, Interpolation};
use sdcoc::problem::{Problem, Transition};
use sdcoc::solver::separable::{Redeclared, SuccessorTable, check_step_dependencies};
use sdcoc::solver::{
    FastBellman, GaussSeidelPlan, Method, Report, Stencils, find_infinite_value, reference,
};
use sdcoc::test_problems::Synthetic;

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
