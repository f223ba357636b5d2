//! Interpolation and stencils on non-uniform axes, and their property tests on random axes.

use super::helpers::*;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use sdcoc::grid::{Axis, Grid, Interpolation, Stencil};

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
