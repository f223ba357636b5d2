//! The closed loop flown by the exported table instead of the in-memory lookahead, on the same
//! disturbance sequences: run `r` draws its sequence as run `r` of
//! [`crate::experiment::closed_loop`] does ([`sdcoc::montecarlo::disturbance_sequence`]), and
//! both controllers fly it through [`sdcoc::montecarlo::run_sequence`] (the one loop of the
//! simulator). So the difference of exit times is the cost of the export, not sampling noise.
//!
//! **Sensor noise.** Onboard, the cell is chosen from the *measured* motor power and climb
//! angle. The model's operating point of the current disturbance state (its representative
//! `(P_M, gamma)`) plus independent Gaussian noise of standard deviations `sigma_p_m_w` and
//! `sigma_gamma_deg` per step (its own ChaCha stream per run, seed `noise_seed`) is what the
//! exported controller sees; it maps it to a cell through the export's hysteresis
//! ([`sdcoc_onboard::CellFilter`]). The physics use the true disturbance state. The state
//! measurements get Gaussian noise too, of standard deviations `sigma_soc` and `sigma_m_fr_g`
//! on `SOC` and the hydrogen mass (`P_FC` is the controller's own command, known exactly);
//! the state is then rounded to `f32`. On an error return (a measured state outside `G`) the
//! controller holds (`u = 0`), the documented fallback.
//!
//! Both export modes fly ([`Exported`]): the table and the lookahead.

use super::PolicyExport;
use super::lookahead::LookaheadExport;
use crate::problem::SuavProblem;
use crate::settings::{SimulationConfig, bad};
use crate::{Error, Result};
use rand::RngExt;
use rayon::prelude::*;
use sdcoc::Problem;
use sdcoc::Solution;
use sdcoc::montecarlo::{InitialDisturbance, disturbance_sequence, run_rng, run_sequence};
use sdcoc::policy::Policy;
use sdcoc_onboard::CellFilter;
use serde::Serialize;

/// The noise on the measured operating variables.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SensorNoise {
    /// Standard deviation of the measured motor power \[W\].
    pub sigma_p_m_w: f64,
    /// Standard deviation of the measured climb angle \[deg\].
    pub sigma_gamma_deg: f64,
    /// Standard deviation of the measured state of charge \[-\].
    pub sigma_soc: f64,
    /// Standard deviation of the measured hydrogen mass \[g\].
    pub sigma_m_fr_g: f64,
    /// Seed of the noise streams (stream `r` for run `r`).
    pub noise_seed: u64,
}

/// An exported controller, of either mode.
#[derive(Debug, Clone, Copy)]
pub enum Exported<'a> {
    /// The table mode.
    Table(&'a PolicyExport),
    /// The lookahead mode.
    Lookahead(&'a LookaheadExport),
}

impl Exported<'_> {
    /// The number of disturbance states.
    pub fn n_w(&self) -> usize {
        match self {
            Self::Table(e) => e.w_cell.len(),
            Self::Lookahead(e) => e.w_cell.len(),
        }
    }

    /// The hysteresis margins.
    pub fn margin(&self) -> &[f32] {
        match self {
            Self::Table(e) => &e.margin,
            Self::Lookahead(e) => &e.cells.margin,
        }
    }
}

impl SensorNoise {
    /// No noise.
    pub const NONE: Self = Self {
        sigma_p_m_w: 0.0,
        sigma_gamma_deg: 0.0,
        sigma_soc: 0.0,
        sigma_m_fr_g: 0.0,
        noise_seed: 0,
    };
}

/// An exported evaluator as a [`sdcoc::montecarlo::Controller`], for
/// [`crate::experiment::closed_loop_with`] (`suav simulate --policy table|lookahead`): it
/// reads the true disturbance state (no cell mapping, no noise) and the state rounded to
/// `f32`; on an error return it holds (`u = 0`, the documented fallback).
pub struct ExportedController<'a> {
    table: Option<sdcoc_onboard::Table<'a>>,
    look: Option<sdcoc_onboard::Lookahead<'a, sdcoc_onboard::uav::HybridUav<'a>>>,
    neutral: usize,
}

impl<'a> ExportedController<'a> {
    /// The controller of a table view.
    pub fn table(view: &'a super::TableView<'a>) -> Self {
        let t = view.table();
        Self {
            neutral: usize::from(t.neutral),
            table: Some(t),
            look: None,
        }
    }

    /// The controller of a lookahead view.
    pub fn lookahead(view: &'a super::lookahead::LookaheadView<'a>) -> Self {
        let l = view.lookahead();
        Self {
            neutral: usize::from(l.neutral),
            table: None,
            look: Some(l),
        }
    }
}

