//! From a flight condition to the motor's electrical power `P_M` (paper Sections 2.1-2.3:
//! eqs. 4, 5, 6-7, 8-9 chained), the operating variable `w_1` of the control problem.

use super::Limit;
use super::{aerodynamics, atmosphere, motor, propeller};
use crate::params::SuavParams;
use serde::Serialize;

/// One operating point of the flight: what the mission time series gives per sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct FlightCondition {
    /// Airspeed `v` \[m/s\].
    pub speed_mps: f64,
    /// `dv/dt` \[m/s^2\].
    pub accel_mps2: f64,
    /// Climb angle `gamma` \[deg\].
    pub gamma_deg: f64,
    /// `dgamma/dt` \[deg/s\].
    pub gamma_rate_degps: f64,
    /// Altitude above sea level \[m\], for the air density.
    pub altitude_m: f64,
}

/// Everything computed on the way from a flight condition to the motor power.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PowertrainPoint {
    /// Air density \[kg/m^3\] (ISA).
    pub rho_kgpm3: f64,
    /// Thrust required `T`, eq. (4) \[N\].
    pub thrust_n: f64,
    /// Flight power `P_sUAV = T v`, eq. (5) \[W\].
    pub flight_power_w: f64,
    /// Propeller shaft power `P_P`, eqs. (6)-(7) \[W\].
    pub propeller_power_w: f64,
    /// Propulsive efficiency `eta_P`, eq. (7) \[-\].
    pub propeller_efficiency: f64,
    /// Shaft speed `N` \[RPM\].
    pub rpm: f64,
    /// Motor current `I_M` \[A\].
    pub motor_current_a: f64,
    /// Motor voltage `U_M` \[V\].
    pub motor_voltage_v: f64,
    /// Motor efficiency `eta_M = P_P / P_M` \[-\].
    pub motor_efficiency: f64,
    /// Motor driver input power `P_M = U_M I_M` \[W\].
    pub motor_power_w: f64,
}

/// The motor power of one flight condition and the quantities on the way.
///
/// ```
/// use suav::components::powertrain::{motor_operating_point, FlightCondition};
/// let p = suav::params::SuavParams::default();
/// let c = FlightCondition { speed_mps: 15.0, ..Default::default() };
/// let pt = motor_operating_point(&p, &c).unwrap();
/// assert!((pt.motor_power_w - 60.5).abs() < 1.0);
/// ```
pub fn motor_operating_point(
    p: &SuavParams,
    c: &FlightCondition,
) -> Result<PowertrainPoint, Limit> {
    check_envelope(c)?;
    let rho = atmosphere::air_density_kgpm3(c.altitude_m);
    let thrust = aerodynamics::thrust_n(
        &p.airframe,
        c.speed_mps,
        c.accel_mps2,
        c.gamma_deg,
        c.gamma_rate_degps,
        rho,
    )?;
    let flight_power = aerodynamics::flight_power_w(thrust, c.speed_mps);
    let pp = propeller::propeller_power_w(&p.propeller, flight_power, c.speed_mps, rho)?;
    let m = motor::motor_point(&p.motor, &p.propeller, pp, c.speed_mps)?;
    Ok(PowertrainPoint {
        rho_kgpm3: rho,
        thrust_n: thrust,
        flight_power_w: flight_power,
        propeller_power_w: pp,
        propeller_efficiency: propeller::propulsive_efficiency(flight_power, pp),
        rpm: m.rpm,
        motor_current_a: m.current_a,
        motor_voltage_v: m.voltage_v,
        motor_efficiency: m.efficiency,
        motor_power_w: m.power_w,
    })
}

/// The flight conditions the models hold for, `(quantity, min, max)`:
/// - altitude within the ISA troposphere model, `[-500, 11000]` m
///   ([`atmosphere::TROPOPAUSE_M`]);
/// - climb angle within `(-90, 90)` deg (eq. 4 resolves the weight along the path);
/// - airspeed up to 100 m/s (Mach 0.3: the drag polar and the propeller model are
///   incompressible); a speed at or below 0 is [`Limit::NonPositiveSpeed`] further on.
pub const ENVELOPE: [(&str, f64, f64); 3] = [
    ("altitude_m", -500.0, atmosphere::TROPOPAUSE_M),
    ("gamma_deg", -89.999, 89.999),
    ("speed_mps", f64::NEG_INFINITY, 100.0),
];

