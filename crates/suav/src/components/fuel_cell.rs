//! PEM fuel cell stack (paper Section 2.4, eqs. 10-20, and eq. 26 of Section 3.1).
//!
//! * Polarization (13): `U_FC = U_rev - U_act - U_ohm - U_conc` with `U_rev = Delta g_f /
//!   (n_e F)`, `U_act = c_0 (1 - exp(-i / c_1))` (14), `U_ohm = i R~_FC` (15),
//!   `U_conc = d_0 exp(d_1 i)` (16), `c_0 = -5.8e-4 T + 0.5736`, `c_1 = R T / (n_e F)`.
//!   **Reading chosen** (paper-notes): the paper prints `exp(-c_1 i)`, which makes the
//!   activation loss negligible and gives P_FC,max near 1700 W, contradicting its own 795 W;
//!   the exponent is read as `exp(-i / c_1)`, which reproduces the paper (linearized intercept
//!   U_OC near 0.85 V).
//! * Linearization (17): `U_FC = U_OC - R~_FC i` with `R~_FC = R_FC A_FC`.
//! * Orientation (18): `R~'_FC = R~_FC (1 + k_0 sin(k_1 |gamma|))`, gamma in degrees inside
//!   the sine (paper-notes), so the resistance is 2.368 times the level value at 20 degrees.
//! * Stack power and auxiliaries (10)-(12): `n_FC U_FC I_FC = P_FC,load + P_0 + n_FC kappa I_FC`.
//! * Stack current (20): the smaller root of (19),
//!   `n R' I^2 - n (U_OC - kappa) I + P_load + P_0 = 0`, `R' = R~' / A_FC`.
//! * Maximum load (26): the load at which the discriminant of (19) vanishes,
//!   `P_FC,max = n (U_OC - kappa)^2 / (4 R') - P_0`. The paper's 469.14 W (printed 496.14 W)
//!   and 335.71 W at 10 and 20 degrees are 795 W divided by the resistance factor; eq. (26)
//!   itself gives about 467 W and 333 W. This module implements eq. (26) (paper-notes).

use super::Limit;
use super::limit::finite;
use crate::params::FuelCell;
use serde::Serialize;

/// Reversible cell potential `U_rev = Delta g_f / (n_e F)` \[V\] (1.2297 V by default).
pub fn reversible_voltage_v(fc: &FuelCell) -> f64 {
    fc.gibbs_kj_per_mol * 1e3 / (f64::from(fc.n_electrons) * fc.faraday_c_per_mol)
}

/// Activation coefficient `c_0 = -5.8e-4 T + 0.5736` \[V\] (0.3804 V by default).
pub fn activation_c0_v(fc: &FuelCell) -> f64 {
    fc.activation_c0_slope_v_per_k * fc.temperature_k + fc.activation_c0_intercept_v
}

/// Activation coefficient `c_1 = R T / (n_e F)` (0.01435 by default), used as the current
/// density scale of eq. (14) \[A/cm^2\] in the reading `exp(-i / c_1)` (module docs).
pub fn activation_c1(fc: &FuelCell) -> f64 {
    fc.gas_constant_j_per_mol_k * fc.temperature_k
        / (f64::from(fc.n_electrons) * fc.faraday_c_per_mol)
}

/// Area-specific resistance `R~_FC = R_FC A_FC` \[Ohm cm^2\] (0.48 by default).
pub fn area_specific_resistance_ohm_cm2(fc: &FuelCell) -> f64 {
    fc.ohmic_resistance_ohm * fc.area_cm2
}

/// Orientation factor `1 + k_0 sin(k_1 |gamma|)` of eq. (18), gamma in degrees \[-\].
pub fn orientation_factor(fc: &FuelCell, gamma_deg: f64) -> f64 {
    1.0 + fc.orientation_k0 * (fc.orientation_k1 * gamma_deg.abs()).to_radians().sin()
}

/// Single-cell resistance `R'_FC = R~'_FC / A_FC = R_FC (1 + k_0 sin(k_1 |gamma|))` \[Ohm\].
pub fn cell_resistance_ohm(fc: &FuelCell, gamma_deg: f64) -> f64 {
    fc.ohmic_resistance_ohm * orientation_factor(fc, gamma_deg)
}

