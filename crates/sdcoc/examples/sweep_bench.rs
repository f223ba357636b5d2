//! Times one Bellman sweep of the reference (literal nested loops) and of the fast operator on
//! the paper-sized synthetic problem (13 x 15 x 51 states, 180 disturbances, 3 controls) and
//! prints the ratio as JSON.
//!
//! `cargo run --release -p sdcoc --example sweep_bench [-- --fast-sweeps 20 --reference-sweeps 1]`

use sdcoc::grid::Interpolation;
use sdcoc::solver::{FastBellman, reference};
use sdcoc::test_problems::Synthetic;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut fast_sweeps = 20usize;
    let mut reference_sweeps = 1usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let v: usize = args.next().ok_or(format!("{a} needs a value"))?.parse()?;
        match a.as_str() {
            "--fast-sweeps" => fast_sweeps = v.max(1),
            "--reference-sweeps" => reference_sweeps = v.max(1),
            _ => return Err(format!("unknown argument {a}").into()),
        }
    }
    let p = Synthetic::paper_size(1);
    let grid = p.grid()?;
    let chain = p.chain()?;
    let delta = 0.99;
    let n = grid.n_nodes() * chain.n_states();
    // A non-trivial value: a few fast sweeps from zero.
    let t = Instant::now();
    let fast = FastBellman::new(&p, &grid, &chain, Interpolation::Linear, delta)?;
    let setup = t.elapsed().as_secs_f64();
    let mut v = vec![0.0; n];
    let mut w = vec![0.0; n];
    for _ in 0..5 {
        fast.apply(&v, &mut w)?;
        std::mem::swap(&mut v, &mut w);
    }
    // Each fast sweep timed alone; the machine may be shared, so report the median and the
    // minimum too.
    let mut times = Vec::with_capacity(fast_sweeps);
    for _ in 0..fast_sweeps {
        let t = Instant::now();
        fast.apply(&v, &mut w)?;
        times.push(t.elapsed().as_secs_f64());
    }
    let fast_s = times.iter().sum::<f64>() / fast_sweeps as f64;
    times.sort_by(f64::total_cmp);
    let fast_median = times[times.len() / 2];
    let fast_min = times[0];
    let mut r = vec![0.0; n];
    let t = Instant::now();
    for _ in 0..reference_sweeps {
        reference::bellman(&p, &grid, &chain, Interpolation::Linear, delta, &v, &mut r)?;
    }
    let ref_s = t.elapsed().as_secs_f64() / reference_sweeps as f64;
    let max_diff = w
        .iter()
        .zip(&r)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let out = serde_json::json!({
        "states": grid.shape(),
        "disturbances": chain.n_states(),
        "controls": 3,
        "chain_nnz": chain.nnz(),
        "threads": rayon::current_num_threads(),
        "plan_setup_seconds": setup,
        "plan_bytes": fast.plan_bytes(),
        "fast_sweep_seconds": fast_s,
        "fast_sweep_seconds_median": fast_median,
        "fast_sweep_seconds_min": fast_min,
        "reference_sweep_seconds": ref_s,
        "ratio": ref_s / fast_s,
        "ratio_median": ref_s / fast_median,
        "max_abs_difference": max_diff,
    });
    println!("{out}");
    Ok(())
}