impl sdcoc::montecarlo::Controller for ExportedController<'_> {
    fn control(&self, x: &[f64], w: usize, _t: usize) -> usize {
        let xf = [x[0] as f32, x[1] as f32, x[2] as f32];
        let u = match (&self.table, &self.look) {
            (Some(t), _) => t.control(&xf, w),
            (None, Some(l)) => l.control(&xf, w),
            (None, None) => Err(sdcoc_onboard::Error::BadTable),
        };
        u.map_or(self.neutral, usize::from)
    }
}

/// The exit times of both controllers on the same sequences.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SameSequences {
    /// Each run's exit time flown by the in-memory policy \[s\].
    pub in_memory_s: Vec<f64>,
    /// Each run's exit time flown by the exported table \[s\].
    pub exported_s: Vec<f64>,
    /// Mean of `in_memory_s` \[s\].
    pub in_memory_mean_s: f64,
    /// Mean of `exported_s` \[s\].
    pub exported_mean_s: f64,
    /// `exported_mean_s / in_memory_mean_s - 1`.
    pub relative_loss: f64,
    /// Steps at which the exported controller's control differed from the in-memory
    /// policy's at the same state, over all runs (the in-memory policy evaluated beside it on
    /// the exported flight, at the true disturbance state).
    pub differing_steps: usize,
    /// Steps flown by the exported controller, over all runs.
    pub steps: usize,
    /// Error returns of the exported evaluator (held at `u = 0`).
    pub error_returns: usize,
}

