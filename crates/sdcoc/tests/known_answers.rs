//! Known answers: random walk, deterministic drift, two-state disturbance; Monte Carlo
//! agreement and thread-count independence.

#![allow(clippy::unwrap_used)]

use approx::assert_relative_eq;
use sdcoc::montecarlo::{Disturbance, InitialDisturbance, MonteCarloConfig, RunEnd, simulate};
use sdcoc::policy::{NO_CONTROL, Policy};
use sdcoc::solver::{Config, Method, NoObserver, Termination, ValueIteration};
use sdcoc::test_problems::{DeterministicDrift, RandomWalk, Synthetic, TwoStateStorm};

fn solve<P: sdcoc::Problem>(
    p: &P,
    grid: &sdcoc::Grid,
    chain: &sdcoc::TransitionMatrix,
    cfg: Config,
) -> sdcoc::Solution {
    ValueIteration::new(cfg.check().unwrap())
        .run(p, grid, chain, &mut NoObserver)
        .unwrap()
}

#[test]
fn random_walk_exit_time() {
    let rw = RandomWalk::new(10).unwrap();
    let sol = solve(&rw, &rw.grid(), &rw.chain(), Config::default());
    assert_eq!(sol.termination, Termination::Converged);
    for k in 0..=10 {
        let v = 0.5 * (sol.value_at(0, k) + sol.value_at(1, k));
        assert_relative_eq!(v, rw.expected_exit_time(k), epsilon = 1e-7);
    }
    assert_eq!(sol.policy[0], NO_CONTROL);
    assert_eq!(sol.policy[3], 0);
}

#[test]
fn random_walk_discounted() {
    let rw = RandomWalk::new(12).unwrap();
    for delta in [0.5, 0.9, 0.99] {
        let sol = solve(
            &rw,
            &rw.grid(),
            &rw.chain(),
            Config {
                delta,
                ..Config::default()
            },
        );
        assert_eq!(sol.termination, Termination::Converged);
        for k in 0..=12 {
            let v = 0.5 * (sol.value_at(0, k) + sol.value_at(1, k));
            assert_relative_eq!(v, rw.discounted_value(k, delta), epsilon = 1e-8);
        }
    }
}

#[test]
fn deterministic_drift() {
    let dd = DeterministicDrift::new(8).unwrap();
    let (grid, chain) = (dd.grid(), dd.chain());
    let sol = solve(&dd, &grid, &chain, Config::default());
    assert_eq!(sol.termination, Termination::Converged);
    for k in 0..grid.n_nodes() {
        let x = grid.node(k)[0];
        assert_relative_eq!(sol.value_at(0, k), dd.exit_time(x), epsilon = 1e-9);
        if x < 1.0 {
            assert_eq!(sol.policy[k], 0, "slow drift is optimal at x = {x}");
        }
    }
    // closed loop from off-grid starts: exact exit time
    let policy = Policy::from_solution(&dd, &sol).unwrap();
    let init = InitialDisturbance::State(0);
    for x0 in [0.0, 0.05, 0.3, 0.71, 0.99] {
        let r = simulate(
            &dd,
            &policy,
            Disturbance::Chain {
                chain: &chain,
                initial: &init,
            },
            &[x0],
            &MonteCarloConfig {
                runs: 3,
                ..Default::default()
            },
        )
        .unwrap();
        assert_relative_eq!(r.mean, dd.exit_time(x0));
        assert_relative_eq!(r.std_dev, 0.0);
        assert!(matches!(r.runs[0].end, RunEnd::Inadmissible(_)));
    }
}

