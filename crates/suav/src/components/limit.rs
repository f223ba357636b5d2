//! The typed result of a demand that the powertrain cannot meet.

use serde::Serialize;

/// A physical limit that a demand hits. A model function returns `Err(Limit)` instead of a NaN
/// or a panic; the control problem treats it as leaving the admissible set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, thiserror::Error)]
#[non_exhaustive]
pub enum Limit {
    /// The airspeed is at or below zero (eqs. 4, 7 and 9 divide by it).
    #[error("airspeed {speed_mps} m/s is not positive")]
    NonPositiveSpeed {
        /// The airspeed \[m/s\].
        speed_mps: f64,
    },
    /// The fuel cell load exceeds the stack's maximum (negative discriminant of eq. 19).
    #[error("fuel cell load {load_w} W exceeds its maximum {max_w} W")]
    FuelCellOverload {
        /// The requested load \[W\].
        load_w: f64,
        /// P_FC,max at this orientation (eq. 26) \[W\].
        max_w: f64,
    },
    /// The fuel cell load is negative (the stack cannot absorb power).
    #[error("fuel cell load {load_w} W is negative")]
    NegativeFuelCellLoad {
        /// The requested load \[W\].
        load_w: f64,
    },
    /// The battery cannot deliver the power at any current (negative discriminant of eq. 23).
    #[error("battery power {power_w} W exceeds the pack's theoretical maximum {max_w} W")]
    BatteryPower {
        /// The requested battery power \[W\].
        power_w: f64,
        /// n_B U_B,OC^2 / (4 R_B,int) at this SOC \[W\].
        max_w: f64,
    },
    /// The battery current needed exceeds the maximum discharge current.
    #[error("battery current {current_a} A exceeds the maximum discharge current {max_a} A")]
    BatteryCurrent {
        /// The current that the demand needs \[A\].
        current_a: f64,
        /// I_B,max \[A\].
        max_a: f64,
    },
    /// An input was not finite.
    #[error("input `{quantity}` is not finite")]
    NonFinite {
        /// Which input.
        quantity: &'static str,
    },
    /// A flight condition outside the models' envelope (see
    /// [`crate::components::powertrain::ENVELOPE`]): the models would return a number that
    /// means nothing.
    #[error("{quantity} = {value} is outside the models' envelope [{min}, {max}]")]
    OutsideEnvelope {
        /// Which input (`altitude_m`, `gamma_deg`, `speed_mps`).
        quantity: &'static str,
        /// Its value.
        value: f64,
        /// The lowest value the models hold for.
        min: f64,
        /// The highest.
        max: f64,
    },
}

impl Limit {
    /// A short stable identifier (`"battery_current"`), for output files.
    pub fn code(&self) -> &'static str {
        match self {
            Limit::NonPositiveSpeed { .. } => "non_positive_speed",
            Limit::FuelCellOverload { .. } => "fuel_cell_overload",
            Limit::NegativeFuelCellLoad { .. } => "negative_fuel_cell_load",
            Limit::BatteryPower { .. } => "battery_power",
            Limit::BatteryCurrent { .. } => "battery_current",
            Limit::NonFinite { .. } => "non_finite",
            Limit::OutsideEnvelope { .. } => "outside_envelope",
        }
    }
}

/// Returns `Err(Limit::NonFinite)` unless `x` is finite.
pub(crate) fn finite(quantity: &'static str, x: f64) -> Result<f64, Limit> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Limit::NonFinite { quantity })
    }
}
