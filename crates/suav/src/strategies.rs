//! Rule-based energy management strategies to compare the SDCOC policy with.
//!
//! The paper compares its policy with nothing (its Section 6 lists a comparison as future
//! work); these are the usual baselines of the hybrid-powertrain literature. Every strategy
//! commands the fuel cell through the same actuator as the SDCOC policy: a control
//! `u in {-1, 0, +1}` that moves `P_FC` by one step of `0.05 P_FC,max(gamma)` per second
//! (eq. 25). A strategy picks a target load `P*`, and [`toward`] takes the step that brings
//! `P_FC` nearest to it.
//!
//! Targets are kept within `[0, P_ceiling]`, where `P_ceiling` is the lowest
//! `P_FC,max(gamma)` of the chain's states: the next climb angle is unknown to a causal rule,
//! and a load above the bound of the angle that comes next leaves `G` (eq. 33). The SDCOC
//! policy needs no such margin: it knows the chain.

use crate::hybrid::{HybridModel, Operating, State};
use serde::{Deserialize, Serialize};

/// Settings of the thermostat strategy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ThermostatConfig {
    /// Below this SOC the stack switches to its high load \[-\]. Default 0.3.
    pub soc_low: f64,
    /// Above this SOC the stack switches to its low load \[-\]. Default 0.7.
    pub soc_high: f64,
    /// The high load, as a multiple of the mission's mean motor power \[-\]. Default 1.5.
    pub high_power_fraction: f64,
    /// The low load, as a multiple of the mission's mean motor power \[-\]. Default 0.5.
    pub low_power_fraction: f64,
}

impl Default for ThermostatConfig {
    fn default() -> Self {
        Self {
            soc_low: 0.3,
            soc_high: 0.7,
            high_power_fraction: 1.5,
            low_power_fraction: 0.5,
        }
    }
}

/// Settings of the SOC-tracking proportional strategy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SocTrackingConfig {
    /// The SOC it steers toward \[-\]. Default 0.5.
    pub target_soc: f64,
    /// Proportional gain: watts of fuel cell load per unit of SOC below the target \[W\].
    /// Default 1000 (0.1 of SOC below the target asks for 100 W above the mean).
    pub gain_w: f64,
}

impl Default for SocTrackingConfig {
    fn default() -> Self {
        Self {
            target_soc: 0.5,
            gain_w: 1000.0,
        }
    }
}

/// A rule-based strategy.
#[derive(Debug, Clone, PartialEq)]
pub enum Baseline {
    /// Load following: `P* = P_M`, the stack follows the motor as fast as the rate limit
    /// allows and the battery covers the difference.
    LoadFollowing,
    /// Thermostat (the rule-based strategy of the paper's reference \[11\]): `P*` is `high_w`
    /// once SOC falls below `soc_low`, `low_w` once it rises above `soc_high`, unchanged in
    /// between (a hysteresis). It starts on `high_w` if `SOC_0` is below the midpoint of the
    /// two thresholds.
    Thermostat {
        /// Lower SOC threshold \[-\].
        soc_low: f64,
        /// Upper SOC threshold \[-\].
        soc_high: f64,
        /// Load in the low state \[W\].
        low_w: f64,
        /// Load in the high state \[W\].
        high_w: f64,
    },
    /// Constant power: `P* = p_w` (the mission's mean motor power).
    ConstantPower {
        /// The load \[W\].
        p_w: f64,
    },
    /// SOC tracking: `P* = feedforward_w + gain_w (target_soc - SOC)`.
    SocTracking {
        /// Target SOC \[-\].
        target_soc: f64,
        /// Gain \[W per unit SOC\].
        gain_w: f64,
        /// Feed-forward load, the mission's mean motor power \[W\].
        feedforward_w: f64,
    },
}

