//! The hybrid system of Section 3 as a discrete-time model (eqs. 22, 25, 28, 32, 33 and the
//! forward Euler scheme of Section 3.2).
//!
//! State `x = (SOC, M_FR [g], P_FC [W])`, control `u in {-1, 0, +1}`, operating variables
//! `w = (P_M [W], gamma [deg])`. One step of `Delta t` from `t_n`:
//!
//! * `P_B = P_M - P_FC` (22); the battery current from (23), `SOC' = SOC - I_B / C_B Delta t`
//!   (28);
//! * the stack current from (20) at `gamma(t_n)`, `M_FR' = M_FR + dm/dt Delta t` (32);
//! * `P_FC' = P_FC + u 0.05 P_FC,max(gamma(t_n))` (25), the step taken at the current angle.
//!
//! A battery demand that cannot be met (negative discriminant of (23) or `I_B > I_B,max`) ends
//! the flight in that step, as does a fuel cell load outside `[0, P_FC,max(gamma)]`
//! (paper-notes). The admissible set (33) is checked on the successor with the next `w`.
//!
//! **Convention.** Such an impossible step is an exit of the step (`Transition::Exit` in the
//! solver), not a point outside `G`: the second in which the demand appears still counts
//! (`V = 1` there, not 0), exactly like a step that leaves `G`. Folding battery feasibility
//! into `G` would make admissibility depend on `P_M` as well as `gamma` and defeat the solver's
//! grouping of disturbances by admissibility; the difference is one second of a flight, and on
//! the default mission (P_M at most 381 W against about 1100 W that the battery can deliver)
//! the limit is never reached.

use crate::components::{Limit, battery, fuel_cell, hydrogen};
use crate::params::SuavParams;
use serde::Serialize;

/// State of the hybrid system.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct State {
    /// Battery state of charge \[-\].
    pub soc: f64,
    /// Hydrogen remaining \[g\].
    pub m_fr_g: f64,
    /// Fuel cell load demand power \[W\].
    pub p_fc_w: f64,
}

/// Operating variables (the Markov disturbance).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Operating {
    /// Motor power demand \[W\].
    pub p_m_w: f64,
    /// Climb angle \[deg\].
    pub gamma_deg: f64,
}

/// Why a trajectory left the admissible set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[non_exhaustive]
pub enum ExitCause {
    /// SOC below `SOC_min`.
    SocLow,
    /// SOC above `SOC_max`.
    SocHigh,
    /// Hydrogen below `M_FR,min`.
    FuelLow,
    /// Hydrogen above `M_FR,max`.
    FuelHigh,
    /// Fuel cell load below 0.
    FcPowerNegative,
    /// Fuel cell load above `P_FC,max(gamma)`.
    FcPowerAboveMax,
    /// The battery cannot deliver the power (negative discriminant of eq. 23).
    BatteryPower,
    /// The battery current would exceed `I_B,max`.
    BatteryCurrent,
    /// A quantity of the step is not a finite number (a NaN or infinite state or demand).
    NonFinite,
}

impl ExitCause {
    /// All causes, in the order of their codes.
    pub const ALL: [ExitCause; 9] = [
        ExitCause::SocLow,
        ExitCause::SocHigh,
        ExitCause::FuelLow,
        ExitCause::FuelHigh,
        ExitCause::FcPowerNegative,
        ExitCause::FcPowerAboveMax,
        ExitCause::BatteryPower,
        ExitCause::BatteryCurrent,
        ExitCause::NonFinite,
    ];

