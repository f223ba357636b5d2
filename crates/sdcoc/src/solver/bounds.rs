//! Certified lower and upper bounds on the value of the grid problem, and the check for
//! states with infinite value at `delta = 1`.
//!
//! The grid problem is the Markov decision process that value iteration solves: from
//! `(x_k, w_i)` under `u`, the stencil nodes of the successor `x'` (paired with each
//! `w_j`, `p_ij > 0`, for which `(x', w_j)` is admissible) are reached with probability
//! `p_ij * weight`; everything else exits. With linear interpolation the weights are
//! probabilities, so the Bellman operator `T` is monotone, and for rewards `r >= 0` its
//! value `V*` is the limit of `T^n 0` (positive dynamic programming). Then:
//!
//! - **lower bound**: any bounded sub-solution `L <= T L` is `<= V*` when `V*` is finite and
//!   rewards are `>= r_min > 0` (`T^n L <= V* + max L * P(tau > n)` and
//!   `P(tau > n) <= V* / (r_min n)` for every policy), and always for `delta < 1`. Iterates of
//!   value iteration from `0` are sub-solutions; an extrapolated iterate `L` need not be: with
//!   `viol = max (L - T L)`, `(1 - s) L` is one as soon as `s / (1 - s) >= viol / r_min`
//!   (and `L - viol / (1 - delta)` for `delta < 1`); the larger is used and checked by one
//!   more sweep. At `delta = 1`, finiteness of `V*` is what
//!   [`super::find_infinite_value`] establishes (done before every Gauss-Seidel solve).
//! - **upper bound**: any `U >= 0` with `T U <= U` satisfies `V* = lim T^n 0 <= lim T^n U <= U`.
//!   The candidate is `U = (1 + t) L`: if every reward is `>= r_min > 0` and
//!   `rho = max (T L - L)`, then `T((1+t) L) <= (1+t) T L - t r_min <= (1+t) L` as soon as
//!   `t / (1 + t) >= rho / r_min`. For `delta < 1` also `U = L + rho / (1 - delta)` works,
//!   and the smaller of the two is used. The candidate is then **checked** by applying `T`
//!   to it (one more sweep); if the check fails by more than rounding, `t` is enlarged.
//!
//! So `L <= V* <= U` at every grid point, certified up to the floating-point rounding of the
//! two sweeps (relative `~1e-13`), under: linear interpolation, rewards `>= 0` (`r_min > 0`
//! for the scaled bound at `delta = 1`). It bounds the value of the grid problem, not the
//! discretization error with respect to the continuous state.

use crate::Result;
use serde::{Deserialize, Serialize};

/// Certified bounds `lower <= V* <= upper` around a computed value `L` (see the module
/// documentation): `lower = max((1 - lower_scale) L, L - lower_shift)` (both 0 when `L` is
/// a sub-solution, e.g. an iterate from `V_0 = 0`), `upper = min((1 + upper_scale_minus_one)
/// L, L + upper_shift)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// `max (T L - L)` (Jacobi residual of the returned value; `>= 0`).
    pub jacobi_residual: f64,
    /// `max (L - T L)`, clamped at 0: how far `L` is from being a sub-solution (0 up to
    /// rounding for iterates from `V_0 = 0`).
    pub lower_violation: f64,
    /// `t` of `U = (1 + t) L` (infinite if unavailable).
    pub upper_scale_minus_one: f64,
    /// `c` of `U = L + c` (infinite if unavailable, e.g. at `delta = 1`).
    pub upper_shift: f64,
    /// `max (U - L)` over grid points.
    pub abs_gap: f64,
    /// `max (U - L) / U` over grid points with `U > 0`.
    pub rel_gap: f64,
    /// Whether `T U <= U` and `T lower >= lower` were verified (if not, the bounds are not
    /// certified).
    pub verified: bool,
    /// `s` of `lower = (1 - s) L`.
    pub lower_scale: f64,
    /// `c` of `lower = L - c`.
    pub lower_shift: f64,
    /// Smallest reward over admissible state-control pairs.
    pub r_min: f64,
}

impl Bounds {
    /// The lower bound at a point with computed value `l`.
    pub fn lower(&self, l: f64) -> f64 {
        ((1.0 - self.lower_scale) * l)
            .max(l - self.lower_shift)
            .max(0.0)
    }

    /// The upper bound at a point with computed value `l`.
    pub fn upper(&self, l: f64) -> f64 {
        ((1.0 + self.upper_scale_minus_one) * l).min(l + self.upper_shift)
    }
}

