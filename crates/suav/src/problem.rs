//! The endurance problem of Sections 3-4 as an [`sdcoc::Problem`].
//!
//! State `x = (SOC, M_FR [g], P_FC [W])` (in that order), controls `0, 1, 2` meaning
//! `u = -1, 0, +1` (eq. 25; the neutral control is `u = 0`), disturbance states the cells of
//! the operating-variable chain, each standing for its representative `(P_M, gamma)`. A step
//! that the battery or the fuel cell cannot fly is an exit; admissibility is the set `G` of
//! eq. (33), whose `P_FC` bound depends on the disturbance's climb angle.

use crate::hybrid::{ExitCause, HybridModel, Operating, State};
use sdcoc::{Dependence, ExitReason, Problem, StepDependencies, Transition};

/// The control values `u` of the control indices `0, 1, 2`.
pub const CONTROLS: [i8; 3] = [-1, 0, 1];

/// The hybrid sUAV as a drift counteraction problem.
#[derive(Debug, Clone)]
pub struct SuavProblem {
    model: HybridModel,
    w: Vec<Operating>,
    keys: Vec<usize>,
    /// `P_FC,max(gamma)` per disturbance (the admissibility bound; computed once, it has a
    /// sine in it and the plans ask for it about 9 M times).
    fc_max: Vec<f64>,
}

impl SuavProblem {
    /// A problem over the disturbance states `w` (the chain's cells, in its order).
    pub fn new(model: HybridModel, w: Vec<Operating>) -> Self {
        // Disturbances with the same P_FC bound have the same admissible set: group them.
        let fc_max: Vec<f64> = w.iter().map(|o| model.fc_max_w(o.gamma_deg)).collect();
        let mut bounds: Vec<u64> = Vec::new();
        let keys = fc_max
            .iter()
            .map(|f| {
                let b = f.to_bits();
                match bounds.iter().position(|&x| x == b) {
                    Some(k) => k,
                    None => {
                        bounds.push(b);
                        bounds.len() - 1
                    }
                }
            })
            .collect();
        Self {
            model,
            w,
            keys,
            fc_max,
        }
    }

    /// The hybrid model.
    pub fn model(&self) -> &HybridModel {
        &self.model
    }

    /// The operating variables of disturbance state `w`.
    pub fn operating(&self, w: usize) -> Operating {
        self.w[w]
    }

    /// All disturbance states' operating variables.
    pub fn operating_points(&self) -> &[Operating] {
        &self.w
    }

    /// The sdcoc exit reason of a cause.
    pub fn reason(cause: ExitCause) -> ExitReason {
        ExitReason::new(cause.code() + 1, cause.label())
    }

    /// `x` as a [`State`].
    pub fn state(x: &[f64]) -> State {
        State {
            soc: x[0],
            m_fr_g: x[1],
            p_fc_w: x[2],
        }
    }
}

impl Problem for SuavProblem {
    fn dim(&self) -> usize {
        3
    }

    fn n_controls(&self) -> usize {
        CONTROLS.len()
    }

    fn neutral_control(&self) -> usize {
        1
    }

    fn n_disturbances(&self) -> usize {
        self.w.len()
    }

    fn step(&self, x: &[f64], u: usize, w: usize, next: &mut [f64]) -> Transition {
        match self.model.step(&Self::state(x), CONTROLS[u], &self.w[w]) {
            Ok((s, _)) => {
                next[0] = s.soc;
                next[1] = s.m_fr_g;
                next[2] = s.p_fc_w;
                Transition::Next
            }
            Err(cause) => Transition::Exit(Self::reason(cause)),
        }
    }

    fn admissible(&self, x: &[f64], w: usize) -> bool {
        self.model
            .check_admissible_below(&Self::state(x), self.fc_max[w])
            .is_ok()
    }

    fn inadmissibility_reason(&self, x: &[f64], w: usize) -> ExitReason {
        match self
            .model
            .check_admissible_below(&Self::state(x), self.fc_max[w])
        {
            Err(cause) => Self::reason(cause),
            Ok(()) => ExitReason::INADMISSIBLE,
        }
    }

    fn admissibility_key(&self, w: usize) -> usize {
        self.keys[w]
    }

