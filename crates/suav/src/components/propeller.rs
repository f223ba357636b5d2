//! Propeller power and propulsive efficiency (paper Section 2.2, eqs. 6-7).
//!
//! Actuator-disk theory gives the ideal power `P_ideal = T v / 2 (1 + sqrt(1 + 8 T / (pi rho v^2
//! d_p^2)))`; the actual power is 15% larger (`ideal_power_factor`), so with `P = T v`:
//! `P_P = 1.15 P / 2 (1 + sqrt(1 + 8 P / (pi rho v^3 d_p^2)))` and `eta_P = P / P_P` (eq. 7).

use super::Limit;
use super::limit::finite;
use crate::params::Propeller;
use std::f64::consts::PI;

/// Shaft power the propeller needs, `P_P` (eqs. 6-7) \[W\], for a flight power `flight_power_w`
/// = `T v` \[W\] at airspeed `speed_mps` \[m/s\] and density `rho_kgpm3` \[kg/m^3\].
pub fn propeller_power_w(
    p: &Propeller,
    flight_power_w: f64,
    speed_mps: f64,
    rho_kgpm3: f64,
) -> Result<f64, Limit> {
    let power = finite("flight_power_w", flight_power_w)?;
    let v = finite("speed_mps", speed_mps)?;
    if v <= 0.0 {
        return Err(Limit::NonPositiveSpeed { speed_mps: v });
    }
    let d = p.diameter_m;
    let disk = 1.0 + 8.0 * power.max(0.0) / (PI * rho_kgpm3 * v.powi(3) * d * d);
    Ok(p.ideal_power_factor * power / 2.0 * (1.0 + disk.sqrt()))
}

/// Propulsive efficiency `eta_P = P_sUAV / P_P` (eq. 7) \[-\]; 0 when no power is needed.
pub fn propulsive_efficiency(flight_power_w: f64, propeller_power_w: f64) -> f64 {
    if propeller_power_w > 0.0 {
        flight_power_w / propeller_power_w
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn efficiency_matches_eq7() {
        let p = Propeller::default();
        let (power, v, rho) = (36.0, 15.0, 1.225);
        let pp = propeller_power_w(&p, power, v, rho).unwrap();
        let thrust = power / v;
        let eta7 = 2.0
            / (1.15
                + 1.15 * (1.0 + 8.0 * thrust / (PI * rho * v * v * p.diameter_m.powi(2))).sqrt());
        assert_relative_eq!(propulsive_efficiency(power, pp), eta7, max_relative = 1e-12);
        assert!(eta7 < 1.0 / 1.15);
    }
}
