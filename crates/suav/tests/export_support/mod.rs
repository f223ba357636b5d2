//! What the export tests share: a solve of `configs/small.toml`.

use std::path::Path;

/// The setup and the solution of `configs/small.toml`.
pub fn small_solve() -> (suav::experiment::Setup, sdcoc::Solution) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let cfg = suav::Config::from_file(&root.join("configs/small.toml")).unwrap();
    let setup = suav::experiment::Setup::build(&cfg).unwrap();
    let sol = sdcoc::ValueIteration::new(cfg.solver.to_sdcoc().check().unwrap())
        .run(
            &setup.problem,
            &setup.grid,
            &setup.transitions,
            &mut sdcoc::solver::NoObserver,
        )
        .unwrap();
    (setup, sol)
}
