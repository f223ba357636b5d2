//! Thrust and flight power required (paper Section 2.1, eqs. 1-5).
//!
//! With lift equal to weight (vertical acceleration neglected), eqs. (1)-(3) give the thrust
//! required, eq. (4):
//!
//! `T = sqrt( (m dv/dt + m g sin(gamma) + 0.5 rho v^2 S C_D0 + 2 K m^2 g^2 / (rho v^2 S))^2
//!          + (m v dgamma/dt + m g cos(gamma) - m g)^2 )`,
//!
//! and the power required `P_sUAV = T v`, eq. (5). Angles are in degrees at the interface and
//! `dgamma/dt` in degrees per second; both are converted to radians inside.

use super::Limit;
use super::limit::finite;
use crate::params::Airframe;

/// Thrust required, eq. (4) \[N\].
///
/// * `speed_mps`: airspeed `v` \[m/s\], must be > 0;
/// * `accel_mps2`: `dv/dt` \[m/s^2\];
/// * `gamma_deg`: climb angle \[deg\];
/// * `gamma_rate_degps`: `dgamma/dt` \[deg/s\];
/// * `rho_kgpm3`: air density \[kg/m^3\], must be > 0.
pub fn thrust_n(
    a: &Airframe,
    speed_mps: f64,
    accel_mps2: f64,
    gamma_deg: f64,
    gamma_rate_degps: f64,
    rho_kgpm3: f64,
) -> Result<f64, Limit> {
    let v = finite("speed_mps", speed_mps)?;
    finite("accel_mps2", accel_mps2)?;
    finite("gamma_deg", gamma_deg)?;
    finite("gamma_rate_degps", gamma_rate_degps)?;
    finite("rho_kgpm3", rho_kgpm3)?;
    if v <= 0.0 {
        return Err(Limit::NonPositiveSpeed { speed_mps: v });
    }
    if rho_kgpm3 <= 0.0 {
        return Err(Limit::NonFinite {
            quantity: "rho_kgpm3",
        });
    }
    let (m, g, s) = (a.mass_kg, a.gravity_mps2, a.wing_area_m2);
    let gamma = gamma_deg.to_radians();
    let gamma_rate = gamma_rate_degps.to_radians();
    let q_s = 0.5 * rho_kgpm3 * v * v * s;
    let along = m * accel_mps2
        + m * g * gamma.sin()
        + q_s * a.cd0
        + 2.0 * a.induced_drag_k * m * m * g * g / (rho_kgpm3 * v * v * s);
    let normal = m * v * gamma_rate + m * g * gamma.cos() - m * g;
    Ok(along.hypot(normal))
}

/// Flight power required, eq. (5): `P_sUAV = T v` \[W\].
pub fn flight_power_w(thrust_n: f64, speed_mps: f64) -> f64 {
    thrust_n * speed_mps
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn level_steady_flight_is_drag() {
        let a = Airframe::default();
        let (v, rho) = (15.0, 1.225);
        let t = thrust_n(&a, v, 0.0, 0.0, 0.0, rho).unwrap();
        // Hand computation: q S C_D0 = 1.2869 N, induced 2 K m^2 g^2/(rho v^2 S) = 1.1121 N.
        assert_relative_eq!(t, 2.3990, max_relative = 1e-3);
    }

    #[test]
    fn climbing_and_accelerating_need_more_thrust() {
        let a = Airframe::default();
        let t0 = thrust_n(&a, 15.0, 0.0, 0.0, 0.0, 1.225).unwrap();
        assert!(thrust_n(&a, 15.0, 0.5, 0.0, 0.0, 1.225).unwrap() > t0);
        assert!(thrust_n(&a, 15.0, 0.0, 5.0, 0.0, 1.225).unwrap() > t0);
    }

    #[test]
    fn non_positive_speed_is_a_limit() {
        let a = Airframe::default();
        assert!(matches!(
            thrust_n(&a, 0.0, 0.0, 0.0, 0.0, 1.225),
            Err(Limit::NonPositiveSpeed { .. })
        ));
        assert!(thrust_n(&a, f64::NAN, 0.0, 0.0, 0.0, 1.225).is_err());
    }
}