impl Baseline {
    /// The four baselines of a mission with mean motor power `mean_motor_power_w`.
    pub fn all(
        mean_motor_power_w: f64,
        thermostat: &ThermostatConfig,
        soc_tracking: &SocTrackingConfig,
    ) -> Vec<Baseline> {
        vec![
            Baseline::LoadFollowing,
            Baseline::Thermostat {
                soc_low: thermostat.soc_low,
                soc_high: thermostat.soc_high,
                low_w: thermostat.low_power_fraction * mean_motor_power_w,
                high_w: thermostat.high_power_fraction * mean_motor_power_w,
            },
            Baseline::ConstantPower {
                p_w: mean_motor_power_w,
            },
            Baseline::SocTracking {
                target_soc: soc_tracking.target_soc,
                gain_w: soc_tracking.gain_w,
                feedforward_w: mean_motor_power_w,
            },
        ]
    }

    /// The strategy's identifier in output files.
    pub fn name(&self) -> &'static str {
        match self {
            Baseline::LoadFollowing => "load_following",
            Baseline::Thermostat { .. } => "thermostat",
            Baseline::ConstantPower { .. } => "constant_power",
            Baseline::SocTracking { .. } => "soc_tracking",
        }
    }

    /// A controller for one run, with its own memory (the thermostat's state): control
    /// indices `0, 1, 2` for `u = -1, 0, +1` from `(x, w index, t)`, `operating[w]` giving
    /// `w`'s `(P_M, gamma)`.
    pub fn controller<'a>(
        &'a self,
        model: &'a HybridModel,
        operating: &'a [Operating],
        ceiling_w: f64,
    ) -> impl FnMut(&[f64], usize, usize) -> usize + 'a {
        let mut high: Option<bool> = None;
        move |x: &[f64], w: usize, _t: usize| {
            let s = State {
                soc: x[0],
                m_fr_g: x[1],
                p_fc_w: x[2],
            };
            let op = operating[w];
            let target = match self {
                Baseline::LoadFollowing => op.p_m_w,
                Baseline::Thermostat {
                    soc_low,
                    soc_high,
                    low_w,
                    high_w,
                } => {
                    let on = high.get_or_insert(s.soc < 0.5 * (soc_low + soc_high));
                    if s.soc < *soc_low {
                        *on = true;
                    } else if s.soc > *soc_high {
                        *on = false;
                    }
                    if *on { *high_w } else { *low_w }
                }
                Baseline::ConstantPower { p_w } => *p_w,
                Baseline::SocTracking {
                    target_soc,
                    gain_w,
                    feedforward_w,
                } => feedforward_w + gain_w * (target_soc - s.soc),
            };
            toward(model, s.p_fc_w, target, op.gamma_deg, ceiling_w)
        }
    }
}

/// The control index (`0, 1, 2` for `u = -1, 0, +1`) whose step of `0.05 P_FC,max(gamma)`
/// (eq. 25) brings the load `p_fc_w` nearest to `target_w`, never below 0 and never above
/// `min(ceiling_w, P_FC,max(gamma))`; ties go to `u = 0`.
pub fn toward(
    model: &HybridModel,
    p_fc_w: f64,
    target_w: f64,
    gamma_deg: f64,
    ceiling_w: f64,
) -> usize {
    let step = model.fc_step_w(gamma_deg);
    let max = model.fc_max_w(gamma_deg).min(ceiling_w);
    let mut best = (1usize, (p_fc_w - target_w).abs());
    for (u, next) in [(0usize, p_fc_w - step), (2, p_fc_w + step)] {
        let d = (next - target_w).abs();
        if (0.0..=max).contains(&next) && d < best.1 {
            best = (u, d);
        }
    }
    best.0
}

