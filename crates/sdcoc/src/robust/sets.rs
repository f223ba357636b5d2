//! The sets of transition rows around an estimated row and the worst case over them: the
//! L1 ball of Weissman's concentration bound ([`l1_radius`], the greedy shift of mass of
//! [`worst_expectation`]) and the box of binomial KL intervals ([`kl_interval`], the greedy
//! fill of [`worst_in_box`]), the L1 ball of a Dirichlet posterior's credible region
//! ([`dirichlet_l1_radius`]), robust dynamic programming (Nilim and El Ghaoui 2005; Iyengar
//! 2005). The chains that carry these sets are in [`super::UncertainChain`].

use crate::{Error, Result};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Gamma};

/// The L1 radius that holds the true row with probability at least `1 - alpha`, from `n`
/// transitions counted into a row over `support` possible successors (Weissman, Ordentlich,
/// Seroussi, Verdu and Weinberger, HP Labs tech. report HPL-2003-97, 2003:
/// `P(||p_hat - p||_1 >= eps) <= (2^S - 2) exp(-n eps^2 / 2)`):
/// `eps = sqrt(2 / n * ln((2^S - 2) / alpha))`, capped at 2 (the whole simplex). A row with no
/// count, or a single possible successor, gets 2 and 0.
///
/// Fails on `alpha` outside (0, 1).
pub fn l1_radius(n: u64, support: usize, alpha: f64) -> Result<f64> {
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(Error::InvalidParameter {
            name: "alpha".into(),
            value: alpha.to_string(),
            reason: "the confidence level's complement must be in (0, 1)".into(),
        });
    }
    if support <= 1 {
        return Ok(0.0);
    }
    if n == 0 {
        return Ok(2.0);
    }
    // ln(2^S - 2) without overflow for large S.
    let s = support as f64;
    let ln_sets = s * std::f64::consts::LN_2 + (-(2.0f64.powf(1.0 - s))).ln_1p();
    let eps = (2.0 / n as f64 * (ln_sets - alpha.ln())).sqrt();
    Ok(eps.min(2.0))
}

/// Uniform prior mass of the Dirichlet credible sets: a row's posterior is
/// `Dirichlet(n p_hat_j + DIRICHLET_PRIOR_MASS / S)` over its `S` candidates, so a candidate the
/// row never went to (one the prior's reach or the user's envelope adds) keeps a little
/// posterior mass, as a uniform pseudo-count of one transition spread over the candidates.
pub const DIRICHLET_PRIOR_MASS: f64 = 1.0;

