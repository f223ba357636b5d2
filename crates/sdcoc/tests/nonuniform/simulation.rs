//! Policies and Monte Carlo runs on non-uniform axes; solution files, checkpoints and warm
//! starts keep them.

use super::helpers::*;
use sdcoc::Termination;
use sdcoc::grid::{Axis, Grid};
use sdcoc::montecarlo::{Disturbance, InitialDisturbance, MonteCarloConfig, RunEnd, simulate};
use sdcoc::policy::{NO_CONTROL, Policy};
use sdcoc::problem::Problem;
use sdcoc::solver::{Config, Method, NoObserver, Start, ValueIteration};
use sdcoc::test_problems::{DeterministicDrift, RandomWalk, Synthetic};

/// On the graded grid, the closed-loop policy (one-step lookahead on the interpolated value)
/// picks, at every admissible grid point, the control of the solution's policy table, for
/// the fast and the layered solvers; `NO_CONTROL` marks exactly the inadmissible points.
#[test]
fn policy_matches_the_table_on_a_graded_grid() {
    let p = synthetic();
    let (g, c) = (synthetic_graded_grid(), p.chain().unwrap());
    let n = g.n_nodes();
    for method in [Method::Fast, Method::GaussSeidel, Method::PolicyIteration] {
        let sol = solve(&p, &g, &c, cfg(method, 0.95)).solution;
        let policy = Policy::from_solution(&p, &sol).unwrap();
        let mut used = [false; 3];
        for w in 0..c.n_states() {
            for k in 0..n {
                let x = g.node(k);
                let u = sol.policy[w * n + k];
                if p.admissible(&x, w) {
                    assert_eq!(u as usize, policy.control(&x, w), "{method:?} w {w} k {k}");
                    used[u as usize] = true;
                } else {
                    assert_eq!(u, NO_CONTROL);
                }
            }
        }
        assert!(
            used.iter().filter(|&&b| b).count() >= 2,
            "{method:?}: {used:?}"
        );
    }
}

/// Monte Carlo with a fixed seed under the policy of a solve on the explicit-equals-uniform
/// grid is the same, run for run and trajectory for trajectory, as under the uniform grid's.
#[test]
fn monte_carlo_is_the_same_on_an_explicit_uniform_grid() {
    let p = Synthetic::new([4, 5, 7], 3, 2, 3, 23).unwrap();
    let (g, c) = (p.grid().unwrap(), p.chain().unwrap());
    let listed = Grid::new(g.axes().iter().map(explicit).collect()).unwrap();
    let su = solve(&p, &g, &c, cfg(Method::Fast, 0.97)).solution;
    let sl = solve(&p, &listed, &c, cfg(Method::Fast, 0.97)).solution;
    let (pu, pl) = (
        Policy::from_solution(&p, &su).unwrap(),
        Policy::from_solution(&p, &sl).unwrap(),
    );
    let init = InitialDisturbance::Distribution(vec![1.0 / 6.0; 6]);
    let mc = MonteCarloConfig {
        runs: 200,
        seed: 77,
        max_steps: 3000,
        record_trajectories: true,
    };
    let d = Disturbance::Chain {
        chain: &c,
        initial: &init,
    };
    // From a node and from a point that is not one.
    for x0 in [g.node(57), vec![0.47, 6.1, 301.0]] {
        let a = simulate(&p, &pu, d, &x0, &mc).unwrap();
        let b = simulate(&p, &pl, d, &x0, &mc).unwrap();
        assert_eq!(a, b);
        assert!(a.mean > 2.0, "{}", a.mean);
    }
}