/// Nonlinear polarization curve, eq. (13), at current density `i_acm2` \[A/cm^2\] -> \[V\].
pub fn cell_voltage_nonlinear_v(fc: &FuelCell, i_acm2: f64) -> f64 {
    let u_act = activation_c0_v(fc) * (1.0 - (-i_acm2 / activation_c1(fc)).exp());
    let u_ohm = i_acm2 * area_specific_resistance_ohm_cm2(fc);
    let u_conc = fc.conc_d0_v * (fc.conc_d1_cm2_per_a * i_acm2).exp();
    reversible_voltage_v(fc) - u_act - u_ohm - u_conc
}

/// Linearized, orientation-dependent cell voltage, eqs. (17)-(18):
/// `U_FC = U_OC - R~_FC (1 + k_0 sin(k_1 |gamma|)) i` \[V\].
pub fn cell_voltage_linear_v(fc: &FuelCell, i_acm2: f64, gamma_deg: f64) -> f64 {
    fc.u_oc_v - area_specific_resistance_ohm_cm2(fc) * orientation_factor(fc, gamma_deg) * i_acm2
}

/// A straight line fitted to the polarization curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinearFit {
    /// Intercept of the line at `i = 0`: the `U_OC` of eq. (17) \[V\].
    pub intercept_v: f64,
    /// The line's slope magnitude \[Ohm cm^2\] (the free fit; compare with `R~_FC`).
    pub slope_ohm_cm2: f64,
    /// Intercept when the slope is fixed to `R~_FC`, as eq. (17) uses it \[V\].
    pub intercept_fixed_slope_v: f64,
    /// Root-mean-square residual of the free fit \[V\].
    pub rms_residual_v: f64,
}

/// Least-squares line through the nonlinear curve (13) on `n` equally spaced current
/// densities in `[i_min, i_max]` \[A/cm^2\]; the paper's eq. (17) excludes `i < 0.1`.
/// Lets a user who changes cell parameters recompute `U_OC`. With the defaults over
/// `0.1..=0.6` the intercept is about 0.85 V.
pub fn fit_linearization(fc: &FuelCell, i_min: f64, i_max: f64, n: usize) -> Option<LinearFit> {
    if n < 2 || !(i_min.is_finite() && i_max.is_finite() && i_max > i_min) {
        return None;
    }
    let xs: Vec<f64> = (0..n)
        .map(|k| i_min + (i_max - i_min) * k as f64 / (n - 1) as f64)
        .collect();
    let ys: Vec<f64> = xs
        .iter()
        .map(|&i| cell_voltage_nonlinear_v(fc, i))
        .collect();
    let nf = n as f64;
    let mx = xs.iter().sum::<f64>() / nf;
    let my = ys.iter().sum::<f64>() / nf;
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let rms = (xs
        .iter()
        .zip(&ys)
        .map(|(x, y)| (y - intercept - slope * x).powi(2))
        .sum::<f64>()
        / nf)
        .sqrt();
    let r = area_specific_resistance_ohm_cm2(fc);
    Some(LinearFit {
        intercept_v: intercept,
        slope_ohm_cm2: -slope,
        intercept_fixed_slope_v: my + r * mx,
        rms_residual_v: rms,
    })
}

/// Maximum load power, eq. (26): `n (U_OC - kappa)^2 / (4 R') - P_0` \[W\] at climb angle
/// `gamma_deg` (795 W level, about 333 W at 20 degrees with the defaults).
pub fn max_load_power_w(fc: &FuelCell, gamma_deg: f64) -> f64 {
    let n = f64::from(fc.n_cells);
    let e = fc.u_oc_v - fc.kappa_aux_v;
    n * e * e / (4.0 * cell_resistance_ohm(fc, gamma_deg)) - fc.bias_power_w
}

/// Refuses a stack that delivers no power: `P_FC,max(0)` of eq. (26) not above zero (a bias
/// power `P_0` at or above the stack's gross maximum `n (U_OC - kappa)^2 / (4 R')`). Checked
/// with the parameters ([`crate::HybridModel::new`], [`crate::Config::validate`]) after
/// [`crate::params::SuavParams::validate`]; kept here, beside eq. (26), so that the
/// parameters do not import the model.
pub fn check_delivers_power(fc: &FuelCell) -> crate::Result<()> {
    let pmax = max_load_power_w(fc, 0.0);
    if !(pmax.is_finite() && pmax > 0.0) {
        return Err(crate::Error::InvalidParameter {
            name: "params.fuel_cell.bias_power_w".into(),
            value: crate::error::show(fc.bias_power_w),
            expected: format!(
                "below the stack's gross maximum power n_FC (U_OC - kappa_aux)^2 / (4 R'_FC) \
                 = {} W (eq. 26: with this bias the fuel cell delivers no power)",
                crate::error::show(pmax + fc.bias_power_w)
            ),
        });
    }
    Ok(())
}

