//! Model parameters: Table 3 of the paper and the limits of Section 5.1.
//!
//! Every field carries its unit in its name and defaults to the paper's value. The structure
//! is what the `[params]` part of a configuration file deserializes into; unknown keys are
//! rejected, and [`SuavParams::validate`] rejects physically impossible values, naming the
//! dotted key, the value and the valid range.

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// All parameters of the hybrid sUAV model (Table 3) and of the control problem (Section 5.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct SuavParams {
    /// Airframe and environment (Section 2.1, eqs. 1-5).
    pub airframe: Airframe,
    /// Propeller (Section 2.2, eqs. 6-7).
    pub propeller: Propeller,
    /// Electric motor (Section 2.3, eqs. 8-9).
    pub motor: Motor,
    /// PEM fuel cell stack (Section 2.4, eqs. 10-20, 26, 32).
    pub fuel_cell: FuelCell,
    /// Battery pack (Section 2.5, eqs. 21-24, 28-31).
    pub battery: Battery,
    /// Admissible set and time discretization (Sections 3.1, 3.2, 5.1; eqs. 25, 33).
    pub limits: Limits,
}

/// Airframe and environment parameters (Table 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Airframe {
    /// `m`: mass of the sUAV \[kg\]. Default 1.5 (Table 3).
    pub mass_kg: f64,
    /// `g`: gravitational acceleration \[m/s^2\]. Default 9.81 (Table 3).
    pub gravity_mps2: f64,
    /// `S_ref`: wing area \[m^2\]. Default 0.09 (Table 3).
    pub wing_area_m2: f64,
    /// `C_D0`: drag coefficient at zero angle of attack \[-\]. Default 0.1038 (Table 3).
    pub cd0: f64,
    /// `K`: induced-drag coefficient in `C_D = C_D0 + K C_L^2` (eq. 3) \[-\]. Default 0.0637.
    pub induced_drag_k: f64,
}

impl Default for Airframe {
    fn default() -> Self {
        Self {
            mass_kg: 1.5,
            gravity_mps2: 9.81,
            wing_area_m2: 0.09,
            cd0: 0.1038,
            induced_drag_k: 0.0637,
        }
    }
}

/// Propeller parameters (Table 3, Section 2.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Propeller {
    /// `d_p`: propeller diameter \[m\]. Default 0.24 (Table 3).
    pub diameter_m: f64,
    /// `J`: advance ratio \[-\], relating speed and shaft speed `N = 60 v / (J d_p)`. Default 0.37.
    pub advance_ratio: f64,
    /// Ratio of actual to ideal (actuator-disk) propeller power \[-\]. Default 1.15 (Section 2.2:
    /// "about 15% greater", from the paper's reference \[28\]).
    pub ideal_power_factor: f64,
}

impl Default for Propeller {
    fn default() -> Self {
        Self {
            diameter_m: 0.24,
            advance_ratio: 0.37,
            ideal_power_factor: 1.15,
        }
    }
}

/// Electric motor parameters (Table 3, Section 2.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Motor {
    /// `R_M`: motor resistance \[Ohm\]. Default 0.105 (Table 3).
    pub resistance_ohm: f64,
    /// `I_M,0`: no-load current \[A\]. Default 1.3 (Table 3).
    pub no_load_current_a: f64,
    /// `K_V`: speed constant \[RPM/V\]. Default 1490 (Table 3).
    pub kv_rpm_per_v: f64,
}

impl Default for Motor {
    fn default() -> Self {
        Self {
            resistance_ohm: 0.105,
            no_load_current_a: 1.3,
            kv_rpm_per_v: 1490.0,
        }
    }
}

