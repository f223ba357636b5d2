//! Hydrogen consumption (paper eq. 32, Faraday's law).
//!
//! `dm_FR/dt = -n_FC I_FC M_h / (n_e F)` in grams per second, with `M_h` in g/mol.

use crate::params::FuelCell;

/// Rate of change of the remaining hydrogen mass, eq. (32) \[g/s\] (negative while the stack
/// delivers current `stack_current_a` \[A\]).
pub fn fuel_rate_gps(fc: &FuelCell, stack_current_a: f64) -> f64 {
    -f64::from(fc.n_cells) * stack_current_a * fc.hydrogen_molar_mass_g_per_mol
        / (f64::from(fc.n_electrons) * fc.faraday_c_per_mol)
}

/// Electrical energy per gram of hydrogen at cell voltage `cell_voltage_v` [Wh/g]:
/// `U n_e F / M_h / 3600`.
pub fn energy_per_gram_wh(fc: &FuelCell, cell_voltage_v: f64) -> f64 {
    cell_voltage_v * f64::from(fc.n_electrons) * fc.faraday_c_per_mol
        / fc.hydrogen_molar_mass_g_per_mol
        / 3600.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn faradays_law() {
        let fc = FuelCell::default();
        // 12 cells at 10 A: 120 A of electrons-per-cell flow; each mole of H2 gives 2 F of
        // charge, so 120 / (2 * 96485) mol/s = 6.2186e-4 mol/s = 1.24372e-3 g/s.
        let rate = fuel_rate_gps(&fc, 10.0);
        assert_relative_eq!(
            rate,
            -12.0 * 10.0 / (2.0 * 96485.0) * 2.0,
            max_relative = 1e-12
        );
        assert_relative_eq!(rate, -1.243716e-3, max_relative = 1e-5);
    }
}