/// Stack current `I_FC` for a load `load_w` \[W\] at climb angle `gamma_deg`, eq. (20) \[A\]:
/// the smaller root of eq. (19), the stable operating branch.
///
/// A negative load, or one above [`max_load_power_w`] (negative discriminant), is a typed
/// [`Limit`].
pub fn stack_current_a(fc: &FuelCell, load_w: f64, gamma_deg: f64) -> Result<f64, Limit> {
    let load = finite("fuel_cell_load_w", load_w)?;
    finite("gamma_deg", gamma_deg)?;
    if load < 0.0 {
        return Err(Limit::NegativeFuelCellLoad { load_w: load });
    }
    let n = f64::from(fc.n_cells);
    let r = cell_resistance_ohm(fc, gamma_deg);
    let b = n * (fc.u_oc_v - fc.kappa_aux_v);
    // At exactly P_FC,max the discriminant is 0 up to rounding: clamp a tiny negative value so
    // a load that `max_load_power_w` accepts is never refused.
    let mut disc = b * b - 4.0 * n * r * (load + fc.bias_power_w);
    if disc < 0.0 && disc > -1e-12 * b * b {
        disc = 0.0;
    }
    if disc < 0.0 {
        return Err(Limit::FuelCellOverload {
            load_w: load,
            max_w: max_load_power_w(fc, gamma_deg),
        });
    }
    // Numerically stable form of (b - sqrt(disc)) / (2 n r).
    Ok(2.0 * (load + fc.bias_power_w) / (b + disc.sqrt()))
}

/// Auxiliary power, eq. (12): `P_aux = P_0 + n_FC kappa I_FC` \[W\].
pub fn aux_power_w(fc: &FuelCell, stack_current_a: f64) -> f64 {
    fc.bias_power_w + f64::from(fc.n_cells) * fc.kappa_aux_v * stack_current_a
}

/// Total stack power, eq. (10), with the linearized voltage (18):
/// `n_FC U_FC I_FC` \[W\].
pub fn stack_power_w(fc: &FuelCell, stack_current_a: f64, gamma_deg: f64) -> f64 {
    let u = fc.u_oc_v - cell_resistance_ohm(fc, gamma_deg) * stack_current_a;
    f64::from(fc.n_cells) * u * stack_current_a
}

/// One row of the polarization curve (Fig. 2 of the paper).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PolarizationPoint {
    /// Current density `i_FC` \[A/cm^2\].
    pub current_density_acm2: f64,
    /// Nonlinear cell voltage, eq. (13) \[V\].
    pub voltage_nonlinear_v: f64,
    /// Linearized cell voltage, eq. (17) (level flight) \[V\].
    pub voltage_linear_v: f64,
    /// Stack power `n_FC U_FC I_FC` with the linearized voltage (the model's), eq. (10) \[W\].
    pub stack_power_w: f64,
    /// Stack power with the nonlinear voltage \[W\].
    pub stack_power_nonlinear_w: f64,
    /// Auxiliary power, eq. (12) \[W\].
    pub aux_power_w: f64,
}