#[test]
fn two_state_by_hand() {
    let p = TwoStateStorm::new(0.25, 0.5, 2).unwrap();
    assert_relative_eq!(p.exit_time(1, 0), 5.0);
    assert_relative_eq!(p.exit_time(1, 1), 1.0);
    assert_relative_eq!(p.exit_time(2, 1), 4.0);
    assert_relative_eq!(p.exit_time(2, 0), 8.0);
    let p = TwoStateStorm::new(0.3, 0.2, 5).unwrap();
    let sol = solve(&p, &p.grid(), &p.chain(), Config::default());
    for x in 0..=5 {
        for w in 0..2 {
            assert_relative_eq!(sol.value_at(w, x), p.exit_time(x, w), epsilon = 1e-8);
        }
    }
    // Monte Carlo from (3, calm)
    let chain = p.chain();
    let init = InitialDisturbance::State(0);
    let r = simulate(
        &p,
        &|_: &[f64], _, _| 0,
        Disturbance::Chain {
            chain: &chain,
            initial: &init,
        },
        &[3.0],
        &MonteCarloConfig {
            runs: 4000,
            seed: 3,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        r.ci95.0 - 0.5 < p.exit_time(3, 0) && p.exit_time(3, 0) < r.ci95.1 + 0.5,
        "{r:?}"
    );
}

#[test]
fn max_iterations_is_not_converged() {
    let rw = RandomWalk::new(20).unwrap();
    let sol = solve(
        &rw,
        &rw.grid(),
        &rw.chain(),
        Config {
            max_iterations: 5,
            ..Config::default()
        },
    );
    assert_eq!(sol.termination, Termination::MaxIterations);
    assert_eq!(sol.iterations, 5);
    assert_eq!(sol.residuals.len(), 5);
    // V grows by at most one per sweep
    assert!(sol.value.iter().all(|&v| v <= 5.0 + 1e-12));
}

#[test]
fn observer_sees_every_iteration() {
    let rw = RandomWalk::new(6).unwrap();
    let mut seen = Vec::new();
    let sol = ValueIteration::new(Config::default().check().unwrap())
        .run(
            &rw,
            &rw.grid(),
            &rw.chain(),
            &mut |r: &sdcoc::solver::IterationRecord| seen.push((r.iteration, r.residual)),
        )
        .unwrap();
    assert_eq!(seen.len(), sol.iterations);
    assert_eq!(seen.last().map(|s| s.0), Some(sol.iterations));
    assert!(seen.last().map(|s| s.1).unwrap_or(1.0) <= 1e-10);
}

#[test]
fn reference_method_matches_fast_run() {
    let p = Synthetic::new([4, 3, 6], 3, 2, 3, 11).unwrap();
    let (grid, chain) = (p.grid().unwrap(), p.chain().unwrap());
    let base = Config {
        delta: 0.9,
        epsilon: 1e-9,
        ..Config::default()
    };
    let fast = solve(&p, &grid, &chain, base.clone());
    let reference = solve(
        &p,
        &grid,
        &chain,
        Config {
            method: Method::Reference,
            ..base
        },
    );
    assert_eq!(fast.iterations, reference.iterations);
    for (a, b) in fast.value.iter().zip(&reference.value) {
        assert_relative_eq!(a, b, epsilon = 1e-10);
    }
    assert!(fast.value.iter().any(|&v| v > 1.5));
}

#[test]
fn value_iteration_independent_of_threads() {
    let p = Synthetic::new([5, 4, 9], 4, 3, 5, 2).unwrap();
    let (grid, chain) = (p.grid().unwrap(), p.chain().unwrap());
    let run = |threads| {
        solve(
            &p,
            &grid,
            &chain,
            Config {
                delta: 0.95,
                threads: Some(threads),
                ..Config::default()
            },
        )
    };
    let (a, b) = (run(1), run(3));
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(a.policy, b.policy);
    assert!(
        a.value
            .iter()
            .zip(&b.value)
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
}

#[test]
fn monte_carlo_independent_of_threads() {
    let rw = RandomWalk::new(8).unwrap();
    let chain = rw.chain();
    let init = InitialDisturbance::Distribution(vec![0.5, 0.5]);
    let cfg = MonteCarloConfig {
        runs: 500,
        seed: 42,
        record_trajectories: true,
        ..Default::default()
    };
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            simulate(
                &rw,
                &|_: &[f64], _, _| 0,
                Disturbance::Chain {
                    chain: &chain,
                    initial: &init,
                },
                &[3.0],
                &cfg,
            )
            .unwrap()
        })
    };
    let (a, b) = (run(1), run(4));
    assert_eq!(a, b);
    assert_relative_eq!(a.mean, 15.0, epsilon = 1.5);
    let t = &a.trajectories.as_ref().unwrap()[0];
    assert_eq!(t.w.len(), t.u.len() + 1);
    assert_eq!(t.x.len(), t.w.len());
}

