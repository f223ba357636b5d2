//! Derived figures of a parameter set (paper Section 3.1), as `suav params` prints them.

use crate::components::{battery, fuel_cell, hydrogen};
use crate::params::SuavParams;
use serde::Serialize;
use std::collections::BTreeMap;

/// The load \[W\] at which the hydrogen energy is evaluated: a typical cruise demand, about the
/// motor power of level flight near 20 m/s in this model (the project's choice).
pub const TYPICAL_FC_LOAD_W: f64 = 100.0;

/// The derived figures of a parameter set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DerivedFigures {
    /// Reversible cell potential `U_rev` \[V\].
    pub u_rev_v: f64,
    /// Linearized intercept `U_OC` used by the model (a parameter) \[V\].
    pub u_oc_v: f64,
    /// `U_OC` from a least-squares fit of eq. (13) over 0.1..0.6 A/cm^2 \[V\].
    pub u_oc_fit_v: f64,
    /// `P_FC,max` (eq. 26) at |gamma| = 0, 10 and 20 degrees, keyed by the angle \[W\].
    pub fc_max_power_w: BTreeMap<String, f64>,
    /// Theoretical maximum battery power `n_B U_B,max^2 / (4 R_B)` \[W\].
    pub battery_max_power_w: f64,
    /// Current-limited battery power `n_B U_B,max I_B,max` \[W\].
    pub battery_current_limited_power_w: f64,
    /// Open-circuit energy of the battery between `SOC_min` and `SOC_max` \[Wh\].
    pub battery_usable_energy_wh: f64,
    /// Electrical stack energy of the hydrogen between `M_FR,min` and `M_FR,max`, at the
    /// linearized cell voltage of [`Self::hydrogen_energy_load_w`] in level flight \[Wh\].
    pub hydrogen_usable_energy_wh: f64,
    /// The fuel cell load at which the hydrogen energy is evaluated \[W\].
    pub hydrogen_energy_load_w: f64,
    /// The linearized cell voltage at that load \[V\].
    pub hydrogen_energy_cell_voltage_v: f64,
    /// Energy delivered to the load (auxiliaries excluded) from the usable hydrogen at that
    /// load \[Wh\].
    pub hydrogen_usable_load_energy_wh: f64,
}

impl DerivedFigures {
    /// Computes the figures of `p` (assumed validated).
    pub fn of(p: &SuavParams) -> Self {
        let fc = &p.fuel_cell;
        let b = &p.battery;
        let l = &p.limits;
        let fc_max_power_w = [0.0, 10.0, 20.0]
            .iter()
            .map(|&g| (format!("{g}"), fuel_cell::max_load_power_w(fc, g)))
            .collect();
        let fit = fuel_cell::fit_linearization(fc, 0.1, 0.6, 501);
        let load = TYPICAL_FC_LOAD_W.min(0.5 * fuel_cell::max_load_power_w(fc, 0.0));
        let (cell_v, stack_wh, load_wh) = match fuel_cell::stack_current_a(fc, load, 0.0) {
            Ok(i) => {
                let u = fc.u_oc_v - fuel_cell::cell_resistance_ohm(fc, 0.0) * i;
                let grams = l.fuel_max_g - l.fuel_min_g;
                let seconds = grams / -hydrogen::fuel_rate_gps(fc, i);
                (
                    u,
                    grams * hydrogen::energy_per_gram_wh(fc, u),
                    load * seconds / 3600.0,
                )
            }
            Err(_) => (f64::NAN, f64::NAN, f64::NAN),
        };
        Self {
            u_rev_v: fuel_cell::reversible_voltage_v(fc),
            u_oc_v: fc.u_oc_v,
            u_oc_fit_v: fit.map_or(f64::NAN, |f| f.intercept_v),
            fc_max_power_w,
            battery_max_power_w: battery::max_power_w(b, 1.0),
            battery_current_limited_power_w: battery::current_limited_power_w(b),
            battery_usable_energy_wh: battery::energy_between_wh(b, l.soc_min, l.soc_max),
            hydrogen_usable_energy_wh: stack_wh,
            hydrogen_energy_load_w: load,
            hydrogen_energy_cell_voltage_v: cell_v,
            hydrogen_usable_load_energy_wh: load_wh,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn paper_figures() {
        let d = DerivedFigures::of(&SuavParams::default());
        assert_relative_eq!(d.fc_max_power_w["0"], 795.0, epsilon = 1.0);
        assert_relative_eq!(d.fc_max_power_w["20"], 335.71, max_relative = 0.01);
        assert_relative_eq!(d.battery_max_power_w, 2940.0, epsilon = 0.5);
        assert_relative_eq!(d.battery_current_limited_power_w, 1176.0, epsilon = 0.5);
        assert!(d.hydrogen_usable_energy_wh > d.hydrogen_usable_load_energy_wh);
        // 7 g of H2 at ~0.8 V: 7 * 0.8 * 2 * 96485 / 2 / 3600 = 150 Wh.
        assert_relative_eq!(d.hydrogen_usable_energy_wh, 150.0, max_relative = 0.05);
    }
}