/// The polarization curve on `n` current densities from `0` to `i_max_acm2` \[A/cm^2\].
pub fn polarization_curve(fc: &FuelCell, i_max_acm2: f64, n: usize) -> Vec<PolarizationPoint> {
    let n = n.max(2);
    (0..n)
        .map(|k| {
            let i = i_max_acm2 * k as f64 / (n - 1) as f64;
            let current = i * fc.area_cm2;
            let u_nl = cell_voltage_nonlinear_v(fc, i);
            let u_lin = cell_voltage_linear_v(fc, i, 0.0);
            let nc = f64::from(fc.n_cells);
            PolarizationPoint {
                current_density_acm2: i,
                voltage_nonlinear_v: u_nl,
                voltage_linear_v: u_lin,
                stack_power_w: nc * u_lin * current,
                stack_power_nonlinear_w: nc * u_nl * current,
                aux_power_w: aux_power_w(fc, current),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn paper_constants() {
        let fc = FuelCell::default();
        // U_rev = 237300 / (2 * 96485) = 1.22972 V (paper-notes: 1.2297 V).
        assert_relative_eq!(reversible_voltage_v(&fc), 1.2297, epsilon = 1e-4);
        // c0 = -5.8e-4 * 333.15 + 0.5736 = 0.38037 V.
        assert_relative_eq!(activation_c0_v(&fc), 0.3804, epsilon = 1e-4);
        // c1 = 8.314 * 333.15 / (2 * 96485) = 0.014354.
        assert_relative_eq!(activation_c1(&fc), 0.01435, epsilon = 1e-5);
        assert_relative_eq!(area_specific_resistance_ohm_cm2(&fc), 0.48, epsilon = 1e-12);
    }

    #[test]
    fn max_power_golden_numbers() {
        let fc = FuelCell::default();
        // Section 3.1: 795 W at 0 deg. Eq. (26): 12 * 0.8^2 / (4 * 0.0024) - 5 = 795 W.
        assert_relative_eq!(max_load_power_w(&fc, 0.0), 795.0, epsilon = 1.0);
        // Section 3.1: 335.71 W at 20 deg (795 / 2.368); eq. (26) gives 332.8 W, within 1%.
        assert_relative_eq!(max_load_power_w(&fc, 20.0), 335.71, max_relative = 0.01);
        assert_relative_eq!(max_load_power_w(&fc, -20.0), max_load_power_w(&fc, 20.0));
        // The paper's "496.14 W" at 10 deg is a misprint of 469.14 = 795 / (1 + 4 sin 10°).
        assert_relative_eq!(max_load_power_w(&fc, 10.0), 469.14, max_relative = 0.01);
    }

    #[test]
    fn resistance_ratio_at_20_degrees() {
        let fc = FuelCell::default();
        let ratio = cell_resistance_ohm(&fc, 20.0) / cell_resistance_ohm(&fc, 0.0);
        assert_relative_eq!(ratio, 1.0 + 4.0 * 20f64.to_radians().sin(), epsilon = 1e-12);
        assert_relative_eq!(ratio, 2.368, epsilon = 1e-3);
    }

    #[test]
    fn fit_gives_paper_intercept() {
        let fc = FuelCell::default();
        let fit = fit_linearization(&fc, 0.1, 0.6, 501).unwrap();
        // paper-notes: a least-squares line through (13) over 0.1..0.6 A/cm^2 has
        // intercept 0.8505 V.
        assert_relative_eq!(fit.intercept_v, 0.8505, epsilon = 2e-3);
        assert!(fit_linearization(&fc, 0.6, 0.1, 10).is_none());
    }

    #[test]
    fn overload_and_negative_load_are_limits() {
        let fc = FuelCell::default();
        assert!(matches!(
            stack_current_a(&fc, 800.0, 0.0),
            Err(Limit::FuelCellOverload { .. })
        ));
        assert!(matches!(
            stack_current_a(&fc, -1.0, 0.0),
            Err(Limit::NegativeFuelCellLoad { .. })
        ));
        assert!(stack_current_a(&fc, max_load_power_w(&fc, 0.0) - 1e-9, 0.0).is_ok());
    }

    proptest! {
        /// Eq. (20) solves eq. (19), and the stack power balance (10)-(12) holds.
        #[test]
        fn eq20_solves_eq19(frac in 0.0f64..1.0, gamma in -30.0f64..30.0) {
            let fc = FuelCell::default();
            let load = frac * max_load_power_w(&fc, gamma);
            let i = stack_current_a(&fc, load, gamma).unwrap();
            let n = f64::from(fc.n_cells);
            let r = cell_resistance_ohm(&fc, gamma);
            let residual = n * r * i * i - (n * fc.u_oc_v - n * fc.kappa_aux_v) * i
                + load + fc.bias_power_w;
            prop_assert!(residual.abs() < 1e-8 * (1.0 + load));
            let balance = stack_power_w(&fc, i, gamma) - load - aux_power_w(&fc, i);
            prop_assert!(balance.abs() < 1e-8 * (1.0 + load));
            // The smaller root: the stable branch, below the current at maximum power.
            prop_assert!(i <= (fc.u_oc_v - fc.kappa_aux_v) / (2.0 * r) + 1e-9);
        }
    }
}
