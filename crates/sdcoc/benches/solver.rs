//! Criterion benchmarks: interpolation, one Bellman sweep (fast with compact, stored and
//! separable stencils, and reference) on the paper-sized synthetic problem, the fast plan built from
//! `step` and from the successor tables, the Gauss-Seidel plan and solve, one policy evaluation and a
//! policy-iteration solve, one Monte Carlo batch; the robust backup of one row (the greedy
//! worst case over an L1 ball against the nominal expectation) and one Dirichlet credible
//! radius.

use criterion::{Criterion, criterion_group, criterion_main};
use sdcoc::grid::Interpolation;
use sdcoc::montecarlo::{Disturbance, InitialDisturbance, MonteCarloConfig, simulate};
use sdcoc::solver::separable::Redeclared;
use sdcoc::solver::{FastBellman, Stencils, reference};
use sdcoc::test_problems::{RandomWalk, Synthetic};
use std::hint::black_box;

fn interpolation(c: &mut Criterion) {
    let p = Synthetic::paper_size(1);
    let grid = p.grid().unwrap_or_else(|e| panic!("{e}"));
    let v: Vec<f64> = (0..grid.n_nodes())
        .map(|k| (k as f64 * 0.1).sin())
        .collect();
    let x = [0.437, 5.21, 312.7];
    c.bench_function("interpolate_linear_3d", |b| {
        b.iter(|| grid.interpolate(black_box(&v), black_box(&x), Interpolation::Linear))
    });
    c.bench_function("interpolate_cubic_3d", |b| {
        b.iter(|| grid.interpolate(black_box(&v), black_box(&x), Interpolation::Cubic))
    });
}

fn sweeps(c: &mut Criterion) {
    let p = Synthetic::paper_size(1);
    let grid = p.grid().unwrap_or_else(|e| panic!("{e}"));
    let chain = p.chain().unwrap_or_else(|e| panic!("{e}"));
    let n = grid.n_nodes() * chain.n_states();
    let lin = Interpolation::Linear;
    let fast = FastBellman::with_stencils(&p, &grid, &chain, lin, 0.99, Stencils::Stored)
        .unwrap_or_else(|e| panic!("{e}"));
    let separable = FastBellman::with_stencils(&p, &grid, &chain, lin, 0.99, Stencils::Separable)
        .unwrap_or_else(|e| panic!("{e}"));
    let compact = FastBellman::with_stencils(&p, &grid, &chain, lin, 0.99, Stencils::Compact)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut v = vec![0.0; n];
    let mut w = vec![0.0; n];
    for _ in 0..5 {
        fast.apply(&v, &mut w).unwrap_or_else(|e| panic!("{e}"));
        std::mem::swap(&mut v, &mut w);
    }
    let mut g = c.benchmark_group("bellman_sweep_paper_size");
    g.sample_size(10);
    g.bench_function("fast", |b| b.iter(|| fast.apply(black_box(&v), &mut w)));
    // The kernel `FastBellman::new` picks for this problem (and the sUAV's).
    g.bench_function("compact", |b| {
        b.iter(|| compact.apply(black_box(&v), &mut w))
    });
    g.bench_function("separable", |b| {
        b.iter(|| separable.apply(black_box(&v), &mut w))
    });
    g.bench_function("reference", |b| {
        b.iter(|| {
            reference::bellman(
                &p,
                &grid,
                &chain,
                Interpolation::Linear,
                0.99,
                black_box(&v),
                &mut w,
            )
        })
    });
    g.finish();
    let mut g = c.benchmark_group("fast_plan_paper_size");
    g.sample_size(10);
    let st = Stencils::Stored;
    let undeclared = Redeclared::undeclared(&p);
    g.bench_function("stored_from_step", |b| {
        b.iter(|| FastBellman::with_stencils(&undeclared, &grid, &chain, lin, 0.99, st))
    });
    g.bench_function("stored_from_tables", |b| {
        b.iter(|| FastBellman::with_stencils(&p, &grid, &chain, lin, 0.99, st))
    });
    g.bench_function("separable", |b| {
        b.iter(|| FastBellman::with_stencils(&p, &grid, &chain, lin, 0.99, Stencils::Separable))
    });
    g.finish();
}