/// PEM fuel cell parameters (Table 3, Section 2.4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FuelCell {
    /// `n_FC`: number of cells in series \[-\]. Default 12 (Table 3).
    pub n_cells: u32,
    /// `P_0`: bias power of the auxiliaries (eq. 12) \[W\]. Default 5 (Table 3).
    pub bias_power_w: f64,
    /// `kappa_aux`: auxiliary power per unit stack current and cell (eq. 12) \[V\]. Default 0.05.
    pub kappa_aux_v: f64,
    /// `A_FC`: active cell area \[cm^2\]. Default 200 (Table 3).
    pub area_cm2: f64,
    /// `Delta g_f`: molar Gibbs free energy of the reaction \[kJ/mol\]. Default 237.3 (Table 3).
    pub gibbs_kj_per_mol: f64,
    /// `n_e`: electrons transferred per H2 molecule \[-\]. Default 2 (Table 3, printed `n_p`).
    pub n_electrons: u32,
    /// `F`: Faraday constant \[C/mol\]. Default 96485 (Table 3).
    pub faraday_c_per_mol: f64,
    /// `T`: reaction temperature \[K\]. Default 333.15 (Table 3).
    pub temperature_k: f64,
    /// `alpha_FC`: charge transfer coefficient \[-\]. Default 0.5 (Table 3). Listed by the paper
    /// but used by none of its equations; kept for completeness.
    pub charge_transfer_coefficient: f64,
    /// `R`: universal gas constant \[J/(mol K)\]. Default 8.314 (Table 3).
    pub gas_constant_j_per_mol_k: f64,
    /// `R_FC`: ohmic cell resistance (eq. 15, `R~_FC = R_FC A_FC`) \[Ohm\]. Default 0.0024.
    pub ohmic_resistance_ohm: f64,
    /// `d_0`: concentration loss coefficient (eq. 16) \[V\]. Default 3e-5 (Table 3).
    pub conc_d0_v: f64,
    /// `d_1`: concentration loss exponent (eq. 16) \[cm^2/A\]. Default 8 (Table 3).
    pub conc_d1_cm2_per_a: f64,
    /// `k_0`: orientation resistance gain (eq. 18) \[-\]. Default 4 (Table 3).
    pub orientation_k0: f64,
    /// `k_1`: orientation angle factor inside `sin(k_1 |gamma|)`, gamma in degrees (eq. 18)
    /// \[-\]. Default 1 (Table 3).
    pub orientation_k1: f64,
    /// `U_OC`: intercept of the linearized polarization curve (eq. 17) \[V\]. Default 0.85, the
    /// value that reproduces the paper's P_FC,max = 795 W (paper-notes; a least-squares fit of
    /// eq. 13 over 0.1..0.6 A/cm^2 gives 0.8505 V, see
    /// [`crate::components::fuel_cell::fit_linearization`]).
    pub u_oc_v: f64,
    /// `c_0` slope in `c_0 = a T + b` (Section 2.4, after eq. 14) \[V/K\]. Default -5.8e-4.
    pub activation_c0_slope_v_per_k: f64,
    /// `c_0` intercept in `c_0 = a T + b` \[V\]. Default 0.5736.
    pub activation_c0_intercept_v: f64,
    /// `M_h`: molar mass of hydrogen \[g/mol\]. Default 2 (Table 3).
    pub hydrogen_molar_mass_g_per_mol: f64,
}

impl Default for FuelCell {
    fn default() -> Self {
        Self {
            n_cells: 12,
            bias_power_w: 5.0,
            kappa_aux_v: 0.05,
            area_cm2: 200.0,
            gibbs_kj_per_mol: 237.3,
            n_electrons: 2,
            faraday_c_per_mol: 96485.0,
            temperature_k: 333.15,
            charge_transfer_coefficient: 0.5,
            gas_constant_j_per_mol_k: 8.314,
            ohmic_resistance_ohm: 0.0024,
            conc_d0_v: 3e-5,
            conc_d1_cm2_per_a: 8.0,
            orientation_k0: 4.0,
            orientation_k1: 1.0,
            u_oc_v: 0.85,
            activation_c0_slope_v_per_k: -5.8e-4,
            activation_c0_intercept_v: 0.5736,
            hydrogen_molar_mass_g_per_mol: 2.0,
        }
    }
}

/// Battery pack parameters (Table 3, Section 2.5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Battery {
    /// `n_B`: number of cells in series \[-\]. Default 8 (Table 3).
    pub n_cells: u32,
    /// `U_B,min`: cell open-circuit voltage at SOC = 0 (eq. 21) \[V\]. Default 2.5 (Table 3).
    pub ocv_min_v: f64,
    /// `U_B,max`: cell open-circuit voltage at SOC = 1 (eq. 21) \[V\]. Default 4.2 (Table 3).
    pub ocv_max_v: f64,
    /// `R_B,int`: cell internal resistance (eq. 23) \[Ohm\]. Default 0.012 (Table 3).
    pub internal_resistance_ohm: f64,
    /// `C_B`: cell capacity (eq. 24) \[C\]. Default 14400 (Table 3; 4 Ah).
    pub capacity_c: f64,
    /// `I_B,max`: maximum discharge current (Section 2.5) \[A\]. Default 35 (Table 3).
    pub max_current_a: f64,
}

impl Default for Battery {
    fn default() -> Self {
        Self {
            n_cells: 8,
            ocv_min_v: 2.5,
            ocv_max_v: 4.2,
            internal_resistance_ohm: 0.012,
            capacity_c: 14400.0,
            max_current_a: 35.0,
        }
    }
}

