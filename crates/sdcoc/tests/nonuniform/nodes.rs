//! Where nodes coincide: nodes nobody reads change nothing; an explicit axis equal to a
//! uniform one changes nothing, to the bit.

use super::helpers::*;
use sdcoc::TransitionMatrix;
use sdcoc::grid::{Axis, Grid, Interpolation};
use sdcoc::problem::{Problem, Transition};
use sdcoc::test_problems::{DeterministicDrift, RandomWalk, Synthetic, TwoStateStorm};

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
