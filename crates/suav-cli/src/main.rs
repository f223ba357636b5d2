//! The `suav` command-line tool: models, missions, solves, simulations and reports of the
//! fuel-cell hybrid sUAV endurance problem.

mod args;
mod commands;
mod figures;
mod folder;
mod io;
mod report;

use clap::{Parser, Subcommand};

/// Stochastic drift counteraction optimal control of a fuel-cell hybrid small UAV.
#[derive(Debug, Parser)]
#[command(
    name = "suav",
    version,
    about,
    long_about = None,
    after_help = "Exit status: 0 success; 1 error; 3 a solve (of `suav solve`, or on the way in \
                  compare, accuracy or reproduce) wrote a solution that did not converge or \
                  whose bounds are not certified (marked unverified in its manifest.json and \
                  solve.json; --accept-unconverged exits 0 with it)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
enum Command {
    /// Configuration files: write the documented default.
    #[command(subcommand)]
    Config(commands::config::ConfigCommand),
    /// Derived figures of the parameters (maximum powers, energies), or the polarization curve.
    Params(commands::params::ParamsArgs),
    /// Motor power of one flight condition, with the quantities on the way.
    Power(commands::power::PowerArgs),
    /// Build the Section 5.1 mission and count its operating-variable Markov chain.
    Mission(commands::mission::MissionArgs),
    /// Solve the endurance problem by value iteration and write the solution folder.
    Solve(commands::solve::SolveArgs),
    /// Fly the policy of a solution in closed loop (Monte Carlo, or the mission replayed).
    Simulate(commands::simulate::SimulateArgs),
    /// All of the paper's Section 5: policies, scenarios, Table 2, summary.
    Reproduce(commands::reproduce::ReproduceArgs),
    /// Redraw the figures and report.html of an earlier run folder, without solving.
    Report(commands::report::ReportArgs),
    /// Every strategy (SDCOC at delta 0.95 and 1, four baselines) on the same disturbance
    /// sequences, with the clairvoyant bound.
    Compare(commands::compare::CompareArgs),
    /// The predicted flight time against the closed loop, for the paper's grid and the
    /// default grid side by side.
    Accuracy(commands::accuracy::AccuracyArgs),
    /// Time one Bellman sweep (reference vs fast) and a full solve per method and delta.
    Bench(commands::bench::BenchArgs),
    /// Design studies: plan, run (locally or as a Slurm job array), status, collect.
    #[command(subcommand)]
    Sweep(commands::sweep::SweepCommand),
    /// Export a solution's policy for a flight controller (C99, no_std Rust).
    Export(commands::export::ExportArgs),
    /// One decision of a solution's policy: the cell, the Q-values and the control.
    Policy(commands::policy::PolicyArgs),
    /// How much flight data a policy needs: chains from growing parts of the mission and
    /// resamples of its cycles, solved nominally, with a prior and robustly, flown on the
    /// full-data chain.
    Robustness(commands::robustness::RobustnessArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Config(c) => commands::config::run(c),
        Command::Params(a) => commands::params::run(a),
        Command::Power(a) => commands::power::run(a),
        Command::Mission(a) => commands::mission::run(a),
        Command::Solve(a) => commands::solve::run(a),
        Command::Simulate(a) => commands::simulate::run(a),
        Command::Report(a) => commands::report::run(a),
        Command::Reproduce(a) => commands::reproduce::run(a),
        Command::Bench(a) => commands::bench::run(a),
        Command::Compare(a) => commands::compare::run(a),
        Command::Accuracy(a) => commands::accuracy::run(a),
        Command::Sweep(c) => commands::sweep::run(c),
        Command::Export(a) => commands::export::run(a),
        Command::Policy(a) => commands::policy::run(a),
        Command::Robustness(a) => commands::robustness::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if is_broken_pipe(&e) => std::process::ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<io::Unverified>().is_some() => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::from(io::EXIT_UNVERIFIED)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Whether the error is a closed standard output (`suav params --polarization | head`), which
/// is not a failure of the command.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            || c.downcast_ref::<csv::Error>().is_some_and(
                |ce| matches!(ce.kind(), csv::ErrorKind::Io(io) if io.kind() == std::io::ErrorKind::BrokenPipe),
            )
    })
}
