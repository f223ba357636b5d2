//! A clairvoyant upper bound on the exit time of one realized disturbance sequence.
//!
//! Given the whole sequence `w_0, w_1, ...` in advance, no control sequence, causal or not,
//! keeps the sUAV of [`crate::hybrid`] in `G` (eq. 33) longer than [`ClairvoyantBound`]
//! says. The bound is computed from a *relaxation* of the model whose feasibility can be
//! decided exactly, so it is sound on the continuous model, not only on a grid.
//!
//! # Why not a dynamic programme on the solver's grid
//! A backward recursion over time on the `(SOC, M_FR, P_FC)` grid with linear interpolation
//! is an estimate, not a bound: interpolation between grid values understates the value near
//! `SOC_min` (the grid value of scenario II+ is 468 s where the closed loop flies about
//! 2200 s; `docs/compare.md`). Making it sound by rounding each successor to an optimistic
//! grid node fails in the other direction: one 1 s step moves SOC and `M_FR` by under 1% of a
//! grid cell, so the rounded state never moves and the "bound" is the whole horizon. The
//! relaxation below needs no state grid.
//!
//! # The relaxation
//! Write `P_k` for the fuel cell load at step `k`, `f_k(P) = -dm/dt(I_FC(P, gamma_k)) Delta t`
//! for the hydrogen that step burns (eqs. 20, 32; convex and increasing in `P`), and
//! `E(SOC) = n_B C_B integral_{SOC_min}^{SOC} U_B,OC(s) ds` for the battery's open-circuit
//! energy above `SOC_min` (eq. 21). One Euler step of eq. (28) with pack power `P_B` lowers
//! `E` by `P_B Delta t + n_B I_B^2 Delta t (R_B,int - s Delta t / (2 C_B))`, where `s` is the
//! slope of `U_B,OC` in SOC; whenever `R_B,int >= s Delta t / (2 C_B)` (checked by
//! [`ClairvoyantBound::new`]; 0.012 against 6e-5 ohm with Table 3) the second term is a loss
//! `>= 0`, charging or discharging. A flight whose state `x_n` is admissible after `n` steps
//! therefore satisfies
//!
//! * fuel: `sum_{k<n} f_k(P_k) <= M_FR,0 - M_FR,min`;
//! * energy: `sum_{k<n} (P_M,k - P_k) Delta t <= E(SOC_0)` (since `E(SOC_n) >= 0`);
//! * loads: `0 <= P_k <= min(P_FC,max(gamma_k), P_FC,0 + sum_{j<k} 0.05 P_FC,max(gamma_j))`
//!   (eq. 33 at each step, and the rate limit of eq. 25 from the start).
//!
//! Dropped: `SOC <= SOC_max`, the battery's current and power limits, the rate limit after the
//! first ramp, and the discreteness of `u`; each only removes flights, so dropping them can only
//! raise the bound. The bound is the first `n` for which no loads satisfy the three
//! conditions. Infeasibility is certified by Lagrangian duality (weak duality needs no
//! convexity): for any `mu >= 0`, every feasible choice burns at least
//! `mu D_n - sum_{k<n} h_k(mu)` grams, where `D_n = sum_{k<n} P_M,k - E(SOC_0) / Delta t` and
//! `h_k(mu) = max_{0 <= P <= cap_k} (mu P - f_k(P))`, which has a closed form for the
//! quadratic stack model of eq. (19). If that exceeds the fuel for some `mu` of a fixed grid
//! of multipliers, step `n` cannot be reached. A coarser multiplier grid can only make the
//! bound later (looser), never unsound.
//!
//! Exit-time convention (that of [`sdcoc::montecarlo`]): a run with exit time `tau >= 1` was
//! admissible at `x_{tau-1}` after `tau - 1` steps, so `tau <= n` for the first unreachable
//! `n`.

use crate::components::battery;
use crate::hybrid::{HybridModel, Operating, State};
use crate::{Error, Result};

/// Number of Lagrange multipliers tried (plus `mu = 0`).
const N_MULTIPLIERS: usize = 512;

/// The fuel one step burns as a function of the load at one climb angle, in closed form.
///
/// Eq. (19)-(20): `I_FC(P) = (b - sqrt(b^2 - 4 n r (P + P_0))) / (2 n r)` with
/// `b = n (U_OC - kappa)`, and the step burns `f(P) = k I_FC(P)` grams with
/// `k = n M_h Delta t / (n_e F)` (eq. 32), so `f'(P) = k / sqrt(b^2 - 4 n r (P + P_0))`.
#[derive(Debug, Clone, Copy)]
struct FuelCurve {
    b: f64,
    four_nr: f64,
    p0: f64,
    k: f64,
    /// `P_FC,max(gamma)`.
    p_max: f64,
}