/// The L1 radius of a Bayesian credible ball around an estimated row (Petrik and Russel,
/// "Beyond confidence regions: tight Bayesian ambiguity sets for robust MDPs", NeurIPS 2019,
/// their BCI set): the `1 - alpha` quantile of `||q - center||_1` over `samples` draws
/// `q ~ Dirichlet(concentration)` from `rng` (the k-th smallest distance with
/// `k = ceil((1 - alpha) samples)`). Under that posterior the ball holds the true row with
/// probability `1 - alpha`, up to the sampling error of the quantile. It is smaller than
/// Weissman's [`l1_radius`], whose `S ln 2` term pays for every subset of the successors
/// (about 0.7 of it for a row of 5 candidates at `alpha = 0.01`, 20 to 10 000 counts; the
/// unit tests).
///
/// `center` and `concentration` are indexed alike (the row's candidates). A single
/// candidate gives 0; a row whose concentrations are all 0 gives 2 (the whole simplex).
/// Fails on `alpha` outside (0, 1), on `samples < 1 / alpha` (the quantile would be the
/// largest draw's or beyond it), on lengths that differ, and on a concentration that is
/// negative or not finite.
pub fn dirichlet_l1_radius(
    center: &[f64],
    concentration: &[f64],
    alpha: f64,
    samples: usize,
    rng: &mut ChaCha8Rng,
) -> Result<f64> {
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(Error::InvalidParameter {
            name: "alpha".into(),
            value: alpha.to_string(),
            reason: "the credible level's complement must be in (0, 1)".into(),
        });
    }
    if (samples as f64) * alpha < 1.0 {
        return Err(Error::InvalidParameter {
            name: "samples".into(),
            value: samples.to_string(),
            reason: format!(
                "expected at least 1 / alpha = {:.0} draws",
                (1.0 / alpha).ceil()
            ),
        });
    }
    if center.len() != concentration.len() {
        return Err(Error::Mismatch(format!(
            "{} probabilities and {} concentrations",
            center.len(),
            concentration.len()
        )));
    }
    if let Some(a) = concentration
        .iter()
        .find(|a| !(a.is_finite() && **a >= 0.0))
    {
        return Err(Error::InvalidParameter {
            name: "concentration".into(),
            value: a.to_string(),
            reason: "expected finite numbers >= 0".into(),
        });
    }
    if center.len() <= 1 {
        return Ok(0.0);
    }
    if concentration.iter().all(|&a| a == 0.0) {
        return Ok(2.0);
    }
    // Candidates of concentration 0 are never drawn: their share of each draw is 0.
    let gammas: Vec<Option<Gamma<f64>>> = concentration
        .iter()
        .map(|&a| {
            if a == 0.0 {
                return Ok(None);
            }
            Gamma::new(a, 1.0)
                .map(Some)
                .map_err(|e| Error::InvalidParameter {
                    name: "concentration".into(),
                    value: a.to_string(),
                    reason: format!("expected a positive finite Dirichlet parameter ({e})"),
                })
        })
        .collect::<Result<_>>()?;
    let mut draw = vec![0.0; center.len()];
    let mut distances = Vec::with_capacity(samples);
    let mut failed = 0usize;
    while distances.len() < samples {
        let mut total = 0.0;
        for (d, g) in draw.iter_mut().zip(&gammas) {
            *d = g.as_ref().map_or(0.0, |g| g.sample(rng));
            total += *d;
        }
        // All gammas underflow only for concentrations far below 1: draw again, and give up
        // (rather than loop) when that is most draws.
        if !(total > 0.0 && total.is_finite()) {
            failed += 1;
            if failed > samples {
                return Err(Error::InvalidParameter {
                    name: "concentration".into(),
                    value: format!("{concentration:?}"),
                    reason: "too small to draw from: most Dirichlet draws underflow to 0".into(),
                });
            }
            continue;
        }
        distances.push(
            draw.iter()
                .zip(center)
                .map(|(&d, &p)| (d / total - p).abs())
                .sum::<f64>(),
        );
    }
    let k = (((1.0 - alpha) * samples as f64).ceil() as usize).clamp(1, samples);
    let (_, kth, _) = distances.select_nth_unstable_by(k - 1, f64::total_cmp);
    Ok(kth.min(2.0))
}

/// The least expectation `sum_j q_j value(j)` over the rows `q` with support in
/// `candidates`, summing to one, and within L1 distance `radius` of `row` (whose successors
/// must be among the candidates). The minimizer puts `min(radius / 2, 1 - p_min)` more mass
/// on the candidate of least value and takes the same mass from the successors of highest
/// value first. At `radius = 0` it is `sum_j p_j value(j)` summed in the row's order.
///
/// `scratch` is reused between calls to avoid allocation.
pub fn worst_expectation(
    row: &[(usize, f64)],
    candidates: &[usize],
    radius: f64,
    value: impl Fn(usize) -> f64,
    scratch: &mut Vec<(f64, f64, u32)>,
) -> f64 {
    if radius <= 0.0 || candidates.is_empty() {
        return row.iter().map(|&(j, p)| p * value(j)).sum();
    }
    // Each candidate's value once (an interpolation each), with its nominal mass.
    scratch.clear();
    scratch.extend(candidates.iter().enumerate().map(|(c, &j)| {
        let p: f64 = row.iter().filter(|e| e.0 == j).map(|e| e.1).sum();
        (value(j), p, c as u32)
    }));
    worst_of(scratch, radius, u32::MAX).0
}

