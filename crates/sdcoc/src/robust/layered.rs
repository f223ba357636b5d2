//! The robust solve on the layered plan: robust modified policy iteration layer by layer
//! (Kaufman and Schaefer, "Robust modified policy iteration", INFORMS Journal on Computing
//! 25(3), 2013; the robust Bellman operator of Iyengar 2005 and Nilim and El Ghaoui 2005).
//!
//! The plan of the nominal layered methods ([`crate::solver::GaussSeidelPlan`], one `step`
//! per triple), built over every row's candidates, gives the node-major layout, the layers of
//! the monotone (fuel) axis in drift order and the stencils; the robust backup and the passes
//! are in `solver/layered/robust.rs`. The fixed point is the one of [`super::solve`] (the
//! in-place robust sweep) and of plain robust value iteration ([`super::value_iteration`]);
//! the greedy policy table and the certified bounds come from one plain sweep of
//! [`super::RobustBellman`], as for [`super::solve`].

use super::UncertainChain;
use super::fast::{History, RobustBellman, RobustReport, finish, support_chain};
use crate::grid::Grid;
use crate::problem::Problem;
use crate::solver::layered::RobustLayered;
use crate::solver::{
    CheckedConfig, GaussSeidelPlan, IterationRecord, Observer, Termination, build_pool, in_pool,
};
use crate::{Error, Result};
use std::time::Instant;

/// Solves the robust problem by robust modified policy iteration on the layered plan (see
/// the module documentation) from `start` (`[w][node]`; zero if `None`; the nominal value is a
/// good start: the robust value lies below it). Each layer ends when an improvement pass
/// changes no value by more than `cfg.epsilon`; at most `cfg.max_iterations` full-grid sweep
/// equivalents in all (else the solution is marked [`Termination::MaxIterations`]). Then the
/// policy table and the certified bounds as [`super::solve`]. Uses `cfg`'s `delta`,
/// `epsilon`, `max_iterations`, interpolation, `policy_epsilon` and `threads`. The passes
/// are sequential, so the value does not depend on the number of threads.
///
/// Fails if a value becomes infinite or NaN, or `start` has the wrong length or a value
/// that is not finite.
pub fn solve_policy_iteration<P: Problem, O: Observer>(
    problem: &P,
    grid: &Grid,
    chain: &UncertainChain,
    cfg: &CheckedConfig,
    start: Option<&[f64]>,
    observer: &mut O,
) -> Result<RobustReport> {
    let t0 = Instant::now();
    let c = cfg.config();
    let pool = build_pool(c.threads)?;
    let support = support_chain(chain)?;
    let plan = in_pool(&pool, || {
        GaussSeidelPlan::new(problem, grid, &support, c.interpolation)
    })?;
    let nw = chain.nominal().n_states();
    let layered = RobustLayered::new(
        &plan,
        |i| chain.nominal().row(i).to_vec(),
        (0..nw).map(|i| chain.radius(i)).collect(),
        c.delta,
    )
    .with_boxes_of(chain);
    let mut v = plan.start_node_major(start)?;
    let mut residuals = Vec::new();
    let mut seconds = Vec::new();
    let mut last = Instant::now();
    let out = layered.solve(
        &mut v,
        c.epsilon,
        c.max_iterations as f64,
        |pass, change| {
            let s = last.elapsed().as_secs_f64();
            last = Instant::now();
            residuals.push(change);
            seconds.push(s);
            observer.observe(&IterationRecord {
                iteration: pass,
                residual: change,
                seconds: s,
            });
        },
    )?;
    let value = plan.to_w_major(&v);
    drop(layered);
    drop(plan);
    if value.iter().any(|x| !x.is_finite()) {
        return Err(Error::Numerical {
            iteration: out.passes,
            reason: "a robust value is not finite".into(),
        });
    }
    let op = in_pool(&pool, || {
        RobustBellman::new(problem, grid, chain, c.interpolation, c.delta)
    })?;
    finish(
        &pool,
        &op,
        (problem, grid, chain, c),
        value,
        History {
            residuals,
            seconds,
            termination: if out.converged {
                Termination::Converged
            } else {
                Termination::MaxIterations
            },
            sweeps: out.passes,
            sweep_equivalents: out.sweeps,
        },
        t0,
    )
}

#[cfg(test)]
mod tests {
    use super::super::tests::{boxes, sets};
    use super::*;
    use crate::grid::Interpolation;
    use crate::solver::{Config, NoObserver};
    use crate::test_problems::{Synthetic, TwoStateStorm};

    fn config(delta: f64, epsilon: f64) -> CheckedConfig {
        Config {
            delta,
            epsilon,
            max_iterations: 100_000,
            ..Config::default()
        }
        .check()
        .unwrap()
    }

