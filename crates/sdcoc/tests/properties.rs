//! Property tests: fast == reference, bounds of V, interpolation, contraction and monotonicity.

#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use sdcoc::grid::{Axis, Grid, Interpolation};
use sdcoc::problem::{Problem, Transition};
use sdcoc::solver::{FastBellman, reference};
use sdcoc::test_problems::Synthetic;

/// Delegates to a problem but gives every `w` its own admissibility key.
struct OwnKeys<P>(P);

impl<P: Problem> Problem for OwnKeys<P> {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn n_controls(&self) -> usize {
        self.0.n_controls()
    }
    fn neutral_control(&self) -> usize {
        self.0.neutral_control()
    }
    fn n_disturbances(&self) -> usize {
        self.0.n_disturbances()
    }
    fn step(&self, x: &[f64], u: usize, w: usize, next: &mut [f64]) -> Transition {
        self.0.step(x, u, w, next)
    }
    fn admissible(&self, x: &[f64], w: usize) -> bool {
        self.0.admissible(x, w)
    }
}

fn small_problem() -> impl Strategy<Value = (Synthetic, u64)> {
    (
        2usize..5,
        2usize..5,
        2usize..8,
        1usize..4,
        1usize..4,
        1usize..6,
        any::<u64>(),
    )
        .prop_map(|(a, b, c, l, bo, nnz, seed)| {
            (
                Synthetic::new([a, b, c], l, bo, nnz, seed).unwrap_or_else(|_| unreachable!()),
                seed,
            )
        })
}

fn random_values(n: usize, seed: u64, scale: f64) -> Vec<f64> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| rng.random_range(0.0..scale)).collect()
}