/// The greedy minimization of [`worst_expectation`] over `items`, each `(value, nominal
/// mass, tag)`: `min(radius / 2, 1 - p_low)` more mass on the first item of least value,
/// taken from the items of highest value first. Returns the least expectation and the mass
/// the minimizer puts on the item tagged `own` (0 if no item carries that tag). Reorders
/// `items`.
pub(crate) fn worst_of(items: &mut [(f64, f64, u32)], radius: f64, own: u32) -> (f64, f64) {
    if items.is_empty() {
        return (0.0, 0.0);
    }
    if radius <= 0.0 {
        let mut q_own = 0.0;
        let mut sum = 0.0;
        for &(v, p, t) in items.iter() {
            sum += p * v;
            if t == own {
                q_own = p;
            }
        }
        return (sum, q_own);
    }
    let lowest = (0..items.len()).fold(0, |b, c| if items[c].0 < items[b].0 { c } else { b });
    items.swap(0, lowest);
    let (low_v, p_low, low_t) = items[0];
    let mut shift = (0.5 * radius).min(1.0 - p_low).max(0.0);
    let rest = &mut items[1..];
    rest.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
    let mut sum = (p_low + shift) * low_v;
    let mut q_own = if low_t == own { p_low + shift } else { 0.0 };
    for &(v, p, t) in rest.iter() {
        let take = p.min(shift);
        shift -= take;
        sum += (p - take) * v;
        if t == own {
            q_own = p - take;
        }
    }
    (sum, q_own)
}

/// The greedy minimization over the box `bounds` (per item's tag: `(lo, hi)`) intersected
/// with the simplex: every item at its lower bound, and the rest of the mass, `1 - sum lo`,
/// given to the items of least value first, each up to its upper bound (the interval model of
/// Nilim and El Ghaoui 2005; Givan, Leach and Dean 2000). Returns the least expectation and
/// the mass on the item tagged `own` (0 if no item carries that tag). `items` must hold every
/// tag of the box. Reorders `items`.
pub(crate) fn worst_in_box(
    items: &mut [(f64, f64, u32)],
    bounds: &[(f64, f64)],
    own: u32,
) -> (f64, f64) {
    items.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    let mut rest = 1.0 - items.iter().map(|e| bounds[e.2 as usize].0).sum::<f64>();
    let mut sum = 0.0;
    let mut q_own = 0.0;
    for &(v, _, t) in items.iter() {
        let (lo, hi) = bounds[t as usize];
        let add = (hi - lo).min(rest).max(0.0);
        rest -= add;
        let q = lo + add;
        sum += q * v;
        if t == own {
            q_own = q;
        }
    }
    (sum, q_own)
}

/// One row's worst case: over the box `bounds` (indexed by the items' tags) where it is not
/// empty ([`worst_in_box`]), else over the L1 ball of `radius` ([`worst_of`]).
#[inline]
pub(crate) fn worst_in(
    items: &mut [(f64, f64, u32)],
    radius: f64,
    bounds: &[(f64, f64)],
    own: u32,
) -> (f64, f64) {
    if bounds.is_empty() {
        worst_of(items, radius, own)
    } else {
        worst_in_box(items, bounds, own)
    }
}