    /// A stable identifier for output files.
    pub fn label(self) -> &'static str {
        match self {
            ExitCause::SocLow => "soc_low",
            ExitCause::SocHigh => "soc_high",
            ExitCause::FuelLow => "fuel_low",
            ExitCause::FuelHigh => "fuel_high",
            ExitCause::FcPowerNegative => "fc_power_negative",
            ExitCause::FcPowerAboveMax => "fc_power_above_max",
            ExitCause::BatteryPower => "battery_power",
            ExitCause::BatteryCurrent => "battery_current",
            ExitCause::NonFinite => "non_finite",
        }
    }

    /// A small integer code (index in [`ExitCause::ALL`]).
    pub fn code(self) -> u16 {
        ExitCause::ALL.iter().position(|&c| c == self).unwrap_or(0) as u16
    }

    /// The cause of a component limit.
    fn of_limit(l: Limit) -> ExitCause {
        match l {
            Limit::BatteryCurrent { .. } => ExitCause::BatteryCurrent,
            Limit::NegativeFuelCellLoad { .. } => ExitCause::FcPowerNegative,
            Limit::FuelCellOverload { .. } => ExitCause::FcPowerAboveMax,
            Limit::BatteryPower { .. } => ExitCause::BatteryPower,
            _ => ExitCause::NonFinite,
        }
    }
}

/// Outputs of one step: the power split at `t_n` (the paper's `y = [S_f, P_B]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepOutputs {
    /// Battery power `P_B = P_M - P_FC` (22) \[W\]; negative while charging.
    pub p_b_w: f64,
    /// Split fraction `S_f = P_B / P_M` (30) \[-\]; 0 when `P_M = 0`.
    pub split_fraction: f64,
    /// Battery current \[A\].
    pub battery_current_a: f64,
    /// Fuel cell stack current \[A\].
    pub stack_current_a: f64,
}

/// The discrete-time hybrid model with its parameters.
#[derive(Debug, Clone)]
pub struct HybridModel {
    /// The parameters (validated).
    pub params: SuavParams,
}

impl HybridModel {
    /// Wraps validated parameters.
    pub fn new(params: SuavParams) -> crate::Result<Self> {
        params.validate()?;
        crate::components::fuel_cell::check_delivers_power(&params.fuel_cell)?;
        Ok(Self { params })
    }

    /// `P_FC,max(gamma)` (eq. 26) \[W\].
    pub fn fc_max_w(&self, gamma_deg: f64) -> f64 {
        fuel_cell::max_load_power_w(&self.params.fuel_cell, gamma_deg)
    }

    /// `Delta P_FC = 0.05 P_FC,max(gamma)` (eq. 25) \[W\].
    pub fn fc_step_w(&self, gamma_deg: f64) -> f64 {
        self.params.limits.fc_power_step_fraction * self.fc_max_w(gamma_deg)
    }

    /// Whether `(x, w)` lies in the admissible set `G` (eq. 33), or the first bound violated.
    pub fn check_admissible(&self, x: &State, gamma_deg: f64) -> Result<(), ExitCause> {
        self.check_admissible_below(x, self.fc_max_w(gamma_deg))
    }

    /// [`HybridModel::check_admissible`] with `P_FC,max(gamma)` given (`fc_max_w`), for
    /// callers that have it at hand.
    pub fn check_admissible_below(&self, x: &State, fc_max_w: f64) -> Result<(), ExitCause> {
        let l = &self.params.limits;
        if !(x.soc.is_finite() && x.m_fr_g.is_finite() && x.p_fc_w.is_finite()) {
            return Err(ExitCause::NonFinite);
        }
        if x.soc < l.soc_min {
            return Err(ExitCause::SocLow);
        }
        if x.soc > l.soc_max {
            return Err(ExitCause::SocHigh);
        }
        if x.m_fr_g < l.fuel_min_g {
            return Err(ExitCause::FuelLow);
        }
        if x.m_fr_g > l.fuel_max_g {
            return Err(ExitCause::FuelHigh);
        }
        if x.p_fc_w < 0.0 {
            return Err(ExitCause::FcPowerNegative);
        }
        if x.p_fc_w > fc_max_w {
            return Err(ExitCause::FcPowerAboveMax);
        }
        Ok(())
    }