    /// The layered solve over `set` reaches the fixed point of plain robust value iteration
    /// and of the in-place robust solve (and, with `same_policy`, the in-place policy), with
    /// certified bounds.
    fn reaches_plain_and_in_place(p: &Synthetic, set: &UncertainChain, same_policy: bool) {
        let grid = p.grid().unwrap();
        let cfg = config(0.9, 1e-12);
        let rep = solve_policy_iteration(p, &grid, set, &cfg, None, &mut NoObserver).unwrap();
        assert_eq!(rep.solution.termination, Termination::Converged);
        let (v, _) = super::super::value_iteration(
            p,
            &grid,
            set,
            Interpolation::Linear,
            0.9,
            1e-12,
            100_000,
        )
        .unwrap();
        let old = super::super::solve(p, &grid, set, &cfg, None, &mut NoObserver).unwrap();
        for ((x, y), z) in rep.solution.value.iter().zip(&v).zip(&old.solution.value) {
            assert!((x - y).abs() <= 1e-8 * y.abs().max(1.0), "{x} vs {y}");
            assert!((x - z).abs() <= 1e-8 * z.abs().max(1.0), "{x} vs {z}");
        }
        if same_policy {
            assert_eq!(rep.solution.policy, old.solution.policy);
            assert!(rep.sweep_equivalents > 0.0);
        }
        assert!(rep.bounds.unwrap().verified);
    }

    /// The layered solve reaches the fixed point of the in-place robust solve and of plain
    /// robust value iteration, with extra candidates and radii from 0 to 1.
    #[test]
    fn reaches_the_robust_fixed_point() {
        let p = Synthetic::new([5, 4, 6], 3, 3, 4, 9).unwrap();
        let chain = p.chain().unwrap();
        for (radius, all) in [(0.4, true), (0.15, false), (1.0, true)] {
            reaches_plain_and_in_place(&p, &sets(&chain, radius, all), true);
        }
    }

    /// With boxes: the layered solve reaches the fixed point of plain robust value iteration
    /// over the boxes and of the in-place solve; boxes of width 0 are the nominal solve.
    #[test]
    fn reaches_the_fixed_point_over_boxes() {
        let p = Synthetic::new([5, 4, 6], 3, 3, 4, 9).unwrap();
        let chain = p.chain().unwrap();
        for (width, all) in [(0.1, true), (0.05, false), (0.5, true)] {
            reaches_plain_and_in_place(&p, &boxes(&chain, width, all), false);
        }
        let grid = p.grid().unwrap();
        let zero = boxes(&chain, 0.0, true);
        let cfg = config(0.9, 1e-12);
        let rep = solve_policy_iteration(&p, &grid, &zero, &cfg, None, &mut NoObserver).unwrap();
        let plan = GaussSeidelPlan::new(&p, &grid, &chain, Interpolation::Linear).unwrap();
        let nominal = plan
            .solve_policy_iteration(0.9, 1e-12, 1_000_000, None, |_, _| {})
            .unwrap();
        for (x, y) in rep.solution.value.iter().zip(&nominal.passes.value) {
            assert!((x - y).abs() <= 1e-8 * y.abs().max(1.0), "{x} vs {y}");
        }
    }

    /// At radius zero the layered robust solve is the nominal solve (policy iteration on the
    /// same plan) to the tolerance.
    #[test]
    fn radius_zero_is_the_nominal_solve() {
        let p = Synthetic::new([5, 4, 6], 3, 3, 4, 5).unwrap();
        let grid = p.grid().unwrap();
        let chain = p.chain().unwrap();
        let set = sets(&chain, 0.0, false);
        let rep =
            solve_policy_iteration(&p, &grid, &set, &config(0.95, 1e-12), None, &mut NoObserver)
                .unwrap();
        let plan = GaussSeidelPlan::new(&p, &grid, &chain, Interpolation::Linear).unwrap();
        let nominal = plan
            .solve_policy_iteration(0.95, 1e-12, 1_000_000, None, |_, _| {})
            .unwrap();
        assert!(nominal.passes.converged);
        for (x, y) in rep.solution.value.iter().zip(&nominal.passes.value) {
            assert!((x - y).abs() <= 1e-8 * y.abs().max(1.0), "{x} vs {y}");
        }
    }

    #[test]
    fn bad_start_is_refused() {
        let storm = TwoStateStorm::new(0.2, 0.5, 6).unwrap();
        let set = sets(&storm.chain(), 0.1, true);
        let cfg = config(1.0, 1e-9);
        let short = vec![1.0; 3];
        let r = solve_policy_iteration(
            &storm,
            &storm.grid(),
            &set,
            &cfg,
            Some(&short),
            &mut NoObserver,
        );
        assert!(r.is_err());
    }
}