    /// [`HybridModel::step`]: the battery current depends on `SOC` and `P_B = P_M - P_FC`,
    /// so `SOC'` on `(SOC, P_FC)`; the stack current on `P_FC` and `gamma`, so `M_FR'` on
    /// `(M_FR, P_FC)`; `P_FC'` on `(P_FC, u)`; an exit (the stack current, then the battery
    /// current, failing) on `(SOC, P_FC)`, never on `M_FR` or `u`. Everything also on `w`.
    fn step_dependencies(&self) -> Option<StepDependencies> {
        Some(StepDependencies {
            successor: vec![
                Dependence::new(&[0, 2], false),
                Dependence::new(&[1, 2], false),
                Dependence::new(&[2], true),
            ],
            exit: Dependence::new(&[0, 2], false),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::SuavParams;

    #[test]
    fn keys_group_equal_bounds() {
        let model = HybridModel::new(SuavParams::default()).unwrap();
        let w = vec![
            Operating {
                p_m_w: 50.0,
                gamma_deg: 0.0,
            },
            Operating {
                p_m_w: 90.0,
                gamma_deg: 0.0,
            },
            Operating {
                p_m_w: 90.0,
                gamma_deg: 5.0,
            },
            Operating {
                p_m_w: 90.0,
                gamma_deg: -5.0,
            },
        ];
        let p = SuavProblem::new(model, w);
        assert_eq!(p.admissibility_key(0), p.admissibility_key(1));
        assert_ne!(p.admissibility_key(1), p.admissibility_key(2));
        assert_eq!(p.admissibility_key(2), p.admissibility_key(3));
        let x = [0.5, 5.0, 700.0]; // above P_FC,max(5 deg) = 588 W
        assert!(p.admissible(&x, 0) && !p.admissible(&x, 2));
        assert_eq!(p.inadmissibility_reason(&x, 2).label, "fc_power_above_max");
    }

    proptest::proptest! {
        /// The cached bound gives the model's admissibility and reason.
        #[test]
        fn admissible_is_the_models(soc in 0.1f64..0.9, m in 1.0f64..10.0, pfc in -50.0f64..900.0,
                                    g in -30.0f64..30.0) {
            let model = HybridModel::new(SuavParams::default()).unwrap();
            let w = vec![Operating { p_m_w: 100.0, gamma_deg: g }, Operating { p_m_w: 50.0, gamma_deg: 0.0 }];
            let p = SuavProblem::new(model.clone(), w.clone());
            let x = [soc, m, pfc];
            for (i, o) in w.iter().enumerate() {
                let want = model.check_admissible(&SuavProblem::state(&x), o.gamma_deg);
                proptest::prop_assert_eq!(p.admissible(&x, i), want.is_ok());
                if let Err(c) = want {
                    proptest::prop_assert_eq!(p.inadmissibility_reason(&x, i), SuavProblem::reason(c));
                }
            }
        }
    }

    fn same_bits(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    /// The declared step dependencies are true on the paper's grid (every node, control and
    /// disturbance of the default mission), and the plans built from them are the ones built
    /// from `step`: the same sweeps to the bit, stored or separable stencils, and the same
    /// Gauss-Seidel passes.
    #[test]
    fn step_dependencies_hold_on_the_paper_grid() {
        use sdcoc::solver::separable::{Redeclared, SuccessorTable, check_step_dependencies};
        use sdcoc::solver::{FastBellman, GaussSeidelPlan, Stencils};
        let setup = crate::experiment::Setup::build(&crate::Config::default()).unwrap();
        let (p, g, c) = (&setup.problem, &setup.grid, &setup.transitions);
        check_step_dependencies(p, g).unwrap();
        let table = SuccessorTable::for_plan(p, g).unwrap().unwrap();
        let triples = g.n_nodes() * 3 * c.n_states();
        assert!(table.step_calls() * 10 < triples, "{}", table.step_calls());
        let size = g.n_nodes() * c.n_states();
        let v: Vec<f64> = (0..size)
            .map(|s| ((s * 7919) % 1009) as f64 * 0.37)
            .collect();
        let kind = sdcoc::Interpolation::Linear;
        let u = Redeclared::undeclared(p);
        let reference = FastBellman::new(&u, g, c, kind, 0.95).unwrap();
        assert_eq!(reference.stencils(), Stencils::Stored);
        let mut want = vec![0.0; size];
        reference.apply(&v, &mut want).unwrap();
        for st in [Stencils::Stored, Stencils::Separable] {
            let f = FastBellman::with_stencils(p, g, c, kind, 0.95, st).unwrap();
            assert_eq!(f.stencils(), st);
            let mut got = vec![0.0; size];
            f.apply(&v, &mut got).unwrap();
            assert!(same_bits(&got, &want), "{st:?}");
        }
        let a = GaussSeidelPlan::new(p, g, c, kind).unwrap();
        let b = GaussSeidelPlan::new(&u, g, c, kind).unwrap();
        assert_eq!(a.monotone_axes(), b.monotone_axes());
        assert_eq!(a.plan_bytes(), b.plan_bytes());
        let sa = a.solve(0.95, 1e-10, 40, Some(&v), |_, _| {}).unwrap();
        let sb = b.solve(0.95, 1e-10, 40, Some(&v), |_, _| {}).unwrap();
        assert!(same_bits(&sa.value, &sb.value));
        assert!(same_bits(&sa.residuals, &sb.residuals));
    }
}
