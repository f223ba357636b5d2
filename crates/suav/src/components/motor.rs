//! Electric motor (paper Section 2.3, eqs. 8-9).
//!
//! The paper writes the shaft speed as `N = v / (J d_p)` and calls it RPM, but `v / (J d_p)` is
//! in revolutions per second while `K_V` is in RPM/V. Following paper-notes, this model uses
//! `N = 60 v / (J d_p)` \[RPM\]. Then from (8)-(9): `I_M = P_P K_V / N + I_M,0`,
//! `U_M = N / K_V + R_M I_M`, `P_M = U_M I_M` and `eta_M = P_P / P_M`.

use super::Limit;
use super::limit::finite;
use crate::params::{Motor, Propeller};

/// The electrical operating point of the motor driver.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MotorPoint {
    /// Shaft speed `N` \[RPM\].
    pub rpm: f64,
    /// Input current `I_M` \[A\].
    pub current_a: f64,
    /// Input voltage `U_M` \[V\].
    pub voltage_v: f64,
    /// Input power `P_M = U_M I_M` \[W\].
    pub power_w: f64,
    /// Efficiency `eta_M = P_P / P_M` \[-\].
    pub efficiency: f64,
}

/// Shaft speed `N = 60 v / (J d_p)` \[RPM\] (the paper's eq. after (9), with the factor 60 that
/// turns revolutions per second into RPM; see the module docs).
pub fn shaft_speed_rpm(p: &Propeller, speed_mps: f64) -> f64 {
    60.0 * speed_mps / (p.advance_ratio * p.diameter_m)
}

/// Motor operating point for a propeller power `propeller_power_w` \[W\] at airspeed
/// `speed_mps` \[m/s\] (eqs. 8-9).
pub fn motor_point(
    m: &Motor,
    p: &Propeller,
    propeller_power_w: f64,
    speed_mps: f64,
) -> Result<MotorPoint, Limit> {
    let pp = finite("propeller_power_w", propeller_power_w)?;
    let v = finite("speed_mps", speed_mps)?;
    if v <= 0.0 {
        return Err(Limit::NonPositiveSpeed { speed_mps: v });
    }
    let rpm = shaft_speed_rpm(p, v);
    let current_a = pp * m.kv_rpm_per_v / rpm + m.no_load_current_a;
    let voltage_v = rpm / m.kv_rpm_per_v + m.resistance_ohm * current_a;
    let power_w = voltage_v * current_a;
    let efficiency = if power_w > 0.0 { pp / power_w } else { 0.0 };
    Ok(MotorPoint {
        rpm,
        current_a,
        voltage_v,
        power_w,
        efficiency,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn satisfies_eq8_and_eq9() {
        let (m, p) = (Motor::default(), Propeller::default());
        let pt = motor_point(&m, &p, 45.0, 15.0).unwrap();
        // (9): N = (U_M - R_M I_M) K_V
        assert_relative_eq!(
            pt.rpm,
            (pt.voltage_v - m.resistance_ohm * pt.current_a) * m.kv_rpm_per_v,
            max_relative = 1e-12
        );
        // (8): P_P = (U_M - I_M R_M)(I_M - I_M0)
        assert_relative_eq!(
            45.0,
            (pt.voltage_v - pt.current_a * m.resistance_ohm) * (pt.current_a - m.no_load_current_a),
            max_relative = 1e-12
        );
        assert!(pt.efficiency > 0.0 && pt.efficiency < 1.0);
    }
}