fn gauss_seidel(c: &mut Criterion) {
    use sdcoc::solver::GaussSeidelPlan;
    let p = Synthetic::new([13, 15, 21], 6, 3, 5, 1).unwrap_or_else(|e| panic!("{e}"));
    let grid = p.grid().unwrap_or_else(|e| panic!("{e}"));
    let chain = p.chain().unwrap_or_else(|e| panic!("{e}"));
    let plan = GaussSeidelPlan::new(&p, &grid, &chain, Interpolation::Linear)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut g = c.benchmark_group("gauss_seidel_synthetic_13x15x21x18");
    g.sample_size(10);
    g.bench_function("plan", |b| {
        b.iter(|| GaussSeidelPlan::new(&p, &grid, &chain, Interpolation::Linear))
    });
    g.bench_function("solve_delta_0.95", |b| {
        b.iter(|| plan.solve(0.95, 1e-10, 1_000_000, None, |_, _| {}))
    });
    g.bench_function("policy_iteration_delta_0.95", |b| {
        b.iter(|| plan.solve_policy_iteration(0.95, 1e-10, 1_000_000, None, |_, _| {}))
    });
    // One policy evaluation: the optimal policy's value to 1e-10 from zero.
    let policy = {
        use sdcoc::solver::{Config, Method, NoObserver, ValueIteration};
        let cfg = Config {
            delta: 0.95,
            method: Method::PolicyIteration,
            ..Config::default()
        }
        .check()
        .unwrap_or_else(|e| panic!("{e}"));
        ValueIteration::new(cfg)
            .run(&p, &grid, &chain, &mut NoObserver)
            .unwrap_or_else(|e| panic!("{e}"))
            .policy
    };
    g.bench_function("policy_evaluation_delta_0.95", |b| {
        b.iter(|| plan.evaluate_policy(black_box(&policy), 0.95, 1e-10, 1_000_000, None))
    });
    g.finish();
}

fn monte_carlo(c: &mut Criterion) {
    let rw = RandomWalk::new(50).unwrap_or_else(|e| panic!("{e}"));
    let chain = rw.chain();
    let init = InitialDisturbance::Distribution(vec![0.5, 0.5]);
    let cfg = MonteCarloConfig {
        runs: 200,
        seed: 1,
        ..Default::default()
    };
    c.bench_function("monte_carlo_random_walk_200_runs", |b| {
        b.iter(|| {
            simulate(
                &rw,
                &|_: &[f64], _, _| 0,
                Disturbance::Chain {
                    chain: &chain,
                    initial: &init,
                },
                &[25.0],
                &cfg,
            )
        })
    });
}

/// One row of 5 successors (the sUAV chain's typical support): the nominal expectation, the
/// worst case over its L1 ball, and the Dirichlet credible radius at 1% (2 000 draws).
fn robust_row(c: &mut Criterion) {
    use rand::SeedableRng;
    use sdcoc::robust::{dirichlet_l1_radius, worst_expectation};
    let row: Vec<(usize, f64)> = vec![(0, 0.4), (1, 0.3), (2, 0.2), (3, 0.1)];
    let candidates = [0usize, 1, 2, 3, 4];
    let values = [310.0, 295.5, 301.2, 288.7, 305.9];
    let mut scratch = Vec::new();
    let mut g = c.benchmark_group("robust_row");
    g.bench_function("nominal_expectation", |b| {
        b.iter(|| {
            worst_expectation(
                black_box(&row),
                &candidates,
                0.0,
                |j| values[j],
                &mut scratch,
            )
        })
    });
    g.bench_function("worst_in_l1_ball", |b| {
        b.iter(|| {
            worst_expectation(
                black_box(&row),
                &candidates,
                0.3,
                |j| values[j],
                &mut scratch,
            )
        })
    });
    let center = [0.4, 0.3, 0.2, 0.1, 0.0];
    let conc: Vec<f64> = center.iter().map(|p| 100.0 * p + 0.2).collect();
    g.bench_function("dirichlet_radius_2000_draws", |b| {
        b.iter(|| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
            dirichlet_l1_radius(black_box(&center), &conc, 0.01, 2_000, &mut rng)
        })
    });
    g.finish();
}

criterion_group!(
    benches,
    interpolation,
    sweeps,
    gauss_seidel,
    monte_carlo,
    robust_row
);
criterion_main!(benches);
