//! A control variate for the Monte Carlo mean of the total reward (at `delta = 1`, the
//! expected exit time of paper eq. (37)): the same expectation as the plain sample mean, with
//! far less variance when a good approximation of the value is at hand.
//!
//! **The estimator.** Let `h(x, w)` be any bounded function, taken as 0 where `(x, w)` is
//! not admissible and after a step that exits. Along a chain-driven run `s_t = (x_t, w_t)`,
//! the increments `h(s_{t+1}) - E[h(s_{t+1}) | s_t]` have conditional mean zero: `x_{t+1}`
//! is the deterministic step of `(x_t, u_t, w_t)`, and `w_{t+1}` is drawn from row `w_t` of
//! the chain, so `E[h(s_{t+1}) | s_t] = sum_j p_{w_t j} h(x_{t+1}, j)`. Their sum up to the
//! exit, with the first draw's term `h(s_0) - sum_j pi_j h(x_0, j)` for a random `w_0`, is a
//! martingale stopped at the exit time, and has mean zero (optional stopping: `h` is bounded
//! and the exit time is integrable, or the run is censored at `max_steps`). So each run's
//!
//! ```text
//! Y = sum_{t < tau} r_t - M_tau
//! ```
//!
//! has the mean of the total reward **whatever `h` is**; its variance depends on `h`. When
//! `h` is the policy's own value (`h = r + E h` inside G), `Y = h(x_0, pi)` on every run, with
//! no variance at all; with the solver's interpolated value, what remains is the Bellman
//! error of `h` accumulated along the run. The runs are independent, so the interval of the
//! mean is the usual `mean -+ 1.96 sd(Y) / sqrt(N)`. This is the "approximating martingale"
//! control variate of Henderson and Glynn (2002, *Approximating martingales for variance
//! reduction in Markov process simulation*, Math. Oper. Res. 27(2)).
//!
//! The function needs the runs' trajectories ([`super::MonteCarloConfig::record_trajectories`]);
//! it replays each recorded step through [`Problem::step`], so the chain and problem must be
//! those the runs were flown with (a replayed sequence has no chain to condition on).

use super::{InitialDisturbance, MonteCarloResult};
use crate::problem::{Problem, Transition};
use crate::{Error, Result, TransitionMatrix};
use rayon::prelude::*;

/// The control-variate estimate of a study's mean total reward (see the
/// [module](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct ControlVariateEstimate {
    /// Each run's corrected total reward `Y = sum r_t - M_tau`, in run order.
    pub corrected: Vec<f64>,
    /// The mean of `Y`: an estimate of the same expectation as the plain mean.
    pub mean: f64,
    /// The sample standard deviation of `Y` (0 for one run).
    pub std_dev: f64,
    /// 95% confidence interval of the mean, `mean -+ 1.96 std_dev / sqrt(N)`.
    pub ci95: (f64, f64),
    /// The plain sample variance of the total reward over that of `Y` (how many times fewer
    /// runs the corrected mean needs for the same interval; infinite when `Y` has no
    /// variance and the plain reward has some, 1 when neither has).
    pub variance_ratio: f64,
}