/// On non-uniform grids whose nodes are not on the trajectories, simulation agrees with the
/// closed forms from starts that are not nodes: the deterministic drift's policy keeps the
/// slow control (the interpolated value is still non-increasing) and every run exits exactly
/// at `ceil((1 - x0) / d)`; the random walk from a half-integer start exits on average at
/// `j (N - 1 - j)`, `j = x0 - 1/2`, within the Monte Carlo interval (4 standard errors).
#[test]
fn monte_carlo_matches_closed_forms_on_graded_grids() {
    let dd = DeterministicDrift::new(10).unwrap();
    let chain = dd.chain();
    let grid = Grid::new(vec![Axis::new(graded(0.0, 1.0, 9, 1.3)).unwrap()]).unwrap();
    // No node but the ends is a multiple of the drift.
    assert!(grid.axes()[0].points()[1..8].iter().all(|&x| {
        let r = x / dd.drift();
        (r - r.round()).abs() > 1e-3
    }));
    for method in [Method::Fast, Method::GaussSeidel] {
        let sol = solve(&dd, &grid, &chain, cfg(method, 1.0)).solution;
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
                    record_trajectories: true,
                    ..Default::default()
                },
            )
            .unwrap();
            assert_eq!(r.mean, dd.exit_time(x0), "{method:?} x0 {x0}");
            assert_eq!(r.std_dev, 0.0);
            assert!(matches!(r.runs[0].end, RunEnd::Inadmissible(_)));
            let t = &r.trajectories.as_ref().unwrap()[0];
            assert!(t.u.iter().all(|&u| u == 0), "{method:?} x0 {x0}: {:?}", t.u);
        }
    }
    let rw = RandomWalk::new(10).unwrap();
    let chain = rw.chain();
    let grid = Grid::new(vec![Axis::new(graded(0.0, 10.0, 7, 0.7)).unwrap()]).unwrap();
    let sol = solve(&rw, &grid, &chain, cfg(Method::Fast, 1.0)).solution;
    let policy = Policy::from_solution(&rw, &sol).unwrap();
    let init = InitialDisturbance::Distribution(vec![0.5, 0.5]);
    let shifted = RandomWalk::new(9).unwrap();
    for (x0, j) in [(3.5, 3), (1.5, 1), (8.5, 8)] {
        let r = simulate(
            &rw,
            &policy,
            Disturbance::Chain {
                chain: &chain,
                initial: &init,
            },
            &[x0],
            &MonteCarloConfig {
                runs: 4000,
                seed: 2024,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(r.n_censored, 0);
        let truth = shifted.expected_exit_time(j);
        let half = 4.0 * r.std_dev / (r.runs.len() as f64).sqrt();
        assert!(
            (r.mean - truth).abs() <= half,
            "x0 {x0}: mean {} vs {truth} (+- {half})",
            r.mean
        );
    }
}

/// Files and restarts keep non-uniform axes exactly: a solution on the graded grid saves and
/// loads equal (axes to the bit) and its policy is unchanged; the NumPy export writes the
/// graded axes; a run stopped at a checkpoint and resumed equals the uninterrupted run, to
/// the bit; and a warm start from the loaded value, or (the refinement workflow) from a coarse
/// grid's solution interpolated onto a finer non-uniform grid, reaches the cold solve's value
/// with every method.
#[test]
fn files_and_restarts_keep_nonuniform_axes() {
    let p = synthetic();
    let (g, c) = (synthetic_graded_grid(), p.chain().unwrap());
    let sol = solve(&p, &g, &c, cfg(Method::Fast, 0.95)).solution;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("graded.sdcoc");
    sol.save(&path).unwrap();
    let back = sdcoc::Solution::load(&path).unwrap();
    assert_eq!(back, sol);
    for (a, b) in back.grid.axes().iter().zip(g.axes()) {
        assert!(same_bits(a.points(), b.points()));
    }
    let (pa, pb) = (
        Policy::from_solution(&p, &sol).unwrap(),
        Policy::from_solution(&p, &back).unwrap(),
    );
    for x in [[0.3, 2.7, 100.0], [0.61, 8.2, 600.0], [0.21, 4.0, 12.5]] {
        for w in 0..c.n_states() {
            assert_eq!(pa.control(&x, w), pb.control(&x, w));
        }
    }
    sol.write_npy(dir.path()).unwrap();
    let ax: ndarray::Array1<f64> = ndarray_npy::read_npy(dir.path().join("axis_2.npy")).unwrap();
    assert!(same_bits(&ax.to_vec(), g.axes()[2].points()));

    // Checkpoint and resume.
    let ck = dir.path().join("graded.ckpt");
    let partial = ValueIteration::new(
        Config {
            max_iterations: 60,
            checkpoint_every: 20,
            checkpoint_path: Some(ck.clone()),
            ..cfg(Method::Fast, 0.95)
        }
        .check()
        .unwrap(),
    )
    .run(&p, &g, &c, &mut NoObserver)
    .unwrap();
    assert_eq!(partial.termination, Termination::MaxIterations);
    let resumed = ValueIteration::new(cfg(Method::Fast, 0.95).check().unwrap())
        .run_from(&p, &g, &c, Start::Checkpoint(&ck), &mut NoObserver)
        .unwrap();
    assert_eq!(resumed.iterations, sol.iterations);
    assert!(same_bits(&resumed.residuals, &sol.residuals));
    assert!(same_bits(&resumed.value, &sol.value));

    // Warm starts: from the loaded value on the same grid, and from a coarse solution
    // interpolated onto a finer graded grid (its axes contain the coarse ones' and more).
    let coarse = Grid::new(vec![
        Axis::new(vec![0.2, 0.4, 0.8, 0.86]).unwrap(),
        Axis::new(vec![2.0, 3.1, 9.0]).unwrap(),
        Axis::new(vec![0.0, 551.7, 795.0, 850.0]).unwrap(),
    ])
    .unwrap();
    let cs = solve(&p, &coarse, &c, cfg(Method::Fast, 0.95)).solution;
    let n = g.n_nodes();
    let guess: Vec<f64> = (0..c.n_states() * n)
        .map(|s| {
            let x = g.node(s % n);
            if p.admissible(&x, s / n) {
                cs.interpolate(&x, s / n)
            } else {
                0.0
            }
        })
        .collect();
    for method in [Method::Fast, Method::GaussSeidel, Method::PolicyIteration] {
        let cold = if method == Method::Fast {
            sol.clone()
        } else {
            solve(&p, &g, &c, cfg(method, 0.95)).solution
        };
        for start in [Start::Value(&back.value), Start::Value(&guess)] {
            let warm = ValueIteration::new(cfg(method, 0.95).check().unwrap())
                .solve(&p, &g, &c, start, &mut NoObserver)
                .unwrap()
                .solution;
            assert_eq!(warm.termination, Termination::Converged);
            for (x, y) in warm.value.iter().zip(&cold.value) {
                assert!(
                    (x - y).abs() <= 1e-9 * y.abs().max(1.0),
                    "{method:?}: {x} vs {y}"
                );
            }
        }
    }
}

/// A checkpoint resumed on a grid of the same shape with other points (what refining by
/// moving nodes produces) must be refused, not continued (and, if it had converged, returned
/// as the other grid's solution without a sweep). Found by this test: checkpoints recorded the
/// number of nodes only; they now hold their axes.
#[test]
fn a_checkpoint_of_another_grid_of_the_same_shape_is_refused() {
    let dd = DeterministicDrift::new(8).unwrap();
    let chain = dd.chain();
    let uniform = dd.grid();
    let moved = Grid::new(vec![Axis::new(graded(0.0, 1.0, 9, 1.3)).unwrap()]).unwrap();
    assert_eq!(moved.shape(), uniform.shape());
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("uniform.ckpt");
    let c = Config {
        checkpoint_every: 1,
        checkpoint_path: Some(ck.clone()),
        ..cfg(Method::Fast, 1.0)
    };
    let done = solve(&dd, &uniform, &chain, c).solution;
    assert_eq!(done.termination, Termination::Converged);
    let resumed = ValueIteration::new(cfg(Method::Fast, 1.0).check().unwrap()).run_from(
        &dd,
        &moved,
        &chain,
        Start::Checkpoint(&ck),
        &mut NoObserver,
    );
    match resumed {
        Err(e) => assert!(
            e.to_string().contains("uniform.ckpt") && e.to_string().contains("another grid"),
            "{e}"
        ),
        Ok(s) => {
            let cold = solve(&dd, &moved, &chain, cfg(Method::Fast, 1.0)).solution;
            panic!(
                "resumed on another grid: {} iterations (cold solve {}), value {:?} vs cold {:?}",
                s.iterations, cold.iterations, s.value, cold.value
            );
        }
    }
}