/// A monotone Bellman operator `T` that the bounds are checked with (any layout of the values,
/// the same for `v` and `T v`).
pub(crate) trait Operator {
    /// The discount factor.
    fn delta(&self) -> f64;
    /// `out = T v`; returns `max |out - v|`.
    fn apply(&self, v: &[f64], out: &mut [f64]) -> Result<f64>;
}

/// Computes and verifies the bounds around `v` given `tv = T v` (both in the layout of `op`).
pub(crate) fn certify<O: Operator>(op: &O, v: &[f64], tv: &[f64], r_min: f64) -> Result<Bounds> {
    let delta = op.delta();
    let mut rho: f64 = 0.0;
    let mut viol: f64 = 0.0;
    for (&a, &b) in v.iter().zip(tv) {
        rho = rho.max(b - a);
        viol = viol.max(a - b);
    }
    let mut slack = 2.0;
    let mut upper = vec![0.0; v.len()];
    let mut tu = vec![0.0; v.len()];
    for _ in 0..8 {
        let r = slack * rho + 1e-300;
        let t = if r_min > 0.0 && r < r_min {
            r / (r_min - r)
        } else {
            f64::INFINITY
        };
        let c = if delta < 1.0 {
            r / (1.0 - delta)
        } else {
            f64::INFINITY
        };
        if !t.is_finite() && !c.is_finite() {
            break;
        }
        let b = Bounds {
            jacobi_residual: rho,
            lower_violation: viol,
            upper_scale_minus_one: t,
            upper_shift: c,
            abs_gap: 0.0,
            rel_gap: 0.0,
            verified: false,
            lower_scale: 0.0,
            lower_shift: 0.0,
            r_min,
        };
        for (u, &l) in upper.iter_mut().zip(v) {
            *u = if l == 0.0 { 0.0 } else { b.upper(l) };
        }
        op.apply(&upper, &mut tu)?;
        let (ls, lc) = lower_factors(viol, slack, r_min, delta);
        let b = Bounds {
            lower_scale: ls,
            lower_shift: lc,
            ..b
        };
        // Rounding of one sweep: relative ~ a few ulps of the values involved.
        let ok = upper
            .iter()
            .zip(&tu)
            .all(|(&u, &w)| w <= u + 1e-13 * u.abs());
        // The lower bound: L itself if it is a sub-solution, else scaled down, checked.
        let lower_ok = if viol == 0.0 {
            true
        } else {
            for (lo, &l) in upper.iter_mut().zip(v) {
                *lo = b.lower(l);
            }
            op.apply(&upper, &mut tu)?;
            let ok = upper
                .iter()
                .zip(&tu)
                .all(|(&lo, &w)| w >= lo - 1e-13 * lo.abs());
            for (u, &l) in upper.iter_mut().zip(v) {
                *u = if l == 0.0 { 0.0 } else { b.upper(l) };
            }
            ok
        };
        if ok && lower_ok {
            let mut abs_gap: f64 = 0.0;
            let mut rel_gap: f64 = 0.0;
            for (&u, &l) in upper.iter().zip(v) {
                let lo = b.lower(l);
                abs_gap = abs_gap.max(u - lo);
                if u > 0.0 {
                    rel_gap = rel_gap.max((u - lo) / u);
                }
            }
            return Ok(Bounds {
                abs_gap,
                rel_gap,
                verified: true,
                ..b
            });
        }
        slack *= 10.0;
    }
    Ok(Bounds {
        jacobi_residual: rho,
        lower_violation: viol,
        upper_scale_minus_one: f64::INFINITY,
        upper_shift: f64::INFINITY,
        abs_gap: f64::INFINITY,
        rel_gap: f64::INFINITY,
        verified: false,
        lower_scale: 1.0,
        lower_shift: f64::INFINITY,
        r_min,
    })
}

/// `(s, c)` of the lower bound `max((1 - s) L, L - c)` for a sub-solution violation `viol`:
/// `T((1-s) L) >= (1-s) T L + s r_min >= (1-s) L` when `s / (1 - s) >= viol / r_min`;
/// `T(L - c) >= T L - delta c >= L - c` when `c >= viol / (1 - delta)`.
fn lower_factors(viol: f64, slack: f64, r_min: f64, delta: f64) -> (f64, f64) {
    if viol == 0.0 {
        return (0.0, 0.0);
    }
    let r = slack * viol;
    let s = if r_min > 0.0 { r / (r_min + r) } else { 1.0 };
    let c = if delta < 1.0 {
        r / (1.0 - delta)
    } else {
        f64::INFINITY
    };
    (s, c)
}
