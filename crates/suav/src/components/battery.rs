//! Battery pack (paper Section 2.5, eqs. 21-24, and eqs. 28-31 of Section 3.1).
//!
//! `n_B` cells in series; per cell the open-circuit voltage is linear in SOC (21),
//! `U_B,OC = SOC (U_B,max - U_B,min) + U_B,min`; the pack power is
//! `P_B = n_B (U_B,OC I_B - I_B^2 R_B,int)` (23), positive when discharging; the current is
//! the smaller root `I_B = (U - sqrt(U^2 - 4 R_B P_B / n_B)) / (2 R_B)`; and
//! `dSOC/dt = -I_B / C_B` (28), coulombic efficiency 1. Charging is `P_B < 0`.
//!
//! The theoretical maximum power `n_B U^2 / (4 R_B)` is 2940 W at `U = U_B,max`; the paper's
//! 1176 W is `n_B U_B,max I_B,max`, the current limit with the resistance loss ignored
//! (paper-notes). A demand the battery cannot meet (negative discriminant, or a discharge
//! current above `I_B,max`) is a typed [`Limit`]. The paper limits only the discharge current;
//! charging currents are not limited here either.

use super::Limit;
use super::limit::finite;
use crate::params::Battery;

/// Cell open-circuit voltage, eq. (21) \[V\].
pub fn ocv_cell_v(b: &Battery, soc: f64) -> f64 {
    soc * (b.ocv_max_v - b.ocv_min_v) + b.ocv_min_v
}

/// Theoretical maximum pack power at `soc`, `n_B U_B,OC^2 / (4 R_B,int)` \[W\]: the power at
/// which the discriminant of (23) vanishes.
pub fn max_power_w(b: &Battery, soc: f64) -> f64 {
    let u = ocv_cell_v(b, soc);
    f64::from(b.n_cells) * u * u / (4.0 * b.internal_resistance_ohm)
}

/// The paper's current-limited pack power `n_B U_B,max I_B,max` \[W\] (1176 W by default;
/// Section 3.1, resistance loss ignored).
pub fn current_limited_power_w(b: &Battery) -> f64 {
    f64::from(b.n_cells) * b.ocv_max_v * b.max_current_a
}

/// Pack power delivered at cell current `current_a` \[A\], eq. (23) \[W\].
pub fn power_from_current_w(b: &Battery, soc: f64, current_a: f64) -> f64 {
    f64::from(b.n_cells)
        * (ocv_cell_v(b, soc) * current_a - current_a * current_a * b.internal_resistance_ohm)
}

/// Battery current \[A\] that delivers `power_w` \[W\] at `soc`: the smaller root of eq. (23).
/// Negative power (charging) gives a negative current.
pub fn current_a(b: &Battery, soc: f64, power_w: f64) -> Result<f64, Limit> {
    let p = finite("battery_power_w", power_w)?;
    let soc = finite("soc", soc)?;
    let u = ocv_cell_v(b, soc);
    let r = b.internal_resistance_ohm;
    let disc = u * u - 4.0 * r * p / f64::from(b.n_cells);
    if disc < 0.0 {
        return Err(Limit::BatteryPower {
            power_w: p,
            max_w: max_power_w(b, soc),
        });
    }
    // Stable form of (u - sqrt(disc)) / (2 r) = 2 (p / n) / (u + sqrt(disc)).
    let i = 2.0 * (p / f64::from(b.n_cells)) / (u + disc.sqrt());
    if i > b.max_current_a {
        return Err(Limit::BatteryCurrent {
            current_a: i,
            max_a: b.max_current_a,
        });
    }
    Ok(i)
}

/// `dSOC/dt = -I_B / C_B`, eq. (28) \[1/s\].
pub fn soc_rate_per_s(b: &Battery, current_a: f64) -> f64 {
    -current_a / b.capacity_c
}

/// `dSOC/dt` from the battery power, eqs. (29)/(31) \[1/s\].
pub fn soc_rate_from_power_per_s(b: &Battery, soc: f64, power_w: f64) -> Result<f64, Limit> {
    current_a(b, soc, power_w).map(|i| soc_rate_per_s(b, i))
}

/// Energy the pack's open-circuit voltage holds between `soc_lo` and `soc_hi` \[Wh\]:
/// `n_B C_B integral U_B,OC(s) ds` (resistance loss excluded).
pub fn energy_between_wh(b: &Battery, soc_lo: f64, soc_hi: f64) -> f64 {
    let span = b.ocv_max_v - b.ocv_min_v;
    let integral =
        b.ocv_min_v * (soc_hi - soc_lo) + span * (soc_hi * soc_hi - soc_lo * soc_lo) / 2.0;
    f64::from(b.n_cells) * b.capacity_c * integral / 3600.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn paper_power_figures() {
        let b = Battery::default();
        // Section 3.1: 8 * 4.2^2 / (4 * 0.012) = 2940 W.
        assert_relative_eq!(max_power_w(&b, 1.0), 2940.0, epsilon = 0.5);
        // Section 3.1: 8 * 4.2 * 35 = 1176 W.
        assert_relative_eq!(current_limited_power_w(&b), 1176.0, epsilon = 0.5);
    }

    #[test]
    fn limits_are_typed() {
        let b = Battery::default();
        assert!(matches!(
            current_a(&b, 0.5, 3000.0),
            Err(Limit::BatteryPower { .. })
        ));
        assert!(matches!(
            current_a(&b, 0.5, 1100.0),
            Err(Limit::BatteryCurrent { .. })
        ));
        assert!(current_a(&b, 0.5, f64::NAN).is_err());
    }

    #[test]
    fn usable_energy() {
        let b = Battery::default();
        // 8 * 14400 C * (2.5 * 0.6 + 1.7 * (0.64 - 0.04) / 2) V / 3600 = 64.32 Wh.
        assert_relative_eq!(energy_between_wh(&b, 0.2, 0.8), 64.32, epsilon = 0.01);
    }

    proptest! {
        /// The current solves eq. (23), and discharging lowers SOC.
        #[test]
        fn current_solves_eq23(soc in 0.0f64..1.0, p in -500.0f64..1000.0) {
            let b = Battery::default();
            match current_a(&b, soc, p) {
                Ok(i) => {
                    prop_assert!((power_from_current_w(&b, soc, i) - p).abs() < 1e-8 * (1.0 + p.abs()));
                    prop_assert!(i <= b.max_current_a);
                    prop_assert!(soc_rate_per_s(&b, i) * p <= 0.0);
                }
                Err(l) => {
                    let expected = matches!(l, Limit::BatteryCurrent { .. } | Limit::BatteryPower { .. });
                    prop_assert!(expected, "unexpected limit {:?}", l);
                }
            }
        }
    }
}