/// Flies `sim.runs` sequences from `x0` (`w_0` drawn from `initial`, over the solver's
/// states) with the in-memory policy of `solution` and with `export`, the latter measuring
/// the operating variables with `noise`.
pub fn same_sequences(
    problem: &SuavProblem,
    solution: &Solution,
    export: Exported<'_>,
    x0: [f64; 3],
    initial: &[f64],
    sim: &SimulationConfig,
    noise: SensorNoise,
) -> Result<SameSequences> {
    sim.check()?;
    for (name, v) in [
        ("sensor noise sigma_p_m_w", noise.sigma_p_m_w),
        ("sensor noise sigma_gamma_deg", noise.sigma_gamma_deg),
        ("sensor noise sigma_soc", noise.sigma_soc),
        ("sensor noise sigma_m_fr_g", noise.sigma_m_fr_g),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(bad(name, v, "a finite number >= 0"));
        }
    }
    let nw = problem.n_disturbances();
    if export.n_w() != nw || initial.len() != nw {
        return Err(bad(
            "export disturbance states",
            export.n_w(),
            &format!("the problem's {nw} (and an initial distribution over them)"),
        ));
    }
    let policy = Policy::from_solution(problem, solution)?;
    let init = InitialDisturbance::Distribution(initial.to_vec());
    let (tv, lv) = match export {
        Exported::Table(e) => (Some(e.view()), None),
        Exported::Lookahead(e) => (None, Some(e.view())),
    };
    let table = tv.as_ref().map(|v| v.table());
    let look = lv.as_ref().map(|v| v.lookahead());
    let margin = export.margin();
    let n_meas = margin.len();
    let dt = problem.model().params.limits.time_step_s;
    let runs: Vec<(usize, usize, usize, usize, usize)> = (0..sim.runs)
        .into_par_iter()
        .map(|r| {
            let seq = disturbance_sequence(
                &solution.chain,
                &init,
                sim.seed,
                r as u64,
                sim.max_steps + 1,
            );
            let (mem, _) = run_sequence(
                problem,
                |x: &[f64], w, _| policy.control(x, w),
                &seq,
                &x0,
                sim.max_steps,
                false,
            );
            let mut filter = CellFilter::new();
            let mut rng = run_rng(noise.noise_seed, r as u64);
            let (mut differ, mut steps, mut errors) = (0, 0, 0);
            let controller = |x: &[f64], w: usize, _t: usize| {
                let o = problem.operating(w);
                let mut gauss = |sigma: f64| {
                    if sigma == 0.0 {
                        return 0.0;
                    }
                    // Box-Muller: one standard normal from two uniforms.
                    let u1: f64 = 1.0 - rng.random::<f64>();
                    let u2: f64 = rng.random();
                    sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
                };
                let pm = o.p_m_w + gauss(noise.sigma_p_m_w);
                let g = o.gamma_deg + gauss(noise.sigma_gamma_deg);
                let meas = [pm as f32, g as f32];
                let soc = x[0] + gauss(noise.sigma_soc);
                let m_fr = x[1] + gauss(noise.sigma_m_fr_g);
                let xf = [soc as f32, m_fr as f32, x[2] as f32];
                let u = match (&table, &look) {
                    (Some(t), _) => filter
                        .update(t, &meas[..n_meas], margin)
                        .and_then(|cw| t.control(&xf, cw)),
                    (None, Some(l)) => filter
                        .update(l, &meas[..n_meas], margin)
                        .and_then(|cw| l.control(&xf, cw)),
                    (None, None) => Err(sdcoc_onboard::Error::BadTable),
                }
                .map(usize::from);
                steps += 1;
                let u = match u {
                    Ok(u) => u,
                    Err(_) => {
                        errors += 1;
                        problem.neutral_control()
                    }
                };
                if u != policy.control(x, w) {
                    differ += 1;
                }
                u
            };
            let (exp, _) = run_sequence(problem, controller, &seq, &x0, sim.max_steps, false);
            (mem.exit_time, exp.exit_time, differ, steps, errors)
        })
        .collect();
    let in_memory_s: Vec<f64> = runs.iter().map(|r| r.0 as f64 * dt).collect();
    let exported_s: Vec<f64> = runs.iter().map(|r| r.1 as f64 * dt).collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let (a, b) = (mean(&in_memory_s), mean(&exported_s));
    if a <= 0.0 {
        return Err(Error::InvalidParameter {
            name: "start state".into(),
            value: format!("{x0:?}"),
            expected: "a start the in-memory policy flies for at least one step".into(),
        });
    }
    Ok(SameSequences {
        in_memory_mean_s: a,
        exported_mean_s: b,
        relative_loss: b / a - 1.0,
        differing_steps: runs.iter().map(|r| r.2).sum(),
        steps: runs.iter().map(|r| r.3).sum(),
        error_returns: runs.iter().map(|r| r.4).sum(),
        in_memory_s,
        exported_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::{ExportOptions, tests::solved};

    #[test]
    fn same_sequences_reproduce_the_closed_loop_and_fly_the_table() {
        let (s, sol) = solved();
        let e = PolicyExport::build(
            &s.problem,
            &sol,
            &s.chain,
            &s.cells,
            &ExportOptions::default(),
        )
        .unwrap();
        let sim = SimulationConfig {
            runs: 6,
            max_steps: 3000,
            ..Default::default()
        };
        let x0 = [0.8, 6.0, 0.0];
        let init = s.initial_distribution();
        let cl = crate::experiment::closed_loop(&s.problem, &sol, x0, &init, &sim, false).unwrap();
        let r = same_sequences(
            &s.problem,
            &sol,
            Exported::Table(&e),
            x0,
            &init,
            &sim,
            SensorNoise::NONE,
        )
        .unwrap();
        // The in-memory flights are the closed loop's, run for run.
        assert_eq!(r.in_memory_s, cl.exit_s);
        let dt = s.problem.model().params.limits.time_step_s;
        assert_eq!(
            r.steps as f64,
            r.exported_s.iter().map(|t| t / dt).sum::<f64>().round()
        );
        assert!(r.exported_mean_s > 0.0);
        let noisy = SensorNoise {
            sigma_p_m_w: 20.0,
            sigma_gamma_deg: 2.0,
            sigma_soc: 0.002,
            sigma_m_fr_g: 0.01,
            noise_seed: 3,
        };
        let fly = |ex: Exported<'_>, n: SensorNoise| {
            same_sequences(&s.problem, &sol, ex, x0, &init, &sim, n).unwrap()
        };
        assert_eq!(
            fly(Exported::Table(&e), noisy),
            fly(Exported::Table(&e), noisy)
        );
        // The lookahead export flies as the in-memory policy (up to its near ties).
        let l = LookaheadExport::build(&s.problem, &sol, &s.chain, &s.cells, None).unwrap();
        let rl = fly(Exported::Lookahead(&l), SensorNoise::NONE);
        assert!(rl.relative_loss.abs() < 0.02, "{}", rl.relative_loss);
        let (n1, n2) = (
            fly(Exported::Lookahead(&l), noisy),
            fly(Exported::Lookahead(&l), noisy),
        );
        assert_eq!(n1, n2);
        assert!(
            same_sequences(
                &s.problem,
                &sol,
                Exported::Table(&e),
                x0,
                &init,
                &sim,
                SensorNoise {
                    sigma_p_m_w: f64::NAN,
                    ..noisy
                }
            )
            .is_err()
        );
    }
}
