//! Expected exit time of the symmetric random walk on `{0..N}` by value iteration and Monte
//! Carlo. Prints one JSON object.
//!
//! `values[k]` is the value `E[sum_{t < tau} delta^t]` from `k` (averaged over the first step's
//! direction), equal to `k (N - k)` at `delta = 1`; `monte_carlo_mean[k]` is the mean
//! (undiscounted) exit time of 2000 simulated runs from `k` under the policy, so the two agree
//! only at `delta = 1`.
//!
//! `cargo run --release -p sdcoc --example random_walk_exit -- --n 10 --delta 1`

use sdcoc::montecarlo::{Disturbance, InitialDisturbance, MonteCarloConfig, simulate};
use sdcoc::policy::Policy;
use sdcoc::solver::{Config, NoObserver, ValueIteration};
use sdcoc::test_problems::RandomWalk;

fn parse_args() -> Result<(usize, f64), String> {
    let mut n = 10usize;
    let mut delta = 1.0f64;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let v = args.next().ok_or(format!("{a} needs a value"))?;
        match a.as_str() {
            "--n" => n = v.parse().map_err(|e| format!("--n {v}: {e}"))?,
            "--delta" => delta = v.parse().map_err(|e| format!("--delta {v}: {e}"))?,
            _ => return Err(format!("unknown argument {a} (use --n N --delta D)")),
        }
    }
    Ok((n, delta))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (n, delta) = parse_args()?;
    let walk = RandomWalk::new(n)?;
    let (grid, chain) = (walk.grid(), walk.chain());
    let cfg = Config {
        delta,
        ..Config::default()
    };
    let sol = ValueIteration::new(cfg.check()?).run(&walk, &grid, &chain, &mut NoObserver)?;
    // V(k): the value averaged over the first step's direction (both equally likely).
    let values: Vec<f64> = (0..=n)
        .map(|k| 0.5 * (sol.value_at(0, k) + sol.value_at(1, k)))
        .collect();
    let policy = Policy::from_solution(&walk, &sol)?;
    let init = InitialDisturbance::Distribution(vec![0.5, 0.5]);
    let mut mc = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let r = simulate(
            &walk,
            &policy,
            Disturbance::Chain {
                chain: &chain,
                initial: &init,
            },
            &[k as f64],
            &MonteCarloConfig {
                runs: 2000,
                seed: k as u64,
                ..Default::default()
            },
        )?;
        mc.push(r.mean);
    }
    let out = serde_json::json!({
        "n": n,
        "delta": delta,
        "iterations": sol.iterations,
        "values": values,
        "monte_carlo_mean": mc,
    });
    println!("{out}");
    Ok(())
}