/// Admissible set and discretization (Sections 3.1, 3.2 and 5.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// `SOC_min` (eq. 33) \[-\]. Default 0.2 (Section 5.1).
    pub soc_min: f64,
    /// `SOC_max` (eq. 33) \[-\]. Default 0.8 (Section 5.1).
    pub soc_max: f64,
    /// `M_FR,min` (eq. 33) \[g\]. Default 2 (Section 5.1).
    pub fuel_min_g: f64,
    /// `M_FR,max` (eq. 33) \[g\]. Default 9 (Section 5.1).
    pub fuel_max_g: f64,
    /// `Delta t`: time step of the forward Euler discretization \[s\]. Default 1 (Section 5.1).
    pub time_step_s: f64,
    /// `Delta P_FC / P_FC,max(gamma)`: fuel cell power change per control step (eq. 25) \[-\].
    /// Default 0.05 (Section 3.1).
    pub fc_power_step_fraction: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            soc_min: 0.2,
            soc_max: 0.8,
            fuel_min_g: 2.0,
            fuel_max_g: 9.0,
            time_step_s: 1.0,
            fc_power_step_fraction: 0.05,
        }
    }
}

/// The physical range of one floating-point parameter: `min < value <= max` when
/// `min_exclusive`, else `min <= value <= max` (every bound finite, so NaN, infinities and
/// absurd magnitudes such as 1e300 are refused by the key's own name).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamRange {
    /// Dotted configuration key (`params.airframe.mass_kg`).
    pub key: &'static str,
    /// Lowest value (excluded when [`ParamRange::min_exclusive`]).
    pub min: f64,
    /// Whether `min` itself is refused (a quantity something is divided by, or that must be
    /// present for the model to mean anything).
    pub min_exclusive: bool,
    /// Highest value.
    pub max: f64,
    /// Unit, for messages (`kg`; empty for a dimensionless number).
    pub unit: &'static str,
}

impl ParamRange {
    const fn new(
        key: &'static str,
        min: f64,
        min_exclusive: bool,
        max: f64,
        unit: &'static str,
    ) -> Self {
        Self {
            key,
            min,
            min_exclusive,
            max,
            unit,
        }
    }

    /// Whether `value` lies in the range (never for NaN).
    pub fn contains(&self, value: f64) -> bool {
        let above = if self.min_exclusive {
            value > self.min
        } else {
            value >= self.min
        };
        above && value <= self.max
    }

    /// The range as the messages give it: `a number in (0, 1000] kg`.
    pub fn describe(&self) -> String {
        let open = if self.min_exclusive { '(' } else { '[' };
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!(
            "a number in {open}{}, {}]{unit}",
            crate::error::show(self.min),
            crate::error::show(self.max)
        )
    }

    /// Refuses `value` outside the range, naming the key, the value and the range.
    pub fn check(&self, value: f64) -> Result<()> {
        if self.contains(value) {
            Ok(())
        } else {
            Err(invalid(
                self.key,
                crate::error::show(value),
                &self.describe(),
            ))
        }
    }
}