    /// The power split at state `x` under `w` (eqs. 20, 22, 23, 30), or the limit that the
    /// demand hits.
    pub fn outputs(&self, x: &State, w: &Operating) -> Result<StepOutputs, ExitCause> {
        let p = &self.params;
        let stack = fuel_cell::stack_current_a(&p.fuel_cell, x.p_fc_w, w.gamma_deg)
            .map_err(ExitCause::of_limit)?;
        let p_b = w.p_m_w - x.p_fc_w;
        let i_b = battery::current_a(&p.battery, x.soc, p_b).map_err(ExitCause::of_limit)?;
        Ok(StepOutputs {
            p_b_w: p_b,
            split_fraction: if w.p_m_w != 0.0 { p_b / w.p_m_w } else { 0.0 },
            battery_current_a: i_b,
            stack_current_a: stack,
        })
    }

    /// One forward Euler step of `Delta t` with control `u` (-1, 0 or +1) under `w`: the
    /// successor state, or why the step cannot be flown. The successor's admissibility under
    /// the next `w` is not checked here (see [`HybridModel::check_admissible`]).
    pub fn step(&self, x: &State, u: i8, w: &Operating) -> Result<(State, StepOutputs), ExitCause> {
        let p = &self.params;
        let dt = p.limits.time_step_s;
        let out = self.outputs(x, w)?;
        let next = State {
            soc: x.soc + battery::soc_rate_per_s(&p.battery, out.battery_current_a) * dt,
            m_fr_g: x.m_fr_g + hydrogen::fuel_rate_gps(&p.fuel_cell, out.stack_current_a) * dt,
            p_fc_w: x.p_fc_w + f64::from(u) * self.fc_step_w(w.gamma_deg),
        };
        Ok((next, out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn model() -> HybridModel {
        HybridModel::new(SuavParams::default()).unwrap()
    }

    #[test]
    fn scenario_two_as_printed_exits_in_the_first_second() {
        // paper-notes: SOC_0 = SOC_min with P_FC,0 = 0 leaves G at t = 1 s whatever u.
        let m = model();
        let x = State {
            soc: 0.2,
            m_fr_g: 6.0,
            p_fc_w: 0.0,
        };
        let w = Operating {
            p_m_w: 60.0,
            gamma_deg: 0.0,
        };
        for u in [-1, 0, 1] {
            let (next, _) = m.step(&x, u, &w).unwrap();
            assert_eq!(m.check_admissible(&next, 0.0), Err(ExitCause::SocLow));
        }
    }

    #[test]
    fn rate_limit_and_fuel_use() {
        let m = model();
        let x = State {
            soc: 0.5,
            m_fr_g: 6.0,
            p_fc_w: 100.0,
        };
        let w = Operating {
            p_m_w: 100.0,
            gamma_deg: 20.0,
        };
        let (next, out) = m.step(&x, 1, &w).unwrap();
        assert_relative_eq!(
            next.p_fc_w - x.p_fc_w,
            0.05 * m.fc_max_w(20.0),
            epsilon = 1e-12
        );
        assert!(next.m_fr_g < x.m_fr_g);
        assert_relative_eq!(out.p_b_w, 0.0, epsilon = 1e-12);
        // The battery is idle: SOC unchanged.
        assert_relative_eq!(next.soc, x.soc, epsilon = 1e-15);
    }

    proptest! {
        /// Power balance P_M = P_B + P_FC (22), and charging raises SOC.
        #[test]
        fn power_balance(soc in 0.2f64..0.8, pfc in 0.0f64..300.0, pm in 0.0f64..600.0,
                         g in -20.0f64..20.0) {
            let m = model();
            let x = State { soc, m_fr_g: 5.0, p_fc_w: pfc };
            let w = Operating { p_m_w: pm, gamma_deg: g };
            if let Ok((next, out)) = m.step(&x, 0, &w) {
                prop_assert!((out.p_b_w + x.p_fc_w - w.p_m_w).abs() < 1e-9);
                prop_assert!((next.soc - soc) * out.p_b_w <= 0.0);
                prop_assert!(next.soc.is_finite() && next.m_fr_g.is_finite());
            }
        }
    }
}
