//! Tests across the module: recovery of a known chain by the estimator of eq. (35), and
//! property tests of the invariants (rows sum to 1, every sample in exactly one cell, the
//! stationary distribution is a fixed point).

use super::*;
use proptest::prelude::*;

/// A chain estimated from a long path sampled from a known chain recovers it.
///
/// Tolerance: with `n` visits to a state the standard error of an estimated `p_ij` is
/// `sqrt(p (1 - p) / n) <= 0.5 / sqrt(n)`; with 200 000 steps over 3 states each state is
/// visited at least ~40 000 times, so the error is below 0.0025, and 0.01 is four standard
/// errors.
#[test]
fn recovers_known_chain() {
    let p = TransitionMatrix::from_dense(&[
        vec![0.7, 0.2, 0.1],
        vec![0.3, 0.4, 0.3],
        vec![0.0, 0.5, 0.5],
    ])
    .unwrap();
    let values = [10.0, 20.0, 30.0];
    let path = simulate_path(&p, 0, 200_000, 2021).unwrap();
    let samples: Vec<Vec<f64>> = path.iter().map(|&s| vec![values[s]]).collect();
    let chain = EstimatedChain::from_sequence(&[("w", Binning::Count(3))], &samples).unwrap();
    assert!(chain.self_loop_rows().is_empty());
    for i in 0..3 {
        for j in 0..3 {
            let (want, got) = (p.get(i, j), chain.transitions().get(i, j));
            assert!((want - got).abs() < 0.01, "p[{i}][{j}]: {got} vs {want}");
        }
    }
    // Representatives are the values themselves (each cell holds one distinct value).
    for (c, v) in chain.cells().iter().zip(values) {
        assert!((c.representative[0] - v).abs() < 1e-9);
    }
    // The empirical occupancy matches the stationary distribution within 0.01.
    let pi = stationary_distribution(&p, 1e-13, 100_000).pi;
    for (c, want) in chain.cells().iter().zip(pi) {
        let got = c.count as f64 / samples.len() as f64;
        assert!((got - want).abs() < 0.01, "{got} vs {want}");
    }
}

fn samples_strategy() -> impl Strategy<Value = Vec<Vec<f64>>> {
    prop::collection::vec(prop::collection::vec(-1.0e3..1.0e3f64, 2..=2), 1..300)
}

fn row_sums_ok(p: &TransitionMatrix) -> bool {
    p.rows()
        .iter()
        .all(|r| (r.iter().map(|&(_, x)| x).sum::<f64>() - 1.0).abs() <= ROW_SUM_TOLERANCE)
}

proptest! {
    #[test]
    fn estimated_rows_sum_to_one(samples in samples_strategy(), nb0 in 1usize..12, nb1 in 1usize..6) {
        let c = EstimatedChain::from_sequence(
            &[("a", Binning::Count(nb0)), ("b", Binning::Count(nb1))],
            &samples,
        ).unwrap();
        prop_assert!(row_sums_ok(c.transitions()));
        prop_assert_eq!(c.transitions().n_states(), nb0 * nb1);
        let total: usize = c.cells().iter().map(|x| x.count).sum();
        prop_assert_eq!(total, samples.len());
    }

    #[test]
    fn every_sample_in_exactly_one_cell(samples in samples_strategy(), nb0 in 1usize..12, nb1 in 1usize..6) {
        let c = EstimatedChain::from_sequence(
            &[("a", Binning::Count(nb0)), ("b", Binning::Count(nb1))],
            &samples,
        ).unwrap();
        let g = c.grid();
        for s in &samples {
            let n_hits = (0..g.n_cells())
                .filter(|&cell| {
                    g.multi_index(cell).iter().zip(g.axes()).zip(s).all(|((&b, a), &v)| {
                        let e = a.edges();
                        let last = b + 1 == a.n_bins();
                        v >= e[b] && (v < e[b + 1] || (last && v <= e[b + 1]))
                    })
                })
                .count();
            prop_assert_eq!(n_hits, 1);
            prop_assert!(g.cell_of(s).is_some());
        }
    }

    #[test]
    fn stationary_is_fixed_point(weights in prop::collection::vec(prop::collection::vec(0.0..1.0f64, 5), 5)) {
        // Dense rows, each with a positive diagonal so the chain is aperiodic.
        let rows: Vec<Vec<f64>> = weights.iter().enumerate().map(|(i, w)| {
            let mut w = w.clone();
            w[i] += 0.1;
            let s: f64 = w.iter().sum();
            w.iter().map(|x| x / s).collect()
        }).collect();
        let p = TransitionMatrix::from_dense(&rows).unwrap();
        let s = stationary_distribution(&p, 1e-13, 1_000_000);
        prop_assert!(s.converged);
        prop_assert!((s.pi.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let q = left_multiply(&p, &s.pi);
        for (a, b) in s.pi.iter().zip(&q) {
            prop_assert!((a - b).abs() < 1e-10);
        }
    }
}
