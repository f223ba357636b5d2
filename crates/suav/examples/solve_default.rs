//! Solves the default problem once and prints timing: `cargo run --release -p suav --example
//! solve_default -- [delta] [max_iterations]`.

use sdcoc::ValueIteration;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let delta: f64 = args.get(1).map_or(Ok(0.95), |s| s.parse())?;
    let max_it: usize = args.get(2).map_or(Ok(100_000), |s| s.parse())?;
    let cfg = suav::Config::default();
    let t0 = std::time::Instant::now();
    let setup = suav::experiment::Setup::build(&cfg)?;
    println!(
        "setup {:.2}s: {} cells, {} occupied, {} nodes",
        t0.elapsed().as_secs_f64(),
        setup.chain.cells().len(),
        setup.chain.occupied_cells(),
        setup.grid.n_nodes()
    );
    let s = suav::experiment::SolverConfig {
        delta,
        max_iterations: max_it,
        ..Default::default()
    };
    let vi = ValueIteration::new(s.to_sdcoc().check()?);
    let sol = vi.run(
        &setup.problem,
        &setup.grid,
        &setup.transitions,
        &mut |r: &sdcoc::solver::IterationRecord| {
            if r.iteration.is_multiple_of(100) {
                println!(
                    "it {} residual {:.3e} {:.4}s",
                    r.iteration, r.residual, r.seconds
                );
            }
        },
    )?;
    println!(
        "iterations {} residual {:.3e} seconds {:.2} termination {:?}",
        sol.iterations,
        sol.final_residual(),
        sol.seconds,
        sol.termination
    );
    Ok(())
}