impl FuelCurve {
    fn new(model: &HybridModel, gamma_deg: f64) -> Self {
        let fc = &model.params.fuel_cell;
        let n = f64::from(fc.n_cells);
        let r = crate::components::fuel_cell::cell_resistance_ohm(fc, gamma_deg);
        let dt = model.params.limits.time_step_s;
        Self {
            b: n * (fc.u_oc_v - fc.kappa_aux_v),
            four_nr: 4.0 * n * r,
            p0: fc.bias_power_w,
            k: -crate::components::hydrogen::fuel_rate_gps(fc, 1.0) * dt,
            p_max: model.fc_max_w(gamma_deg),
        }
    }

    fn disc(&self, p: f64) -> f64 {
        (self.b * self.b - self.four_nr * (p + self.p0)).max(0.0)
    }

    /// Hydrogen burnt in one step at load `p` \[g\].
    fn fuel_g(&self, p: f64) -> f64 {
        // The stable form of eq. (20), as in `fuel_cell::stack_current_a`.
        let i = 2.0 * (p + self.p0) / (self.b + self.disc(p).sqrt());
        self.k * i
    }

    /// `h(mu) = max_{0 <= P <= cap} (mu P - f(P))`: the concave objective's stationary point
    /// `f'(P) = mu`, clipped to `[0, cap]`.
    fn conjugate(&self, mu: f64, cap: f64) -> f64 {
        let cap = cap.clamp(0.0, self.p_max);
        let p = if mu <= 0.0 {
            0.0
        } else {
            let s = self.k / mu; // sqrt(disc) at the stationary point
            ((self.b * self.b - s * s) / self.four_nr - self.p0).clamp(0.0, cap)
        };
        mu * p - self.fuel_g(p)
    }

    /// `f'(p)` \[g/W\].
    fn slope(&self, p: f64) -> f64 {
        self.k / self.disc(p).sqrt().max(1e-300)
    }
}

/// The clairvoyant exit-time bound for the disturbance states of a problem (see the module
/// documentation for the derivation).
#[derive(Debug, Clone)]
pub struct ClairvoyantBound {
    model: HybridModel,
    operating: Vec<Operating>,
    curves: Vec<FuelCurve>,
    /// Rate-limit step `0.05 P_FC,max(gamma)` of each disturbance state \[W\].
    steps_w: Vec<f64>,
    mu: Vec<f64>,
    /// `h_w(mu_j)` at the full cap `P_FC,max(gamma_w)`, `N_MULTIPLIERS + 1` per state.
    h_full: Vec<f64>,
}

impl ClairvoyantBound {
    /// Prepares the bound for disturbance states with operating variables `operating`.
    ///
    /// Fails if the battery's internal resistance is too small for the energy argument to
    /// hold (`R_B,int < s Delta t / (2 C_B)`), or if there are no states.
    pub fn new(model: &HybridModel, operating: &[Operating]) -> Result<Self> {
        let b = &model.params.battery;
        let dt = model.params.limits.time_step_s;
        let slope = b.ocv_max_v - b.ocv_min_v;
        let needed = slope * dt / (2.0 * b.capacity_c);
        if b.internal_resistance_ohm < needed {
            return Err(Error::InvalidParameter {
                name: "params.battery.internal_resistance_ohm".into(),
                value: b.internal_resistance_ohm.to_string(),
                expected: format!(
                    ">= {needed:e} ohm for the clairvoyant bound's energy argument \
                     (slope of U_B,OC times the time step over twice the capacity)"
                ),
            });
        }
        if operating.is_empty() {
            return Err(Error::InvalidParameter {
                name: "operating points".into(),
                value: "[]".into(),
                expected: "at least one disturbance state".into(),
            });
        }
        let curves: Vec<FuelCurve> = operating
            .iter()
            .map(|o| FuelCurve::new(model, o.gamma_deg))
            .collect();
        // Multipliers: 0 and a geometric grid from the smallest marginal fuel cost (no load,
        // level flight) to the cost at 99.9% of the largest P_FC,max.
        let lo = curves
            .iter()
            .map(|c| c.slope(0.0))
            .fold(f64::INFINITY, f64::min);
        let hi = curves
            .iter()
            .map(|c| c.slope(0.999 * c.p_max))
            .fold(0.0, f64::max)
            .max(lo * 1.0001);
        let mut mu = vec![0.0];
        let ratio = (hi / lo).powf(1.0 / (N_MULTIPLIERS - 1) as f64);
        mu.extend((0..N_MULTIPLIERS).map(|j| lo * ratio.powi(j as i32)));
        let h_full = curves
            .iter()
            .flat_map(|c| mu.iter().map(move |&m| c.conjugate(m, c.p_max)))
            .collect();
        Ok(Self {
            steps_w: operating
                .iter()
                .map(|o| model.fc_step_w(o.gamma_deg))
                .collect(),
            model: model.clone(),
            operating: operating.to_vec(),
            curves,
            mu,
            h_full,
        })
    }