/// The lowest `P_FC,max(gamma)` over the operating points \[W\]: the load a causal rule can
/// hold whatever climb angle comes next.
pub fn ceiling_w(model: &HybridModel, operating: &[Operating]) -> f64 {
    operating
        .iter()
        .map(|o| model.fc_max_w(o.gamma_deg))
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::SuavParams;

    fn model() -> HybridModel {
        HybridModel::new(SuavParams::default()).unwrap()
    }

    #[test]
    fn toward_steps_to_the_nearest_load_within_bounds() {
        let m = model();
        let step = m.fc_step_w(0.0); // 39.75 W
        assert_eq!(toward(&m, 0.0, 100.0, 0.0, 795.0), 2);
        assert_eq!(toward(&m, 100.0, 100.0 + 0.4 * step, 0.0, 795.0), 1);
        assert_eq!(toward(&m, 100.0, 100.0 - 0.6 * step, 0.0, 795.0), 0);
        // Never below 0 nor above P_FC,max(gamma) or the ceiling.
        assert_eq!(toward(&m, 10.0, 0.0, 0.0, 795.0), 1);
        let max = m.fc_max_w(15.0);
        assert_eq!(toward(&m, max - 1.0, 1e4, 15.0, 795.0), 1);
        assert_eq!(toward(&m, 200.0, 1e4, 0.0, 220.0), 1);
    }

    #[test]
    fn thermostat_has_hysteresis() {
        let m = model();
        let ops = [Operating {
            p_m_w: 100.0,
            gamma_deg: 0.0,
        }];
        let t = Baseline::Thermostat {
            soc_low: 0.3,
            soc_high: 0.7,
            low_w: 0.0,
            high_w: 400.0,
        };
        let mut c = t.controller(&m, &ops, 795.0);
        // Starts high below the midpoint, and stays high up to soc_high.
        assert_eq!(c(&[0.45, 5.0, 200.0], 0, 0), 2);
        assert_eq!(c(&[0.65, 5.0, 200.0], 0, 1), 2);
        // Above soc_high it switches low, and stays low down to soc_low.
        assert_eq!(c(&[0.71, 5.0, 200.0], 0, 2), 0);
        assert_eq!(c(&[0.35, 5.0, 200.0], 0, 3), 0);
        assert_eq!(c(&[0.29, 5.0, 200.0], 0, 4), 2);
        // A fresh controller has its own memory.
        let mut d = t.controller(&m, &ops, 795.0);
        assert_eq!(d(&[0.65, 5.0, 200.0], 0, 0), 0);
    }

    #[test]
    fn targets_of_the_other_rules() {
        let m = model();
        let ops = [Operating {
            p_m_w: 300.0,
            gamma_deg: 0.0,
        }];
        let all = Baseline::all(
            100.0,
            &ThermostatConfig::default(),
            &SocTrackingConfig::default(),
        );
        let names: Vec<_> = all.iter().map(Baseline::name).collect();
        assert_eq!(
            names,
            [
                "load_following",
                "thermostat",
                "constant_power",
                "soc_tracking"
            ]
        );
        // Load following climbs toward 300 W; constant power (100 W) steps down from 200 W;
        // SOC tracking at SOC 0.8 asks for 100 - 300 < 0, clipped to 0: down.
        let mut lf = all[0].controller(&m, &ops, 795.0);
        assert_eq!(lf(&[0.5, 5.0, 200.0], 0, 0), 2);
        let mut cp = all[2].controller(&m, &ops, 795.0);
        assert_eq!(cp(&[0.5, 5.0, 200.0], 0, 0), 0);
        let mut st = all[3].controller(&m, &ops, 795.0);
        assert_eq!(st(&[0.8, 5.0, 200.0], 0, 0), 0);
        // The ceiling caps load following below P_M.
        let mut capped = all[0].controller(&m, &ops, 220.0);
        assert_eq!(capped(&[0.5, 5.0, 200.0], 0, 0), 1);
        assert!(
            (ceiling_w(
                &m,
                &[
                    ops[0],
                    Operating {
                        p_m_w: 0.0,
                        gamma_deg: 20.0
                    }
                ]
            ) - m.fc_max_w(20.0))
            .abs()
                < 1e-9
        );
    }
}