/// Refuses a flight condition outside [`ENVELOPE`] (a non-finite one too) with the quantity
/// named, instead of a clamped or meaningless number.
pub fn check_envelope(c: &FlightCondition) -> Result<(), Limit> {
    for ((quantity, min, max), value) in
        ENVELOPE
            .iter()
            .zip([c.altitude_m, c.gamma_deg, c.speed_mps])
    {
        if !value.is_finite() {
            return Err(Limit::NonFinite { quantity });
        }
        if value < *min || value > *max {
            return Err(Limit::OutsideEnvelope {
                quantity,
                value,
                min: *min,
                max: *max,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn level(v: f64) -> f64 {
        let c = FlightCondition {
            speed_mps: v,
            ..Default::default()
        };
        motor_operating_point(&SuavParams::default(), &c)
            .unwrap()
            .motor_power_w
    }

    #[test]
    fn paper_notes_reference_points() {
        // paper-notes: "At v = 15 m/s level flight this gives P_M ~ 60 W; at 22 m/s ~ 112 W."
        assert_relative_eq!(level(15.0), 60.5, epsilon = 1.0);
        assert_relative_eq!(level(22.0), 112.0, epsilon = 2.0);
    }

    #[test]
    fn minimum_power_between_10_and_15_mps() {
        let speeds: Vec<f64> = (40..=300).map(|k| k as f64 * 0.1).collect();
        let (mut best_v, mut best_p) = (0.0, f64::INFINITY);
        for &v in &speeds {
            let pm = level(v);
            if pm < best_p {
                best_p = pm;
                best_v = v;
            }
        }
        assert!((10.0..=15.0).contains(&best_v), "minimum at {best_v} m/s");
    }

    #[test]
    fn power_rises_with_climb_and_acceleration() {
        let p = SuavParams::default();
        let base = FlightCondition {
            speed_mps: 15.0,
            ..Default::default()
        };
        let pm = |c: FlightCondition| motor_operating_point(&p, &c).unwrap().motor_power_w;
        let mut last = pm(base);
        for g in [2.0, 5.0, 10.0, 20.0] {
            let now = pm(FlightCondition {
                gamma_deg: g,
                ..base
            });
            assert!(now > last, "P_M at {g} deg = {now} <= {last}");
            last = now;
        }
        let mut last = pm(base);
        for a in [0.2, 0.5, 1.0] {
            let now = pm(FlightCondition {
                accel_mps2: a,
                ..base
            });
            assert!(now > last);
            last = now;
        }
    }

    proptest! {
        #[test]
        fn finite_or_typed_limit(
            v in -5.0f64..60.0,
            a in -5.0f64..5.0,
            g in -45.0f64..45.0,
            gr in -10.0f64..10.0,
            h in -1000.0f64..12000.0,
        ) {
            let c = FlightCondition { speed_mps: v, accel_mps2: a, gamma_deg: g,
                gamma_rate_degps: gr, altitude_m: h };
            match motor_operating_point(&SuavParams::default(), &c) {
                Ok(pt) => {
                    prop_assert!(pt.motor_power_w.is_finite());
                    prop_assert!(pt.thrust_n.is_finite() && pt.thrust_n >= 0.0);
                    prop_assert!(pt.rpm.is_finite() && pt.rpm > 0.0);
                }
                Err(l) => {
                    let expected = matches!(l, Limit::NonPositiveSpeed { .. })
                        || (matches!(l, Limit::OutsideEnvelope { quantity: "altitude_m", .. })
                            && !(-500.0..=11_000.0).contains(&h));
                    prop_assert!(expected, "unexpected limit {:?}", l);
                }
            }
        }
    }
}