fn sorted_axis() -> impl Strategy<Value = Vec<f64>> {
    (-5.0f64..5.0, prop::collection::vec(0.1f64..2.0, 1..5)).prop_map(|(start, gaps)| {
        let mut p = vec![start];
        for g in gaps {
            let last = p[p.len() - 1];
            p.push(last + g);
        }
        p
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn fast_equals_reference((p, seed) in small_problem(), delta in 0.5f64..=1.0, cubic in any::<bool>()) {
        let grid = p.grid().unwrap();
        let chain = p.chain().unwrap();
        let kind = if cubic { Interpolation::Cubic } else { Interpolation::Linear };
        let n = grid.n_nodes() * p.n_disturbances();
        let v = random_values(n, seed ^ 0x55, 10.0);
        let mut a = vec![0.0; n];
        let mut b = vec![0.0; n];
        let fast = FastBellman::new(&p, &grid, &chain, kind, delta).unwrap();
        let ra = fast.apply(&v, &mut a).unwrap();
        let rb = reference::bellman(&p, &grid, &chain, kind, delta, &v, &mut b).unwrap();
        for (x, y) in a.iter().zip(&b) {
            prop_assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{x} vs {y}");
        }
        prop_assert!((ra - rb).abs() <= 1e-12 * (1.0 + rb.abs()));
        // and without grouping of admissibility
        let own = OwnKeys(p.clone());
        let fast = FastBellman::new(&own, &grid, &chain, kind, delta).unwrap();
        fast.apply(&v, &mut a).unwrap();
        for (x, y) in a.iter().zip(&b) {
            prop_assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()));
        }
    }

    #[test]
    fn value_is_bounded((p, _seed) in small_problem(), delta in 0.3f64..0.95) {
        let grid = p.grid().unwrap();
        let chain = p.chain().unwrap();
        let n = grid.n_nodes() * p.n_disturbances();
        let fast = FastBellman::new(&p, &grid, &chain, Interpolation::Linear, delta).unwrap();
        let mut v = vec![0.0; n];
        let mut w = vec![0.0; n];
        for _ in 0..60 {
            fast.apply(&v, &mut w).unwrap();
            std::mem::swap(&mut v, &mut w);
            for &x in &v {
                prop_assert!(x >= 0.0 && x <= 1.0 / (1.0 - delta) + 1e-9);
            }
        }
    }

    #[test]
    fn bellman_is_monotone_contraction((p, seed) in small_problem(), delta in 0.3f64..0.99) {
        let grid = p.grid().unwrap();
        let chain = p.chain().unwrap();
        let n = grid.n_nodes() * p.n_disturbances();
        let fast = FastBellman::new(&p, &grid, &chain, Interpolation::Linear, delta).unwrap();
        let v1 = random_values(n, seed, 5.0);
        let bump = random_values(n, seed.wrapping_add(1), 1.0);
        let v2: Vec<f64> = v1.iter().zip(&bump).map(|(a, b)| a + b).collect();
        let (mut t1, mut t2) = (vec![0.0; n], vec![0.0; n]);
        fast.apply(&v1, &mut t1).unwrap();
        fast.apply(&v2, &mut t2).unwrap();
        let dist = v1.iter().zip(&v2).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let tdist = t1.iter().zip(&t2).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        prop_assert!(tdist <= delta * dist + 1e-12);
        for (a, b) in t1.iter().zip(&t2) {
            prop_assert!(a <= &(b + 1e-12));
        }
    }

    #[test]
    fn interpolation_reproduces_affine_and_nodes(
        ax in prop::collection::vec(sorted_axis(), 1..4),
        coef in prop::collection::vec(-3.0f64..3.0, 4),
        frac in prop::collection::vec(-0.2f64..1.2, 3),
    ) {
        let grid = Grid::new(ax.into_iter().map(|p| Axis::new(p).unwrap()).collect()).unwrap();
        let d = grid.dim();
        let f = |x: &[f64]| coef[3] + (0..d).map(|a| coef[a] * x[a]).sum::<f64>();
        let v: Vec<f64> = (0..grid.n_nodes()).map(|k| f(&grid.node(k))).collect();
        for kind in [Interpolation::Linear, Interpolation::Cubic] {
            for k in 0..grid.n_nodes() {
                let x = grid.node(k);
                prop_assert!((grid.interpolate(&v, &x, kind) - v[k]).abs() < 1e-9);
            }
            // inside the box: affine reproduced; outside: clamped to the box
            let x: Vec<f64> = (0..d).map(|a| {
                let axis = &grid.axes()[a];
                axis.min() + frac[a] * (axis.max() - axis.min())
            }).collect();
            let xc: Vec<f64> = (0..d).map(|a| x[a].clamp(grid.axes()[a].min(), grid.axes()[a].max())).collect();
            prop_assert!((grid.interpolate(&v, &x, kind) - f(&xc)).abs() < 1e-9);
        }
    }

    /// Interpolation over the valid nodes: every node valid is plain interpolation; with
    /// some rejected, a convex combination of the valid corners' values (linear), so
    /// bounded by their min and max, and `None` only when no
    /// corner is valid.
    #[test]
    fn interpolation_over_valid_nodes(
        ax in prop::collection::vec(sorted_axis(), 1..4),
        frac in prop::collection::vec(0.0f64..1.0, 3),
        seed in any::<u64>(),
        cut in 0.0f64..1.0,
    ) {
        let grid = Grid::new(ax.into_iter().map(|p| Axis::new(p).unwrap()).collect()).unwrap();
        let d = grid.dim();
        let v = random_values(grid.n_nodes(), seed, 10.0);
        let x: Vec<f64> = (0..d).map(|a| {
            let axis = &grid.axes()[a];
            axis.min() + frac[a] * (axis.max() - axis.min())
        }).collect();
        for kind in [Interpolation::Linear, Interpolation::Cubic] {
            let all = grid.interpolate_valid(&v, &x, kind, |_| true).unwrap();
            prop_assert_eq!(all.to_bits(), grid.interpolate(&v, &x, kind).to_bits());
        }
        // reject the nodes whose first coordinate is above a cut
        let cut_at = grid.axes()[0].min() + cut * (grid.axes()[0].max() - grid.axes()[0].min());
        let valid = |k: usize| grid.node(k)[0] <= cut_at;
        let st = grid.stencil(&x, Interpolation::Linear);
        let kept: Vec<f64> = st.corners.iter().filter(|&&(k, w)| w > 0.0 && valid(k)).map(|&(k, _)| v[k]).collect();
        let any_valid = st.corners.iter().any(|&(k, _)| valid(k));
        match grid.interpolate_valid(&v, &x, Interpolation::Linear, valid) {
            None => prop_assert!(!any_valid || st.corners.iter().all(|&(k, w)| !valid(k) || w == 0.0)),
            Some(f) => {
                prop_assert!(any_valid);
                if !kept.is_empty() {
                    let lo = kept.iter().copied().fold(f64::INFINITY, f64::min);
                    let hi = kept.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    prop_assert!(f >= lo - 1e-9 && f <= hi + 1e-9, "{f} outside [{lo}, {hi}]");
                }
            }
        }
    }
}