/// The physical ranges of the floating-point parameters, in the order of the file. They are
/// generous (a small UAV's parameters lie well inside them; the physical constants may be
/// changed by an order of magnitude or so), but finite, and strictly positive where the models
/// divide by the parameter: a value outside one is a typing error or a unit mix-up, not an
/// aircraft, and would otherwise surface later as a non-finite motor power.
pub const PARAM_RANGES: [ParamRange; 37] = [
    ParamRange::new("params.airframe.mass_kg", 0.0, true, 1000.0, "kg"),
    ParamRange::new("params.airframe.gravity_mps2", 0.1, false, 100.0, "m/s^2"),
    ParamRange::new("params.airframe.wing_area_m2", 0.0, true, 1000.0, "m^2"),
    ParamRange::new("params.airframe.cd0", 0.0, false, 10.0, ""),
    ParamRange::new("params.airframe.induced_drag_k", 0.0, false, 10.0, ""),
    ParamRange::new("params.propeller.diameter_m", 0.0, true, 10.0, "m"),
    ParamRange::new("params.propeller.advance_ratio", 0.0, true, 10.0, ""),
    ParamRange::new("params.propeller.ideal_power_factor", 1.0, false, 10.0, ""),
    ParamRange::new("params.motor.resistance_ohm", 0.0, false, 100.0, "Ohm"),
    ParamRange::new("params.motor.no_load_current_a", 0.0, false, 1000.0, "A"),
    ParamRange::new("params.motor.kv_rpm_per_v", 0.0, true, 100_000.0, "RPM/V"),
    ParamRange::new("params.fuel_cell.bias_power_w", 0.0, false, 100_000.0, "W"),
    ParamRange::new("params.fuel_cell.kappa_aux_v", 0.0, false, 10.0, "V"),
    ParamRange::new("params.fuel_cell.area_cm2", 0.0, true, 100_000.0, "cm^2"),
    ParamRange::new(
        "params.fuel_cell.gibbs_kj_per_mol",
        0.0,
        true,
        10_000.0,
        "kJ/mol",
    ),
    ParamRange::new(
        "params.fuel_cell.faraday_c_per_mol",
        0.0,
        true,
        1e6,
        "C/mol",
    ),
    ParamRange::new("params.fuel_cell.temperature_k", 0.0, true, 1000.0, "K"),
    ParamRange::new(
        "params.fuel_cell.charge_transfer_coefficient",
        0.0,
        false,
        1.0,
        "",
    ),
    ParamRange::new(
        "params.fuel_cell.gas_constant_j_per_mol_k",
        0.0,
        true,
        100.0,
        "J/(mol K)",
    ),
    ParamRange::new(
        "params.fuel_cell.ohmic_resistance_ohm",
        0.0,
        true,
        10.0,
        "Ohm",
    ),
    ParamRange::new("params.fuel_cell.conc_d0_v", 0.0, false, 10.0, "V"),
    ParamRange::new(
        "params.fuel_cell.conc_d1_cm2_per_a",
        0.0,
        false,
        1000.0,
        "cm^2/A",
    ),
    ParamRange::new("params.fuel_cell.orientation_k0", 0.0, false, 100.0, ""),
    ParamRange::new("params.fuel_cell.orientation_k1", 0.0, false, 100.0, ""),
    ParamRange::new("params.fuel_cell.u_oc_v", 0.0, true, 10.0, "V"),
    ParamRange::new(
        "params.fuel_cell.activation_c0_slope_v_per_k",
        -1.0,
        false,
        1.0,
        "V/K",
    ),
    ParamRange::new(
        "params.fuel_cell.activation_c0_intercept_v",
        -100.0,
        false,
        100.0,
        "V",
    ),
    ParamRange::new(
        "params.fuel_cell.hydrogen_molar_mass_g_per_mol",
        0.0,
        true,
        100.0,
        "g/mol",
    ),
    ParamRange::new("params.battery.ocv_min_v", 0.0, true, 10.0, "V"),
    ParamRange::new("params.battery.ocv_max_v", 0.0, true, 10.0, "V"),
    ParamRange::new(
        "params.battery.internal_resistance_ohm",
        0.0,
        true,
        10.0,
        "Ohm",
    ),
    ParamRange::new("params.battery.capacity_c", 0.0, true, 1e9, "C"),
    ParamRange::new("params.battery.max_current_a", 0.0, true, 100_000.0, "A"),
    ParamRange::new("params.limits.soc_min", 0.0, false, 1.0, ""),
    ParamRange::new("params.limits.soc_max", 0.0, false, 1.0, ""),
    ParamRange::new("params.limits.fuel_min_g", 0.0, false, 1e6, "g"),
    ParamRange::new("params.limits.fuel_max_g", 0.0, true, 1e6, "g"),
];

/// The ranges of the counts, `(key, min, max)`.
pub const COUNT_RANGES: [(&str, u32, u32); 3] = [
    ("params.fuel_cell.n_cells", 1, 1000),
    ("params.fuel_cell.n_electrons", 1, 8),
    ("params.battery.n_cells", 1, 1000),
];

/// The range of `params.limits.time_step_s` \[s\] (the same as `mission.time_step_s`'s) and
/// of `params.limits.fc_power_step_fraction` \[-\].
const STEP_RANGES: [ParamRange; 2] = [
    ParamRange::new("params.limits.time_step_s", 1e-3, false, 60.0, "s"),
    ParamRange::new("params.limits.fc_power_step_fraction", 1e-6, false, 1.0, ""),
];

/// Builds an [`Error::InvalidParameter`].
fn invalid(name: &str, value: impl std::fmt::Display, expected: &str) -> Error {
    Error::InvalidParameter {
        name: name.to_string(),
        value: value.to_string(),
        expected: expected.to_string(),
    }
}

