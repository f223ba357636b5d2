//! Air density in the ISA troposphere (paper Section 2.1: "rho_air is a function of altitude").
//!
//! The paper does not say which atmosphere it uses; paper-notes prescribes the International
//! Standard Atmosphere below the tropopause: `T = T0 - L h`, `p = p0 (T/T0)^(g/(R L))`,
//! `rho = p / (R T)`, which gives 1.225 kg/m^3 at sea level.

/// Sea-level standard temperature \[K\].
pub const T0_K: f64 = 288.15;
/// Sea-level standard pressure \[Pa\].
pub const P0_PA: f64 = 101_325.0;
/// Temperature lapse rate in the troposphere \[K/m\].
pub const LAPSE_K_PER_M: f64 = 0.0065;
/// Specific gas constant of dry air \[J/(kg K)\].
pub const R_AIR_J_PER_KG_K: f64 = 287.052_87;
/// Standard gravity used by the ISA \[m/s^2\].
pub const G0_MPS2: f64 = 9.806_65;
/// Altitude of the tropopause \[m\]; the model is clamped to `[-500, 11000]` m.
pub const TROPOPAUSE_M: f64 = 11_000.0;

/// ISA air density \[kg/m^3\] at geometric `altitude_m` \[m\] (treated as geopotential; the
/// difference is below 0.2% under 11 km). Altitudes outside `[-500, 11000]` m are clamped, and
/// a non-finite altitude gives the sea-level density.
pub fn air_density_kgpm3(altitude_m: f64) -> f64 {
    let h = if altitude_m.is_finite() {
        altitude_m.clamp(-500.0, TROPOPAUSE_M)
    } else {
        0.0
    };
    let t = T0_K - LAPSE_K_PER_M * h;
    let p = P0_PA * (t / T0_K).powf(G0_MPS2 / (R_AIR_J_PER_KG_K * LAPSE_K_PER_M));
    p / (R_AIR_J_PER_KG_K * t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn isa_reference_values() {
        assert_relative_eq!(air_density_kgpm3(0.0), 1.225, max_relative = 1e-4);
        // ISA tables: 1000 m -> 1.1117, 5000 m -> 0.7364 kg/m^3.
        assert_relative_eq!(air_density_kgpm3(1000.0), 1.1117, max_relative = 1e-3);
        assert_relative_eq!(air_density_kgpm3(5000.0), 0.7364, max_relative = 1e-3);
        assert!(air_density_kgpm3(f64::NAN).is_finite());
    }
}