#[test]
fn monte_carlo_replay_and_censoring() {
    let rw = RandomWalk::new(8).unwrap();
    // up, up, down, up, up -> from 3: 4, 5, 4, 5, 6 ...
    let seq = [1, 1, 0, 1, 1, 1];
    let r = simulate(
        &rw,
        &|_: &[f64], _, _| 0,
        Disturbance::Replay(&seq),
        &[3.0],
        &MonteCarloConfig {
            runs: 2,
            ..Default::default()
        },
    )
    .unwrap();
    // x: 3 4 5 4 5 6 7 -> sequence ends at t = 6 while x = 7 is still admissible
    assert_eq!(r.runs[0].exit_time, 6);
    assert!(r.runs[0].censored());
    let seq = [1, 1, 1, 1, 1, 1, 1];
    let r = simulate(
        &rw,
        &|_: &[f64], _, _| 0,
        Disturbance::Replay(&seq),
        &[3.0],
        &MonteCarloConfig {
            runs: 1,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(r.runs[0].exit_time, 5);
    assert!(!r.runs[0].censored());
    let chain = rw.chain();
    let init = InitialDisturbance::State(1);
    let r = simulate(
        &rw,
        &|_: &[f64], _, _| 0,
        Disturbance::Chain {
            chain: &chain,
            initial: &init,
        },
        &[4.0],
        &MonteCarloConfig {
            runs: 50,
            max_steps: 3,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(r.runs.iter().all(|o| o.exit_time <= 3));
    assert!(r.n_censored > 0);
}

#[test]
fn synthetic_reports_exit_reason() {
    let p = Synthetic::new([3, 3, 5], 2, 2, 2, 0).unwrap();
    let chain = p.chain().unwrap();
    let init = InitialDisturbance::State(0);
    // control 0 lowers p: from p = 10 the first step exits
    let r = simulate(
        &p,
        &|_: &[f64], _, _| 0,
        Disturbance::Chain {
            chain: &chain,
            initial: &init,
        },
        &[0.5, 5.0, 10.0],
        &MonteCarloConfig {
            runs: 1,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(r.runs[0].exit_time, 1);
    assert_eq!(
        r.runs[0].end,
        RunEnd::Exit(sdcoc::test_problems::NEGATIVE_POWER)
    );
}

#[test]
fn cubic_is_exact_on_integer_nodes() {
    let rw = RandomWalk::new(9).unwrap();
    let sol = solve(
        &rw,
        &rw.grid(),
        &rw.chain(),
        Config {
            interpolation: sdcoc::Interpolation::Cubic,
            ..Config::default()
        },
    );
    for k in 0..=9 {
        let v = 0.5 * (sol.value_at(0, k) + sol.value_at(1, k));
        assert_relative_eq!(v, rw.expected_exit_time(k), epsilon = 1e-7);
    }
}

#[test]
fn policy_epsilon_optimal_set_and_tie_break() {
    let dd = DeterministicDrift::new(8).unwrap();
    let (grid, chain) = (dd.grid(), dd.chain());
    let sol = solve(&dd, &grid, &chain, Config::default());
    let policy = Policy::from_solution(&dd, &sol).unwrap();
    // far from the end the slow drift is strictly better
    assert_eq!(policy.epsilon_optimal(&[0.3], 0, 1e-9), vec![0]);
    let mut q = [0.0; 2];
    // on a node the successor is a node: Q is exact (off the grid it interpolates a step)
    policy.q_values(&[0.25], 0, &mut q);
    assert_relative_eq!(q[0], dd.exit_time(0.25), epsilon = 1e-9);
    assert!(q[0] > q[1] + 0.5);
    // one step from the end both controls exit: a tie, broken toward the neutral control
    assert_eq!(policy.epsilon_optimal(&[0.9], 0, 1e-9), vec![0, 1]);
    assert_eq!(policy.control(&[0.9], 0), 0);
    // a wide epsilon admits both
    assert_eq!(policy.epsilon_optimal(&[0.3], 0, 10.0), vec![0, 1]);
    // on the grid, the table agrees with the lookahead
    for k in 0..grid.n_nodes() {
        let x = grid.node(k);
        if dd.exit_time(x[0]) > 0.0 {
            assert_eq!(sol.policy[k] as usize, policy.control(&x, 0));
        }
    }
}

#[test]
fn synthetic_policy_table_matches_lookahead() {
    let p = Synthetic::new([4, 4, 7], 3, 2, 4, 9).unwrap();
    let (grid, chain) = (p.grid().unwrap(), p.chain().unwrap());
    let sol = solve(
        &p,
        &grid,
        &chain,
        Config {
            delta: 0.95,
            ..Config::default()
        },
    );
    let policy = Policy::from_solution(&p, &sol).unwrap();
    let n = grid.n_nodes();
    for w in 0..chain.n_states() {
        for k in 0..n {
            let x = grid.node(k);
            let u = sol.policy[w * n + k];
            if sdcoc::Problem::admissible(&p, &x, w) {
                assert_eq!(u as usize, policy.control(&x, w), "w {w} node {k}");
            } else {
                assert_eq!(u, NO_CONTROL);
            }
        }
    }
}