/// The control-variate estimate of the mean total reward of `result`, a study flown by
/// [`super::simulate`] with [`super::Disturbance::Chain`] `{ chain, initial }` from `x0`, with
/// trajectories recorded; `h(x, w)` is the approximation of the value (evaluated only at
/// admissible `(x, w)`; 0 elsewhere). Errors: no trajectories, a trajectory that does not fit
/// the problem, or an `h` that is not finite.
///
/// ```
/// use sdcoc::montecarlo::{control_variate, simulate, Disturbance, InitialDisturbance, MonteCarloConfig};
/// use sdcoc::test_problems::RandomWalk;
/// let rw = RandomWalk::new(4).unwrap();
/// let chain = rw.chain();
/// let init = InitialDisturbance::Distribution(vec![0.5, 0.5]);
/// let d = Disturbance::Chain { chain: &chain, initial: &init };
/// let cfg = MonteCarloConfig { runs: 200, seed: 7, record_trajectories: true, ..Default::default() };
/// let r = simulate(&rw, &|_: &[f64], _, _| 0, d, &[2.0], &cfg).unwrap();
/// // the walk's exact value: one step, then k (N - k) from where the step lands
/// let exact = |x: &[f64], w: usize| {
///     let k = x[0] + 2.0 * w as f64 - 1.0;
///     1.0 + k * (4.0 - k)
/// };
/// let cv = control_variate(&rw, &chain, &init, &[2.0], &r, exact).unwrap();
/// assert!((cv.mean - 4.0).abs() < 1e-9 && cv.std_dev < 1e-9);
/// assert!((r.mean - 4.0).abs() > 1e-3); // the plain mean has Monte Carlo noise
/// ```
pub fn control_variate<P: Problem, H: Fn(&[f64], usize) -> f64 + Sync>(
    problem: &P,
    chain: &TransitionMatrix,
    initial: &InitialDisturbance,
    x0: &[f64],
    result: &MonteCarloResult,
    h: H,
) -> Result<ControlVariateEstimate> {
    let Some(trajs) = &result.trajectories else {
        return Err(Error::Mismatch(
            "the control variate needs the runs' trajectories (record_trajectories)".into(),
        ));
    };
    if trajs.len() != result.runs.len() || result.runs.is_empty() {
        return Err(Error::Mismatch(format!(
            "{} trajectories for {} runs",
            trajs.len(),
            result.runs.len()
        )));
    }
    let nw = problem.n_disturbances();
    if chain.n_states() != nw {
        return Err(Error::Mismatch(format!(
            "chain has {} states, the problem {nw} disturbances",
            chain.n_states()
        )));
    }
    let value = |x: &[f64], w: usize| -> Result<f64> {
        if !problem.admissible(x, w) {
            return Ok(0.0);
        }
        let v = h(x, w);
        if v.is_finite() {
            Ok(v)
        } else {
            Err(Error::Numerical {
                iteration: 0,
                reason: format!("the control variate's value at {x:?}, w = {w} is {v}"),
            })
        }
    };
    // The first draw's expectation, sum_j pi_j h(x_0, j) (none for a fixed w_0).
    let first = match initial {
        InitialDisturbance::State(_) => None,
        InitialDisturbance::Distribution(p) => {
            let mut e = 0.0;
            for (j, &pj) in p.iter().enumerate() {
                if pj > 0.0 {
                    e += pj * value(x0, j)?;
                }
            }
            Some(e)
        }
    };
    let d = problem.dim();
    let corrected: Vec<f64> = result
        .runs
        .par_iter()
        .zip(trajs.par_iter())
        .map(|(run, tr)| -> Result<f64> {
            let bad = || Error::Mismatch(format!("a trajectory does not fit a {d}-D problem"));
            if tr.x.len() != d * tr.w.len() || tr.w.is_empty() || tr.u.len() > tr.w.len() {
                return Err(bad());
            }
            let mut m = match first {
                Some(e) => value(x0, tr.w[0])? - e,
                None => 0.0,
            };
            let mut next = vec![0.0; d];
            for (t, &u) in tr.u.iter().enumerate() {
                let x = &tr.x[t * d..(t + 1) * d];
                let w = tr.w[t];
                if w >= nw {
                    return Err(bad());
                }
                if let Transition::Exit(_) = problem.step(x, u, w, &mut next) {
                    // h is 0 after an exit, whatever is drawn: the increment is 0.
                    break;
                }
                let Some(&w1) = tr.w.get(t + 1) else {
                    return Err(bad());
                };
                let mut expected = 0.0;
                for &(j, p) in chain.row(w) {
                    expected += p * value(&next, j)?;
                }
                m += value(&next, w1)? - expected;
            }
            Ok(run.total_reward - m)
        })
        .collect::<Result<_>>()?;
    let n = corrected.len() as f64;
    let (mean, var) = mean_var(&corrected);
    let plain: Vec<f64> = result.runs.iter().map(|r| r.total_reward).collect();
    let (_, plain_var) = mean_var(&plain);
    let std_dev = var.sqrt();
    let half = 1.96 * std_dev / n.sqrt();
    let variance_ratio = if var > 0.0 {
        plain_var / var
    } else if plain_var > 0.0 {
        f64::INFINITY
    } else {
        1.0
    };
    Ok(ControlVariateEstimate {
        corrected,
        mean,
        std_dev,
        ci95: (mean - half, mean + half),
        variance_ratio,
    })
}