impl SuavParams {
    /// Every floating-point parameter with its dotted key, in the order of [`PARAM_RANGES`]
    /// followed by the two step settings.
    pub fn float_values(&self) -> [(&'static str, f64); 39] {
        let (a, p, m, f, b, l) = (
            &self.airframe,
            &self.propeller,
            &self.motor,
            &self.fuel_cell,
            &self.battery,
            &self.limits,
        );
        let values = [
            a.mass_kg,
            a.gravity_mps2,
            a.wing_area_m2,
            a.cd0,
            a.induced_drag_k,
            p.diameter_m,
            p.advance_ratio,
            p.ideal_power_factor,
            m.resistance_ohm,
            m.no_load_current_a,
            m.kv_rpm_per_v,
            f.bias_power_w,
            f.kappa_aux_v,
            f.area_cm2,
            f.gibbs_kj_per_mol,
            f.faraday_c_per_mol,
            f.temperature_k,
            f.charge_transfer_coefficient,
            f.gas_constant_j_per_mol_k,
            f.ohmic_resistance_ohm,
            f.conc_d0_v,
            f.conc_d1_cm2_per_a,
            f.orientation_k0,
            f.orientation_k1,
            f.u_oc_v,
            f.activation_c0_slope_v_per_k,
            f.activation_c0_intercept_v,
            f.hydrogen_molar_mass_g_per_mol,
            b.ocv_min_v,
            b.ocv_max_v,
            b.internal_resistance_ohm,
            b.capacity_c,
            b.max_current_a,
            l.soc_min,
            l.soc_max,
            l.fuel_min_g,
            l.fuel_max_g,
            l.time_step_s,
            l.fc_power_step_fraction,
        ];
        let mut out = [("", 0.0); 39];
        for (k, (r, v)) in PARAM_RANGES
            .iter()
            .chain(&STEP_RANGES)
            .zip(values)
            .enumerate()
        {
            out[k] = (r.key, v);
        }
        out
    }

    /// Checks every value for physical sense; the error names the dotted configuration key
    /// (`params.battery.n_cells`), the value and the valid range ([`PARAM_RANGES`],
    /// [`COUNT_RANGES`]), then the relations between keys (`ocv_max_v > ocv_min_v`,
    /// `soc_max > soc_min`, `fuel_max_g > fuel_min_g`, `u_oc_v > kappa_aux_v`) and that the
    /// fuel cell can deliver power at all (`P_FC,max(0) > 0`, eq. 26).
    pub fn validate(&self) -> Result<()> {
        for (r, (_, v)) in PARAM_RANGES
            .iter()
            .chain(&STEP_RANGES)
            .zip(self.float_values())
        {
            r.check(v)?;
        }
        let counts = [
            self.fuel_cell.n_cells,
            self.fuel_cell.n_electrons,
            self.battery.n_cells,
        ];
        for ((key, lo, hi), v) in COUNT_RANGES.iter().zip(counts) {
            if !(*lo..=*hi).contains(&v) {
                return Err(invalid(key, v, &format!("an integer in {lo}..={hi}")));
            }
        }

        let (f, b, l) = (&self.fuel_cell, &self.battery, &self.limits);
        // (key, value, the key it must exceed, its value, why)
        for (key, value, other, below, why) in [
            (
                "params.fuel_cell.u_oc_v",
                f.u_oc_v,
                "kappa_aux_v",
                f.kappa_aux_v,
                " (otherwise the stack delivers no power)",
            ),
            (
                "params.battery.ocv_max_v",
                b.ocv_max_v,
                "ocv_min_v",
                b.ocv_min_v,
                "",
            ),
            ("params.limits.soc_max", l.soc_max, "soc_min", l.soc_min, ""),
            (
                "params.limits.fuel_max_g",
                l.fuel_max_g,
                "fuel_min_g",
                l.fuel_min_g,
                "",
            ),
        ] {
            if value <= below {
                return Err(invalid(
                    key,
                    crate::error::show(value),
                    &format!("a number > {other} = {}{why}", crate::error::show(below)),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        SuavParams::default().validate().unwrap();
    }

    #[test]
    fn rejects_impossible_values_by_key() {
        let mut p = SuavParams::default();
        p.airframe.mass_kg = -1.0;
        let msg = p.validate().unwrap_err().to_string();
        assert!(
            msg.contains("params.airframe.mass_kg") && msg.contains("-1"),
            "{msg}"
        );

        let mut p = SuavParams::default();
        p.battery.n_cells = 0;
        let msg = p.validate().unwrap_err().to_string();
        assert!(msg.contains("params.battery.n_cells"), "{msg}");

        let mut p = SuavParams::default();
        p.limits.soc_min = 0.9;
        let msg = p.validate().unwrap_err().to_string();
        assert!(msg.contains("params.limits.soc_max"), "{msg}");

        let mut p = SuavParams::default();
        p.fuel_cell.temperature_k = f64::NAN;
        assert!(p.validate().is_err());
    }
}
