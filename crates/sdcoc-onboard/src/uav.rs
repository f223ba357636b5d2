//! The fuel-cell / battery sUAV's one-step model (the paper's Section 3: eqs. 20, 22, 23, 25,
//! 28, 32 and the admissible set 33) as a [`OneStep`], for the lookahead export of that
//! application. It is the `suav` crate's `HybridModel::step` with everything that depends on
//! the disturbance state alone (the climb angle's resistance factor, `P_FC,max(gamma)`, its
//! ramp step) computed off-line and stored per state, so there is no transcendental function
//! onboard; the remaining arithmetic is the same `f64` operations in the same order, which the
//! `suav` crate's tests check bit for bit on random states. Another application implements
//! [`OneStep`] for its own model.

use crate::OneStep;

/// The sUAV's constants (see the fields) and its per-disturbance-state tables.
#[derive(Debug, Clone, Copy)]
pub struct HybridUav<'a> {
    /// Battery cells in series `n_B`.
    pub n_b: f64,
    /// Cell open-circuit voltage at `SOC = 0` \[V\] (eq. 21).
    pub ocv_min_v: f64,
    /// Cell open-circuit voltage at `SOC = 1` \[V\].
    pub ocv_max_v: f64,
    /// Cell internal resistance \[Ohm\].
    pub r_b_ohm: f64,
    /// Maximum discharge current \[A\].
    pub i_b_max_a: f64,
    /// Capacity \[C\] (eq. 28).
    pub capacity_c: f64,
    /// Fuel cells `n_FC`.
    pub n_fc: f64,
    /// `n_FC (U_OC - kappa)` \[V\] (eq. 19).
    pub b_fc_v: f64,
    /// Bias power `P_0` \[W\].
    pub p0_w: f64,
    /// Hydrogen molar mass \[g/mol\] (eq. 32).
    pub m_h_g_per_mol: f64,
    /// `n_e F` \[C/mol\].
    pub ne_f: f64,
    /// Time step \[s\].
    pub dt_s: f64,
    /// `SOC_min`, `SOC_max`.
    pub soc_bounds: [f64; 2],
    /// `M_FR,min`, `M_FR,max` \[g\].
    pub fuel_bounds_g: [f64; 2],
    /// The motor power `P_M` of each disturbance state \[W\].
    pub p_m_w: &'a [f64],
    /// The fuel cell resistance `R'_FC(gamma)` of each disturbance state \[Ohm\] (eq. 18).
    pub r_fc_ohm: &'a [f64],
    /// `P_FC,max(gamma)` of each disturbance state \[W\] (eq. 26).
    pub fc_max_w: &'a [f64],
    /// The ramp step `Delta P_FC(gamma)` of each disturbance state \[W\] (eq. 25).
    pub fc_step_w: &'a [f64],
}

/// The value `u` of the control indices `0, 1, 2`.
pub const CONTROL_VALUE: [i8; 3] = [-1, 0, 1];

impl HybridUav<'_> {
    /// The stack current at load `load_w` in state `w` (eq. 20), `None` for a load the stack
    /// cannot carry.
    fn stack_current(&self, load_w: f64, w: usize) -> Option<f64> {
        if !load_w.is_finite() || load_w < 0.0 {
            return None;
        }
        let (n, b) = (self.n_fc, self.b_fc_v);
        let r = *self.r_fc_ohm.get(w)?;
        let mut disc = b * b - 4.0 * n * r * (load_w + self.p0_w);
        if disc < 0.0 && disc > -1e-12 * b * b {
            disc = 0.0;
        }
        if disc < 0.0 {
            return None;
        }
        Some(2.0 * (load_w + self.p0_w) / (b + libm::sqrt(disc)))
    }

    /// The battery current at `soc` for the power `p_w` (eq. 23), `None` for a demand the
    /// battery cannot meet.
    fn battery_current(&self, soc: f64, p_w: f64) -> Option<f64> {
        if !p_w.is_finite() || !soc.is_finite() {
            return None;
        }
        let u = soc * (self.ocv_max_v - self.ocv_min_v) + self.ocv_min_v;
        let r = self.r_b_ohm;
        let disc = u * u - 4.0 * r * p_w / self.n_b;
        if disc < 0.0 {
            return None;
        }
        let i = 2.0 * (p_w / self.n_b) / (u + libm::sqrt(disc));
        if i > self.i_b_max_a {
            return None;
        }
        Some(i)
    }
}

impl OneStep for HybridUav<'_> {
    fn dim(&self) -> usize {
        3
    }

    fn n_controls(&self) -> usize {
        CONTROL_VALUE.len()
    }

    fn n_w(&self) -> usize {
        self.p_m_w.len()
    }

    fn step(&self, x: &[f64], u: usize, w: usize, next: &mut [f64]) -> bool {
        let (Some(&uv), Some(&p_m), Some(&step)) = (
            CONTROL_VALUE.get(u),
            self.p_m_w.get(w),
            self.fc_step_w.get(w),
        ) else {
            return false;
        };
        if x.len() < 3 || next.len() < 3 {
            return false;
        }
        let Some(stack) = self.stack_current(x[2], w) else {
            return false;
        };
        let Some(i_b) = self.battery_current(x[0], p_m - x[2]) else {
            return false;
        };
        next[0] = x[0] + (-i_b / self.capacity_c) * self.dt_s;
        next[1] = x[1] + (-self.n_fc * stack * self.m_h_g_per_mol / self.ne_f) * self.dt_s;
        next[2] = x[2] + f64::from(uv) * step;
        true
    }

    fn admissible(&self, x: &[f64], w: usize) -> bool {
        let Some(&fc_max) = self.fc_max_w.get(w) else {
            return false;
        };
        if x.len() < 3 || !x.iter().take(3).all(|v| v.is_finite()) {
            return false;
        }
        let [s_lo, s_hi] = self.soc_bounds;
        let [m_lo, m_hi] = self.fuel_bounds_g;
        s_lo <= x[0]
            && x[0] <= s_hi
            && m_lo <= x[1]
            && x[1] <= m_hi
            && 0.0 <= x[2]
            && x[2] <= fc_max
    }

    /// A measurement equal to the `f32` rounding of a bound of `G` (SOC, hydrogen, `P_FC`
    /// with `P_FC,max(gamma_w)`) is that bound; any other is widened exactly.
    fn widen(&self, k: usize, v: f32, w: usize) -> f64 {
        let [lo, hi] = match k {
            0 => self.soc_bounds,
            1 => self.fuel_bounds_g,
            2 => [0.0, self.fc_max_w.get(w).copied().unwrap_or(f64::NAN)],
            _ => return f64::from(v),
        };
        if v == lo as f32 {
            lo
        } else if v == hi as f32 {
            hi
        } else {
            f64::from(v)
        }
    }
}