/// Mean and sample variance (0 for one value).
pub(super) fn mean_var(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::montecarlo::{Disturbance, MonteCarloConfig, simulate};
    use crate::test_problems::RandomWalk;
    use proptest::prelude::*;

    fn study(n: usize, runs: usize, seed: u64, x0: f64) -> (RandomWalk, MonteCarloResult) {
        let rw = RandomWalk::new(n).unwrap();
        let chain = rw.chain();
        let init = InitialDisturbance::Distribution(vec![0.5, 0.5]);
        let d = Disturbance::Chain {
            chain: &chain,
            initial: &init,
        };
        let cfg = MonteCarloConfig {
            runs,
            seed,
            record_trajectories: true,
            ..Default::default()
        };
        let r = simulate(&rw, &|_: &[f64], _, _| 0, d, &[x0], &cfg).unwrap();
        (rw, r)
    }

    /// The walk's exact value on `{0, ..., n}`: `V(x, w) = 1 + k (n - k)` with `k` where the
    /// step of `w` lands.
    fn exact(n: f64) -> impl Fn(&[f64], usize) -> f64 + Sync {
        move |x: &[f64], w: usize| {
            let k = x[0] + 2.0 * w as f64 - 1.0;
            1.0 + k * (n - k)
        }
    }

    /// With the exact value the corrected reward is `E[tau] = k (N - k)` on every run.
    #[test]
    fn the_exact_value_leaves_no_variance() {
        let (rw, r) = study(10, 300, 3, 4.0);
        let init = InitialDisturbance::Distribution(vec![0.5, 0.5]);
        let cv = control_variate(&rw, &rw.chain(), &init, &[4.0], &r, exact(10.0)).unwrap();
        for y in &cv.corrected {
            assert!((y - 24.0).abs() < 1e-9, "{y}");
        }
        assert!(cv.variance_ratio.is_infinite());
        assert!(r.std_dev > 1.0);
    }

    /// The zero function changes nothing: the plain mean and interval.
    #[test]
    fn a_zero_variate_is_the_plain_mean() {
        let (rw, r) = study(8, 100, 5, 3.0);
        let init = InitialDisturbance::Distribution(vec![0.5, 0.5]);
        let cv = control_variate(&rw, &rw.chain(), &init, &[3.0], &r, |_: &[f64], _| 0.0).unwrap();
        assert!((cv.mean - r.mean).abs() < 1e-12);
        assert!((cv.ci95.0 - r.ci95.0).abs() < 1e-9);
        assert_eq!(cv.variance_ratio, 1.0);
    }

    /// Without trajectories, or with a value that is not finite, it says so.
    #[test]
    fn missing_trajectories_and_bad_values_are_errors() {
        let (rw, mut r) = study(6, 10, 1, 2.0);
        let init = InitialDisturbance::State(0);
        let e = control_variate(&rw, &rw.chain(), &init, &[2.0], &r, |_: &[f64], _| f64::NAN)
            .unwrap_err();
        assert!(e.to_string().contains("NaN"), "{e}");
        r.trajectories = None;
        let e =
            control_variate(&rw, &rw.chain(), &init, &[2.0], &r, |_: &[f64], _| 0.0).unwrap_err();
        assert!(e.to_string().contains("trajectories"), "{e}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(16))]
        /// Unbiased whatever the approximation: with a wrong value (the exact one plus a
        /// random quadratic), the corrected mean over many runs stays within its interval of
        /// the exact `k (N - k)`, and the interval is honest (its half-width is not zero).
        #[test]
        fn any_approximation_keeps_the_mean(a in -3.0f64..3.0, b in -20.0f64..20.0, seed in 0u64..1000) {
            let (rw, r) = study(10, 2000, seed, 4.0);
            let init = InitialDisturbance::Distribution(vec![0.5, 0.5]);
            let ex = exact(10.0);
            let cv = control_variate(&rw, &rw.chain(), &init, &[4.0], &r, |x: &[f64], w| {
                ex(x, w) + a * x[0] * x[0] + b + w as f64
            })
            .unwrap();
            prop_assert!(cv.std_dev > 0.0);
            let half = 0.5 * (cv.ci95.1 - cv.ci95.0);
            // 4.5 standard errors: a false failure about once in 10^5 cases
            prop_assert!((cv.mean - 24.0).abs() <= 4.5 / 1.96 * half + 1e-9,
                "mean {} half-width {}", cv.mean, half);
        }
    }
}