/// The binomial Chernoff (Kullback-Leibler) interval of a probability estimated as `p_hat`
/// from `n` draws: `{q : n kl(p_hat, q) <= t}`, `kl` the Bernoulli relative entropy
/// (Chernoff 1952; the KL-UCB bound of Garivier and Cappe 2011). Each side holds the true
/// probability with probability at least `1 - exp(-t)` (`P(p_hat <= x) <= exp(-n kl(x, q))`
/// for `x <= q`, and symmetrically). `n = 0` gives `[0, 1]`. Bisection to 1e-12.
pub fn kl_interval(p_hat: f64, n: u64, t: f64) -> (f64, f64) {
    let p = p_hat.clamp(0.0, 1.0);
    if n == 0 {
        return (0.0, 1.0);
    }
    if t.is_nan() || t <= 0.0 {
        return (p, p);
    }
    let level = t / n as f64;
    let kl = |q: f64| {
        let a = if p > 0.0 { p * (p / q).ln() } else { 0.0 };
        let b = if p < 1.0 {
            (1.0 - p) * ((1.0 - p) / (1.0 - q)).ln()
        } else {
            0.0
        };
        a + b
    };
    // kl(p, .) rises away from p on both sides: bisect where it crosses `level`.
    let solve = |mut inside: f64, mut outside: f64| {
        for _ in 0..200 {
            let mid = 0.5 * (inside + outside);
            if kl(mid) <= level {
                inside = mid;
            } else {
                outside = mid;
            }
            if (outside - inside).abs() <= 1e-12 {
                break;
            }
        }
        inside
    };
    let lo = if p <= 0.0 || kl(0.0) <= level {
        0.0
    } else {
        solve(p, 0.0)
    };
    let hi = if p >= 1.0 || kl(1.0) <= level {
        1.0
    } else {
        solve(p, 1.0)
    };
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The least expectation over the box by brute force: every row on a grid of the simplex
    /// with step `1 / m`, kept if each entry lies in its interval.
    fn box_minimum_by_enumeration(b: &[(f64, f64)], v: &[f64], m: usize) -> f64 {
        simplex_minimum(v, m, |q| {
            q.iter().zip(b).all(|(&k, &(lo, hi))| {
                let x = k as f64 / m as f64;
                x >= lo - 1e-12 && x <= hi + 1e-12
            })
        })
    }

    /// The least `sum_j q_j v_j` over the rows `q` of the simplex grid with step `1 / m`
    /// (`q_j = k_j / m`) for which `inside(k)` holds; `+inf` if none does.
    fn simplex_minimum(v: &[f64], m: usize, inside: impl Fn(&[usize]) -> bool) -> f64 {
        fn go(
            v: &[f64],
            m: usize,
            inside: &dyn Fn(&[usize]) -> bool,
            q: &mut Vec<usize>,
            best: &mut f64,
        ) {
            let used: usize = q.iter().sum();
            if q.len() + 1 == v.len() {
                q.push(m - used);
                if inside(q) {
                    let e: f64 = q
                        .iter()
                        .zip(v)
                        .map(|(&k, &x)| k as f64 / m as f64 * x)
                        .sum();
                    *best = best.min(e);
                }
                q.pop();
                return;
            }
            for k in 0..=(m - used) {
                q.push(k);
                go(v, m, inside, q, best);
                q.pop();
            }
        }
        let mut best = f64::INFINITY;
        go(v, m, &inside, &mut Vec::new(), &mut best);
        best
    }

    /// Uniform numbers in (0, 1) from a xorshift stream seeded with `state` (the row cases of
    /// the brute-force tests below).
    fn uniform_stream(mut state: u64) -> impl FnMut() -> f64 {
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
    }

    #[test]
    fn greedy_box_is_the_minimum_over_the_box() {
        let mut rng = uniform_stream(0x9E3779B97F4A7C15);
        for case in 0..30 {
            let s = 2 + case % 3;
            let m = [2000, 300, 60][s - 2];
            let mut k: Vec<usize> = (0..s)
                .map(|_| (rng() * m as f64 / s as f64) as usize)
                .collect();
            let rest = m - k[..s - 1].iter().sum::<usize>();
            k[s - 1] = rest;
            // Bounds on the enumeration grid around the row (which lies in the box).
            let b: Vec<(f64, f64)> = k
                .iter()
                .map(|&x| {
                    let lo = x.saturating_sub((rng() * 0.4 * m as f64) as usize);
                    let hi = (x + (rng() * 0.4 * m as f64) as usize).min(m);
                    (lo as f64 / m as f64, hi as f64 / m as f64)
                })
                .collect();
            let v: Vec<f64> = (0..s).map(|_| 100.0 * rng()).collect();
            let mut items: Vec<(f64, f64, u32)> = (0..s)
                .map(|c| (v[c], k[c] as f64 / m as f64, c as u32))
                .collect();
            let (greedy, q0) = worst_in_box(&mut items, &b, 0);
            let brute = box_minimum_by_enumeration(&b, &v, m);
            // Bounds on the grid: the grid holds the exact minimizer.
            assert!(
                (greedy - brute).abs() <= 1e-9 * brute.abs().max(1.0),
                "case {case}: greedy {greedy} vs brute {brute}"
            );
            assert!(q0 >= b[0].0 - 1e-12 && q0 <= b[0].1 + 1e-12);
        }
    }

    #[test]
    fn kl_intervals_hold_the_estimate_and_shrink_with_the_count() {
        let t = (2.0f64 / 0.01).ln();
        for &p in &[0.0, 0.05, 0.3, 0.5, 0.9, 1.0] {
            let (lo, hi) = kl_interval(p, 100, t);
            assert!(
                0.0 <= lo && lo <= p && p <= hi && hi <= 1.0,
                "{p}: [{lo}, {hi}]"
            );
            let (lo2, hi2) = kl_interval(p, 10_000, t);
            assert!(lo2 >= lo && hi2 <= hi && hi2 - lo2 < hi - lo + 1e-15);
            // Each end lies where n kl(p, q) = t (or at 0 / 1).
            let kl = |q: f64| {
                let a = if p > 0.0 { p * (p / q).ln() } else { 0.0 };
                let b = if p < 1.0 {
                    (1.0 - p) * ((1.0 - p) / (1.0 - q)).ln()
                } else {
                    0.0
                };
                a + b
            };
            for q in [lo, hi] {
                if q > 0.0 && q < 1.0 && q != p {
                    assert!((100.0 * kl(q) - t).abs() < 1e-6, "{p}: kl at {q}");
                }
            }
        }
        // An unseen successor: q = 1 - exp(-t / n).
        let (lo, hi) = kl_interval(0.0, 200, t);
        assert_eq!(lo, 0.0);
        assert!((hi - (1.0 - (-t / 200.0f64).exp())).abs() < 1e-9);
        assert_eq!(kl_interval(0.4, 0, t), (0.0, 1.0));
    }

    /// The least expectation over the set by brute force: every row on a grid of the simplex
    /// with step `1 / m`, kept if it lies in the ball.
    fn minimum_by_enumeration(p: &[f64], r: f64, v: &[f64], m: usize) -> f64 {
        simplex_minimum(v, m, |q| {
            let dist: f64 = q
                .iter()
                .zip(p)
                .map(|(&k, &b)| (k as f64 / m as f64 - b).abs())
                .sum();
            dist <= r
        })
    }

    #[test]
    fn greedy_is_the_minimum_over_the_ball() {
        let mut rng = uniform_stream(0x2545F4914F6CDD1D);
        for case in 0..24 {
            let s = 2 + case % 3;
            let m = [2000, 300, 60][s - 2];
            // Rows on the enumeration grid, so the grid holds the nominal row itself.
            let mut k: Vec<usize> = (0..s)
                .map(|_| 1 + (rng() * m as f64 / s as f64) as usize)
                .collect();
            let rest = m - k[..s - 1].iter().sum::<usize>();
            k[s - 1] = rest;
            let p: Vec<f64> = k.iter().map(|&x| x as f64 / m as f64).collect();
            let v: Vec<f64> = (0..s).map(|_| 100.0 * rng()).collect();
            let r = 2.0 * rng();
            let row: Vec<(usize, f64)> = p.iter().copied().enumerate().collect();
            let cands: Vec<usize> = (0..s).collect();
            let mut scratch = Vec::new();
            let greedy = worst_expectation(&row, &cands, r, |j| v[j], &mut scratch);
            let brute = minimum_by_enumeration(&p, r, &v, m);
            // The greedy minimum is exact; the grid's is within one grid step of mass (moved
            // over a value range of at most 100) above it.
            let slack = 2.0 * 100.0 / m as f64;
            assert!(
                greedy <= brute + 1e-9,
                "case {case}: greedy {greedy} above brute {brute}"
            );
            assert!(
                greedy >= brute - slack,
                "case {case}: greedy {greedy} below brute {brute}"
            );
        }
    }

    #[test]
    fn greedy_moves_half_the_radius_from_the_best_to_the_worst() {
        let row = [(0, 0.5), (1, 0.3), (2, 0.2)];
        let v = [10.0, 20.0, 30.0];
        let mut sc = Vec::new();
        // r = 0.2: 0.1 moves from successor 2 (value 30) to successor 0 (value 10).
        let got = worst_expectation(&row, &[0, 1, 2], 0.2, |j| v[j], &mut sc);
        assert!((got - (0.6 * 10.0 + 0.3 * 20.0 + 0.1 * 30.0)).abs() < 1e-12);
        // r = 1: 0.5 moves, all of 2's and 0.3 of 1's.
        let got = worst_expectation(&row, &[0, 1, 2], 1.0, |j| v[j], &mut sc);
        assert!((got - 10.0).abs() < 1e-12);
        // An unseen candidate of value 0 takes the mass.
        let v4 = [10.0, 20.0, 30.0, 0.0];
        let got = worst_expectation(&row, &[0, 1, 2, 3], 0.2, |j| v4[j], &mut sc);
        assert!((got - (0.5 * 10.0 + 0.3 * 20.0 + 0.1 * 30.0)).abs() < 1e-12);
        // Radius 0: the expectation.
        let got = worst_expectation(&row, &[0, 1, 2, 3], 0.0, |j| v4[j], &mut sc);
        assert_eq!(got, 0.5 * 10.0 + 0.3 * 20.0 + 0.2 * 30.0);
    }

    fn chacha(stream: u64) -> ChaCha8Rng {
        use rand::SeedableRng;
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        rng.set_stream(stream);
        rng
    }

    /// The `1 - alpha` quantile of `2 |x - p|` for `x ~ Beta(a, b)`, by integrating the
    /// density on a fine grid (the two-candidate case of the credible radius in closed form).
    fn beta_radius(a: f64, b: f64, p: f64, alpha: f64) -> f64 {
        let n = 200_000;
        let h = 1.0 / n as f64;
        let dens: Vec<f64> = (0..n)
            .map(|k| {
                let x = (k as f64 + 0.5) * h;
                ((a - 1.0) * x.ln() + (b - 1.0) * (1.0 - x).ln()).exp()
            })
            .collect();
        let total: f64 = dens.iter().sum();
        // P(|x - p| <= t), increasing in t: bisect for 1 - alpha.
        let mass = |t: f64| -> f64 {
            dens.iter()
                .enumerate()
                .filter(|(k, _)| ((*k as f64 + 0.5) * h - p).abs() <= t)
                .map(|(_, d)| d)
                .sum::<f64>()
                / total
        };
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if mass(mid) < 1.0 - alpha {
                lo = mid
            } else {
                hi = mid
            }
        }
        2.0 * 0.5 * (lo + hi)
    }

    #[test]
    fn dirichlet_radius_of_two_candidates_is_the_beta_quantile() {
        for (a, b, p, alpha) in [
            (50.5, 50.5, 0.5, 0.05),
            (8.5, 2.5, 0.75, 0.1),
            (300.5, 20.5, 0.9375, 0.01),
        ] {
            let want = beta_radius(a, b, p, alpha);
            let got = dirichlet_l1_radius(&[p, 1.0 - p], &[a, b], alpha, 200_000, &mut chacha(1))
                .unwrap();
            assert!(
                (got - want).abs() <= 0.03 * want,
                "Beta({a}, {b}) at {alpha}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn dirichlet_radius_shrinks_like_one_over_root_n_and_is_below_weissman() {
        let p = [0.4, 0.3, 0.2, 0.1, 0.0];
        let radius = |n: f64| {
            let conc: Vec<f64> = p
                .iter()
                .map(|&q| n * q + DIRICHLET_PRIOR_MASS / 5.0)
                .collect();
            dirichlet_l1_radius(&p, &conc, 0.01, 20_000, &mut chacha(2)).unwrap()
        };
        let (r100, r10k) = (radius(100.0), radius(10_000.0));
        let ratio = r100 / r10k;
        assert!((8.0..12.5).contains(&ratio), "{r100} / {r10k} = {ratio}");
        for n in [20u64, 100, 1000, 10_000] {
            let w = l1_radius(n, 5, 0.01).unwrap();
            let d = radius(n as f64);
            assert!(d < 0.75 * w, "n = {n}: Dirichlet {d}, Weissman {w}");
        }
    }

    /// Drawn with the counts of a true row, the estimate lies inside the credible ball about
    /// as often as the level says (a frequentist check of a Bayesian set: the uniform prior
    /// is weak, so with a few hundred counts the two agree to a few points).
    #[test]
    fn dirichlet_ball_covers_the_true_row_at_about_its_level() {
        use rand::RngExt;
        let truth = [0.5, 0.25, 0.15, 0.1];
        let (n, alpha, trials) = (400usize, 0.1, 400);
        let mut rng = chacha(3);
        let mut covered = 0;
        for t in 0..trials {
            let mut counts = [0.0f64; 4];
            for _ in 0..n {
                let u: f64 = rng.random();
                let mut acc = 0.0;
                let k = truth
                    .iter()
                    .position(|&q| {
                        acc += q;
                        u < acc
                    })
                    .unwrap_or(3);
                counts[k] += 1.0;
            }
            let p_hat: Vec<f64> = counts.iter().map(|c| c / n as f64).collect();
            let conc: Vec<f64> = counts
                .iter()
                .map(|c| c + DIRICHLET_PRIOR_MASS / 4.0)
                .collect();
            let r = dirichlet_l1_radius(&p_hat, &conc, alpha, 2_000, &mut chacha(100 + t)).unwrap();
            let d: f64 = p_hat.iter().zip(&truth).map(|(a, b)| (a - b).abs()).sum();
            covered += usize::from(d <= r);
        }
        let rate = covered as f64 / trials as f64;
        assert!(
            (0.84..=0.96).contains(&rate),
            "coverage {rate} at level 0.9"
        );
    }

    #[test]
    fn dirichlet_radius_edge_cases_and_refusals() {
        let mut rng = chacha(4);
        assert_eq!(
            dirichlet_l1_radius(&[1.0], &[5.0], 0.05, 100, &mut rng).unwrap(),
            0.0
        );
        assert_eq!(
            dirichlet_l1_radius(&[0.5, 0.5], &[0.0, 0.0], 0.05, 100, &mut rng).unwrap(),
            2.0
        );
        // A candidate of concentration 0 is never drawn: the row is certain.
        let r = dirichlet_l1_radius(&[1.0, 0.0], &[10.0, 0.0], 0.05, 100, &mut rng).unwrap();
        assert!(r.abs() < 1e-12, "{r}");
        for (c, k, a, s) in [
            (vec![0.5, 0.5], vec![1.0, 1.0], 0.0, 100),
            (vec![0.5, 0.5], vec![1.0, 1.0], 1.0, 100),
            (vec![0.5, 0.5], vec![1.0, 1.0], 0.05, 10),
            (vec![0.5, 0.5], vec![1.0], 0.05, 100),
            (vec![0.5, 0.5], vec![1.0, -1.0], 0.05, 100),
            (vec![0.5, 0.5], vec![1.0, f64::NAN], 0.05, 100),
        ] {
            assert!(
                dirichlet_l1_radius(&c, &k, a, s, &mut rng).is_err(),
                "{c:?} {k:?} {a} {s}"
            );
        }
        // Concentrations so small that every draw underflows are refused, not looped on.
        assert!(dirichlet_l1_radius(&[0.5, 0.5], &[1e-300, 1e-300], 0.05, 100, &mut rng).is_err());
        // The same stream gives the same radius.
        let a = dirichlet_l1_radius(&[0.6, 0.4], &[6.0, 4.0], 0.05, 1000, &mut chacha(5)).unwrap();
        let b = dirichlet_l1_radius(&[0.6, 0.4], &[6.0, 4.0], 0.05, 1000, &mut chacha(5)).unwrap();
        assert_eq!(a.to_bits(), b.to_bits());
    }

    #[test]
    fn radius_follows_the_concentration_bound() {
        // S = 2: (2^2 - 2) = 2 sets.
        let r = l1_radius(100, 2, 0.05).unwrap();
        assert!((r - (2.0 / 100.0 * (2.0f64 / 0.05).ln()).sqrt()).abs() < 1e-12);
        assert_eq!(l1_radius(0, 5, 0.05).unwrap(), 2.0);
        assert_eq!(l1_radius(10, 1, 0.05).unwrap(), 0.0);
        assert!(l1_radius(1_000_000, 5, 0.05).unwrap() < l1_radius(1000, 5, 0.05).unwrap());
        assert!(l1_radius(10, 500, 0.05).unwrap() == 2.0);
        assert!(l1_radius(10, 5, 0.0).is_err() && l1_radius(10, 5, 1.0).is_err());
        assert!(l1_radius(10, 5, f64::NAN).is_err());
    }

    proptest! {
        /// The worst case is monotone in the radius and never above the nominal expectation.
        #[test]
        fn worst_case_is_monotone_in_the_radius(
            p in proptest::collection::vec(0.01f64..1.0, 2..6),
            v in proptest::collection::vec(0.0f64..1000.0, 6),
            r1 in 0.0f64..2.0,
            r2 in 0.0f64..2.0,
        ) {
            let t: f64 = p.iter().sum();
            let row: Vec<(usize, f64)> = p.iter().map(|x| x / t).enumerate().collect();
            let cands: Vec<usize> = (0..6).collect();
            let mut sc = Vec::new();
            let (lo, hi) = (r1.min(r2), r1.max(r2));
            let a = worst_expectation(&row, &cands, lo, |j| v[j], &mut sc);
            let b = worst_expectation(&row, &cands, hi, |j| v[j], &mut sc);
            let nominal = worst_expectation(&row, &cands, 0.0, |j| v[j], &mut sc);
            prop_assert!(b <= a + 1e-9);
            prop_assert!(a <= nominal + 1e-9);
        }
    }
}