#[test]
fn paper_sized_plan_builds() {
    // Only the plan's size: a sweep of this size belongs in the benchmarks.
    let p = Synthetic::new([13, 15, 51], 2, 2, 3, 1).unwrap();
    let grid = p.grid().unwrap();
    let chain = p.chain().unwrap();
    let fast = FastBellman::new(&p, &grid, &chain, Interpolation::Linear, 1.0).unwrap();
    let bytes = fast.plan_bytes();
    assert!(bytes >= 9945 * 4 * 3 * 4 + 9945 * 4, "{bytes}");
    assert!(bytes <= 9945 * 4 * 3 * (12 * 3 + 4) + 9945 * 4, "{bytes}");
}

/// `Solution::interpolate_admissible` in a cut cell: a point admissible for `w` whose upper
/// `p` corners are not (the synthetic problem's bound `p <= 437.25` for `w = 0` falls inside
/// the cell `[397.5, 477]`) is interpolated over the lower corners alone, which the plain
/// interpolation mixes with the 0 stored above the bound; where every corner is admissible
/// the two agree to the bit.
#[test]
fn admissible_interpolation_in_a_cut_cell() {
    use sdcoc::policy::NO_CONTROL;
    use sdcoc::solver::{Config, NoObserver, ValueIteration};
    let p = Synthetic::new([5, 4, 11], 2, 2, 3, 1).unwrap();
    let grid = p.grid().unwrap();
    let chain = p.chain().unwrap();
    let cfg = Config {
        delta: 0.9,
        epsilon: 1e-9,
        ..Config::default()
    };
    let sol = ValueIteration::new(cfg.check().unwrap())
        .run(&p, &grid, &chain, &mut NoObserver)
        .unwrap();
    let n = grid.n_nodes();
    let x = [0.5, 5.0, 420.0];
    assert!(p.admissible(&x, 0) && !p.admissible(&[0.5, 5.0, 477.0], 0));
    let st = grid.stencil(&x, Interpolation::Linear);
    let (mut num, mut den, mut cut) = (0.0, 0.0, false);
    for &(k, w) in &st.corners {
        if sol.policy[k] == NO_CONTROL {
            assert_eq!(sol.value[k], 0.0);
            cut = true;
        } else {
            num += w * sol.value[k];
            den += w;
        }
    }
    assert!(cut && den > 0.0 && den < 1.0);
    let masked = sol.interpolate_admissible(&x, 0);
    assert!((masked - num / den).abs() < 1e-12);
    assert!(masked > sol.interpolate(&x, 0) + 1e-6);
    // every corner admissible: the same number as plain interpolation
    let y = [0.5, 5.0, 300.0];
    let st = grid.stencil(&y, Interpolation::Linear);
    assert!(st.corners.iter().all(|&(k, _)| sol.policy[k] != NO_CONTROL));
    assert_eq!(
        sol.interpolate_admissible(&y, 0).to_bits(),
        sol.interpolate(&y, 0).to_bits()
    );
    assert_eq!(sol.value.len(), n * p.n_disturbances());
}