    /// The largest exit time \[steps\] that any control sequence can reach from `x0` on
    /// `sequence` (disturbance state indices), counted as [`sdcoc::montecarlo`] counts: 0 if
    /// `(x0, w_0)` is not admissible, and at most `min(max_steps, sequence.len())` (where a
    /// run is censored).
    ///
    /// Fails on a disturbance index out of range.
    pub fn exit_bound_steps(
        &self,
        x0: &State,
        sequence: &[usize],
        max_steps: usize,
    ) -> Result<usize> {
        if let Some(&w) = sequence.iter().find(|&&w| w >= self.operating.len()) {
            return Err(Error::InvalidParameter {
                name: "disturbance sequence".into(),
                value: w.to_string(),
                expected: format!("indices below {}", self.operating.len()),
            });
        }
        let horizon = max_steps.min(sequence.len());
        let Some(&w0) = sequence.first() else {
            return Ok(0);
        };
        if self
            .model
            .check_admissible(x0, self.operating[w0].gamma_deg)
            .is_err()
        {
            return Ok(0);
        }
        let p = &self.model.params;
        let dt = p.limits.time_step_s;
        let e0_j = battery::energy_between_wh(&p.battery, p.limits.soc_min, x0.soc) * 3600.0;
        let fuel_g = x0.m_fr_g - p.limits.fuel_min_g;
        let m = self.mu.len();
        let mut h_sum = vec![0.0; m];
        let mut demand = -e0_j / dt; // D_n
        let mut cap_sum = 0.0;
        let mut ramp = x0.p_fc_w; // P_FC,0 + sum of the steps so far
        for (n, &w) in sequence.iter().enumerate().take(horizon) {
            // Add step k = n, then test whether state n + 1 can be reached.
            let curve = &self.curves[w];
            let cap = curve.p_max.min(ramp.max(0.0));
            if cap >= curve.p_max {
                let row = &self.h_full[w * m..(w + 1) * m];
                for (s, h) in h_sum.iter_mut().zip(row) {
                    *s += h;
                }
            } else {
                for (s, &mu) in h_sum.iter_mut().zip(&self.mu) {
                    *s += curve.conjugate(mu, cap);
                }
            }
            ramp += self.steps_w[w];
            cap_sum += cap;
            demand += self.operating[w].p_m_w;
            let reachable = demand <= cap_sum
                && self
                    .mu
                    .iter()
                    .zip(&h_sum)
                    .all(|(&mu, &h)| mu * demand - h <= fuel_g);
            if !reachable {
                return Ok(n + 1);
            }
        }
        Ok(horizon)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::SuavParams;
    use proptest::prelude::*;

    fn model() -> HybridModel {
        HybridModel::new(SuavParams::default()).unwrap()
    }

    #[test]
    fn fuel_curve_is_the_model_stack() {
        let m = model();
        for gamma in [-15.0, 0.0, 12.0, 19.0] {
            let c = FuelCurve::new(&m, gamma);
            for p in [0.0, 50.0, 200.0, 0.9 * c.p_max] {
                let i =
                    crate::components::fuel_cell::stack_current_a(&m.params.fuel_cell, p, gamma)
                        .unwrap();
                let want = -crate::components::hydrogen::fuel_rate_gps(&m.params.fuel_cell, i)
                    * m.params.limits.time_step_s;
                approx::assert_relative_eq!(c.fuel_g(p), want, max_relative = 1e-12);
                // The slope by central differences.
                let h = 1e-3;
                let fd = (c.fuel_g(p + h) - c.fuel_g(p - h)) / (2.0 * h);
                if p > 0.0 {
                    approx::assert_relative_eq!(c.slope(p), fd, max_relative = 1e-4);
                }
            }
        }
    }

    #[test]
    fn conjugate_is_the_maximum() {
        let c = FuelCurve::new(&model(), 5.0);
        for mu in [0.0, c.slope(10.0), c.slope(150.0), c.slope(500.0), 1.0] {
            for cap in [0.0, 80.0, 300.0, c.p_max] {
                let best = (0..=20_000)
                    .map(|i| cap * i as f64 / 20_000.0)
                    .map(|p| mu * p - c.fuel_g(p))
                    .fold(f64::NEG_INFINITY, f64::max);
                let h = c.conjugate(mu, cap);
                assert!(h >= best - 1e-12, "mu {mu} cap {cap}: {h} < {best}");
                assert!(h <= best + 1e-6, "mu {mu} cap {cap}: {h} > {best}");
            }
        }
    }

    proptest! {
        /// The battery energy argument: one step lowers E(SOC) by at least P_B Delta t.
        #[test]
        fn a_step_never_yields_more_than_its_energy(soc in 0.2f64..0.8, p_b in -400.0f64..900.0) {
            let m = model();
            let b = &m.params.battery;
            if let Ok(i) = battery::current_a(b, soc, p_b) {
                let dt = m.params.limits.time_step_s;
                let next = soc + battery::soc_rate_per_s(b, i) * dt;
                let drop_j = (battery::energy_between_wh(b, 0.2, soc)
                    - battery::energy_between_wh(b, 0.2, next)) * 3600.0;
                prop_assert!(drop_j >= p_b * dt - 1e-9 * (1.0 + p_b.abs()),
                    "drop {} J < P_B dt {} J", drop_j, p_b * dt);
            }
        }
    }

    #[test]
    fn bound_is_zero_outside_g_and_capped_by_the_horizon() {
        let m = model();
        let w = vec![Operating {
            p_m_w: 0.0,
            gamma_deg: 0.0,
        }];
        let b = ClairvoyantBound::new(&m, &w).unwrap();
        let out = State {
            soc: 0.1,
            m_fr_g: 6.0,
            p_fc_w: 0.0,
        };
        assert_eq!(b.exit_bound_steps(&out, &[0; 10], 10).unwrap(), 0);
        // No demand: with P_FC = 0 the stack's bias power still burns fuel, and the bound is
        // when the idle consumption empties the tank, or the horizon.
        let x = State {
            soc: 0.5,
            m_fr_g: 6.0,
            p_fc_w: 0.0,
        };
        assert_eq!(b.exit_bound_steps(&x, &[0; 50], 30).unwrap(), 30);
        assert!(b.exit_bound_steps(&x, &[0; 5], 30).unwrap() == 5);
        assert!(b.exit_bound_steps(&x, &[3], 30).is_err());
    }

    #[test]
    fn idle_stack_burns_fuel_and_more_resources_never_shorten_the_bound() {
        let m = model();
        let w = vec![
            Operating {
                p_m_w: 200.0,
                gamma_deg: 0.0,
            },
            Operating {
                p_m_w: 90.0,
                gamma_deg: 10.0,
            },
        ];
        let b = ClairvoyantBound::new(&m, &w).unwrap();
        let seq: Vec<usize> = (0..20_000).map(|t| usize::from(t % 700 < 300)).collect();
        // At M_FR,min even the idle stack (bias power P_0) burns below the bound in one step.
        let empty = State {
            soc: 0.8,
            m_fr_g: m.params.limits.fuel_min_g,
            p_fc_w: 0.0,
        };
        assert_eq!(b.exit_bound_steps(&empty, &seq, 20_000).unwrap(), 1);
        let mut last = 0;
        for (soc, fuel) in [(0.3, 3.0), (0.5, 3.0), (0.5, 5.0), (0.8, 6.0), (0.8, 9.0)] {
            let x = State {
                soc,
                m_fr_g: fuel,
                p_fc_w: 0.0,
            };
            let n = b.exit_bound_steps(&x, &seq, 20_000).unwrap();
            assert!(n >= last, "SOC {soc}, {fuel} g: {n} < {last}");
            last = n;
        }
        // Battery alone (SOC 0.8) at 200 W would last under 1200 s; the stack adds much more.
        assert!(last > 2000 && last < 20_000, "{last}");
    }
}
