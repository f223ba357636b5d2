//! `suav solve`: builds the mission and its chain, solves the endurance problem by value
//! iteration (paper Section 4) and writes the solution folder.
//!
//! The folder holds everything `suav simulate` needs: `solution.sdcoc` (the value, policy
//! table, grid, chain and settings in the sdcoc binary format), `value.npy` and `policy.npy`,
//! `config.toml` (the effective configuration), `mission.csv`, `chain.json`,
//! `convergence.csv` (iteration, residual, seconds) and `solve.json`.

use super::progress::SolveProgress;
use crate::io::{load_config, write_atomic};
use anyhow::{Context, Result};
use clap::Args;
use sdcoc::ValueIteration;
use sdcoc::solver::{Method, Precision};
use std::path::{Path, PathBuf};
use suav::experiment::Setup;
use suav::refinement::RefinementDocument;

/// Arguments of `suav solve`.
#[derive(Debug, Args)]
#[command(mut_arg("accept_unconverged", |a| a.help("Exit 0 even when the solve did not \
    converge or its bounds are not certified (without it such a solve exits with code 3, after \
    writing the solution, marked unverified)")))]
pub struct SolveArgs {
    /// `--config`.
    #[command(flatten)]
    pub config: crate::args::ConfigArg,
    /// Discount factor delta in (0, 1] (default: the configuration's, 0.95).
    #[arg(long, allow_negative_numbers = true)]
    pub delta: Option<f64>,
    /// Stop at max |V_n - V_{n-1}| <= epsilon (default: the configuration's, 1e-10).
    #[arg(long, allow_hyphen_values = true)]
    pub epsilon: Option<f64>,
    /// Solution method, for every delta: fast, reference, gauss_seidel or policy_iteration
    /// (default: the configuration's, policy_iteration for every delta; fast is plain value
    /// iteration, the paper's).
    #[arg(long, value_parser = parse_method)]
    pub method: Option<Method>,
    /// Storage of V in plain value iteration (`--method fast`): f64 or f32 (default: the
    /// configuration's, f64). f32 halves the value arrays and stops at its own rounding floor.
    #[arg(long, value_parser = parse_precision)]
    pub precision: Option<Precision>,
    /// Iteration cap (default: the configuration's).
    #[arg(long)]
    pub max_iterations: Option<usize>,
    /// `--gamma-zero`.
    #[command(flatten)]
    pub gamma_zero: crate::args::GammaZeroArg,
    /// Where the mission comes from (default: the configuration's sources).
    #[command(flatten)]
    pub source: super::source::SourceArgs,
    /// A folder written by `suav mission`: solve its chain as built (`chain.json`) for its
    /// mission (`mission.csv`), with the `[mission]` settings it was built with.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["speed", "elevation", "gpx_track", "power_trace", "ulog", "gamma_zero"])]
    pub mission: Option<PathBuf>,
    /// Refine the grid automatically (sdcoc::refine): solve, insert nodes where the error
    /// indicator is largest, solve again from the interpolated value, until the tolerance,
    /// the node budget or the round cap. The solution is on the final grid; the rounds are
    /// written to refinement.json.
    #[arg(long)]
    pub adapt_grid: bool,
    /// Refinement tolerance on the error indicator, in seconds of value (default 10).
    #[arg(long, default_value_t = 10.0, requires = "adapt_grid")]
    pub adapt_tolerance: f64,
    /// Most nodes of the refined grid (default 40000).
    #[arg(long, default_value_t = 40_000, requires = "adapt_grid")]
    pub adapt_max_nodes: usize,
    /// Most refinement rounds after the first solve (default 4).
    #[arg(long, default_value_t = 4, requires = "adapt_grid")]
    pub adapt_rounds: usize,
    /// Error indicator of the refinement: surplus (the change at a cell's midpoint estimated
    /// from the neighbouring nodes) or residual (the Bellman residual at cell midpoints).
    #[arg(long, default_value = "surplus", value_parser = parse_indicator, requires = "adapt_grid")]
    pub adapt_indicator: sdcoc::refine::Indicator,
    /// Marking fraction theta in (0, 1]: a cell is split when its indicator is at least theta
    /// times the largest (default 0.5; smaller splits more cells per round).
    #[arg(long, default_value_t = 0.5, requires = "adapt_grid")]
    pub adapt_fraction: f64,
    /// How a marked cell is split: midpoint (one node), graded (two nodes, at 1/4 and 1/2 of
    /// the width from its steep end; default) or graded3 (three, at 1/8, 1/4 and 1/2).
    #[arg(long, default_value = "graded", value_parser = parse_split, requires = "adapt_grid")]
    pub adapt_split: sdcoc::refine::Split,
    /// Marking of the refinement: global (a cell is marked against the largest indicator of
    /// all axes; default) or per-axis (against its own axis's largest, so every axis above
    /// the tolerance gets nodes each round).
    #[arg(long, default_value = "global", value_parser = parse_marking, requires = "adapt_grid")]
    pub adapt_marking: sdcoc::refine::Marking,
    /// Goal-oriented refinement: weight the indicators by where the closed loop goes from the
    /// accuracy report's starts (SOC_0 0.205 ... 0.8 at the configuration's M_FR,0 and
    /// P_FC,0; 20 runs each).
    #[arg(long, requires = "adapt_grid")]
    pub adapt_goal: bool,
    /// The axes the refinement may refine, by name: soc, fuel, p_fc (default all).
    #[arg(long, value_delimiter = ',', requires = "adapt_grid")]
    pub adapt_axes: Vec<String>,
    /// Resume from the checkpoint in the output folder, if there is one (refused when the
    /// checkpoint's run had other parameters, grid, chain or solver settings:
    /// `checkpoint.json` beside it records them).
    #[arg(long)]
    pub resume: bool,
    /// `--accept-unconverged`: exit 0 even when the solve did not converge or its bounds are
    /// not certified.
    #[command(flatten)]
    pub accept: crate::args::AcceptArg,
    /// `--quiet`, `--out DIR`, `--force`.
    #[command(flatten)]
    pub output: crate::args::OutputArgs,
    /// The robust solve (`--robust`, `--robust-confidence`, `--robust-per-row`).
    #[command(flatten)]
    pub robust: super::robustness::RobustSolveArgs,
}

/// Parses a method name.
pub fn parse_method(s: &str) -> Result<Method, String> {
    match s {
        "fast" => Ok(Method::Fast),
        "reference" => Ok(Method::Reference),
        "gauss_seidel" | "gauss-seidel" | "gs" => Ok(Method::GaussSeidel),
        "policy_iteration" | "policy-iteration" | "pi" => Ok(Method::PolicyIteration),
        _ => Err(format!(
            "unknown method `{s}`: expected `fast`, `reference`, `gauss_seidel` or \
             `policy_iteration`"
        )),
    }
}

/// Parses a refinement indicator.
pub fn parse_indicator(s: &str) -> Result<sdcoc::refine::Indicator, String> {
    match s {
        "surplus" => Ok(sdcoc::refine::Indicator::Surplus),
        "residual" => Ok(sdcoc::refine::Indicator::Residual),
        _ => Err(format!(
            "unknown indicator `{s}`: expected `surplus` or `residual`"
        )),
    }
}

/// The goal of `--adapt-goal`: the starts of `suav accuracy`'s listed SOCs, `w_0` from the
/// mission's occupancy, the configuration's seed.
fn goal(cfg: &suav::Config, setup: &Setup) -> sdcoc::refine::Goal {
    let sim = &cfg.simulation;
    sdcoc::refine::Goal {
        starts: suav::accuracy::AccuracySettings::default()
            .soc0
            .iter()
            .map(|&s| vec![s, sim.m_fr0_g, sim.p_fc0_w])
            .collect(),
        initial: setup.initial_distribution(),
        runs: 20,
        max_steps: sim.max_steps,
        seed: sim.seed,
        floor: 0.01,
    }
}

/// Parses a split rule.
pub fn parse_split(s: &str) -> Result<sdcoc::refine::Split, String> {
    match s {
        "midpoint" => Ok(sdcoc::refine::Split::Midpoint),
        "graded" => Ok(sdcoc::refine::Split::Graded),
        "graded3" => Ok(sdcoc::refine::Split::Graded3),
        _ => Err(format!(
            "unknown split `{s}`: expected `midpoint`, `graded` or `graded3`"
        )),
    }
}

/// The `--adapt-marking` value.
pub fn parse_marking(s: &str) -> Result<sdcoc::refine::Marking, String> {
    match s {
        "global" => Ok(sdcoc::refine::Marking::Global),
        "per-axis" => Ok(sdcoc::refine::Marking::PerAxis),
        _ => Err(format!(
            "unknown marking `{s}`: expected `global` or `per-axis`"
        )),
    }
}

/// The refinable axes `[SOC, M_FR, P_FC]` from their names (empty: all).
fn refine_axes(names: &[String]) -> Result<Vec<bool>> {
    if names.is_empty() {
        return Ok(Vec::new());
    }
    let mut axes = vec![false; 3];
    for n in names {
        let k = match n.as_str() {
            "soc" => 0,
            "fuel" | "fuel_g" | "m_fr" => 1,
            "p_fc" | "pfc" => 2,
            _ => anyhow::bail!("--adapt-axes: unknown axis `{n}`: expected soc, fuel or p_fc"),
        };
        axes[k] = true;
    }
    Ok(axes)
}

/// Parses a storage precision.
pub fn parse_precision(s: &str) -> Result<Precision, String> {
    match s {
        "f64" => Ok(Precision::F64),
        "f32" => Ok(Precision::F32),
        _ => Err(format!("unknown precision `{s}`: expected `f64` or `f32`")),
    }
}

/// The command line's settings over the configuration's.
fn apply_flags(a: &SolveArgs, cfg: &mut suav::Config) {
    if let Some(d) = a.delta {
        cfg.solver.delta = d;
    }
    if let Some(e) = a.epsilon {
        cfg.solver.epsilon = e;
    }
    if let Some(m) = a.method {
        cfg.solver.method = m;
        cfg.solver.undiscounted_method = m;
    }
    if let Some(p) = a.precision {
        cfg.solver.precision = p;
    }
    if let Some(n) = a.max_iterations {
        cfg.solver.max_iterations = n;
    }
    if a.gamma_zero.gamma_zero {
        cfg.mission.gamma_zero = true;
    }
    a.source.apply(cfg);
}

/// Runs `suav solve`.
pub fn run(a: SolveArgs) -> Result<()> {
    let (out, quiet) = (a.output.out(), a.output.quiet());
    let mut cfg = load_config(a.config.path())?;
    apply_flags(&a, &mut cfg);
    let mut setup = match &a.mission {
        Some(dir) => {
            let (mission_cfg, mission, chain) = crate::folder::read_mission_dir(dir)?;
            cfg.mission = mission_cfg;
            cfg.validate().context("checking the settings")?;
            Setup::from_chain(&cfg, mission, chain)
                .with_context(|| format!("setting up the problem of {}", dir.display()))?
        }
        None => {
            cfg.validate().context("checking the settings")?;
            Setup::build(&cfg).context("building the mission and its chain")?
        }
    };
    for w in suav::mission::thin_chain_warnings(&setup.mission, &setup.chain, None) {
        if !quiet {
            eprintln!("warning: {w}");
        }
    }
    // A solve estimated beyond `solver.max_estimated_hours` is refused before its folder.
    suav::limits::check_solve(&setup, &cfg.solver).context("checking the solve's size")?;
    let mut inputs = crate::io::inputs_of(&cfg, a.config.path());
    inputs.extend(
        a.mission
            .iter()
            .map(|d| (d.clone(), "--mission".to_string())),
    );
    let st = crate::io::open_out(out, "solve", a.output.force(), inputs)?;
    st.check(&SOLUTION_FILES)?;
    let label = format!("solve delta={}", cfg.solver.delta);
    let robust = a.robust.solve(&cfg, &setup)?;
    let report = if let Some(r) = &robust {
        r.report.clone()
    } else if a.adapt_grid {
        if a.resume {
            anyhow::bail!("--resume does not apply to --adapt-grid (each round is a new solve)");
        }
        let rcfg = sdcoc::refine::RefineConfig {
            tolerance: a.adapt_tolerance,
            max_nodes: a.adapt_max_nodes,
            max_rounds: a.adapt_rounds,
            indicator: a.adapt_indicator,
            fraction: a.adapt_fraction,
            split: a.adapt_split,
            marking: a.adapt_marking,
            goal: a.adapt_goal.then(|| goal(&cfg, &setup)),
            refine_axes: refine_axes(&a.adapt_axes)?,
            ..sdcoc::refine::RefineConfig::default()
        };
        let (report, doc) = adapt(&cfg, &setup, &rcfg, &label, quiet)?;
        let axes = report.solution.grid.axes();
        cfg.grid = suav::grid::GridConfig::from_nodes(
            axes[0].points().to_vec(),
            axes[1].points().to_vec(),
            axes[2].points().to_vec(),
        );
        setup.grid = report.solution.grid.clone();
        write_atomic(
            &st.path().join(suav::refinement::REFINEMENT_FILE),
            &doc.to_bytes()?,
        )?;
        report
    } else {
        crate::folder::guard_checkpoint(&cfg, &setup, out, a.resume)?;
        solve_setup(&cfg, &setup, out, a.resume, &label, quiet)?
    };
    let extra = super::robustness::record_of(&robust)?;
    let written = write_solution_dir_with(st.path(), &cfg, &setup, &report, extra)?;
    let unverified = written.unverified.clone();
    st.commit(written.fingerprint, written.unverified)
        .with_context(|| format!("writing output folder {}", out.display()))?;
    let sol = &report.solution;
    if !quiet {
        eprintln!(
            "{}: {} after {} iterations, residual {:.3e}, {:.2} s{}; wrote {}",
            label,
            termination_text(sol),
            sol.iterations,
            sol.final_residual(),
            sol.seconds,
            report.bounds.map_or(String::new(), |b| format!(
                ", certified relative gap {:.1e}{}",
                b.rel_gap,
                if b.verified { "" } else { " (NOT verified)" }
            )),
            out.display()
        );
    }
    if !unverified.is_empty() && !a.accept.accept_unconverged {
        return Err(crate::io::Unverified(format!(
            "{label}: {}; the solution was written to {}, marked unverified (pass \
             --accept-unconverged to exit 0 with it)",
            unverified.join(", "),
            out.display()
        ))
        .into());
    }
    Ok(())
}

/// The files of a solution folder (refinement.json only with `--adapt-grid`).
pub const SOLUTION_FILES: [&str; 13] = [
    "solution.sdcoc",
    "value.npy",
    "policy.npy",
    "residuals.npy",
    "axis_0.npy",
    "axis_1.npy",
    "axis_2.npy",
    "config.toml",
    "mission.csv",
    "chain.json",
    "convergence.csv",
    "solve.json",
    "refinement.json",
];

/// "converged" or "NOT converged (iteration cap)".
pub fn termination_text(sol: &sdcoc::Solution) -> &'static str {
    match sol.termination {
        sdcoc::Termination::Converged => "converged",
        sdcoc::Termination::MaxIterations => "NOT converged (iteration cap)",
    }
}

/// The checkpoint and label of the solve under way, for the Ctrl-C handler.
static INTERRUPTED_SOLVE: std::sync::Mutex<Option<(PathBuf, String)>> = std::sync::Mutex::new(None);

/// On Ctrl-C (SIGINT) during this solve, says in one line whether the solve can be resumed
/// from `checkpoint` with `--resume`, then exits with 130 (the handler is installed once per
/// process; later solves only set the checkpoint it names).
fn say_resumable_on_interrupt(checkpoint: &Path, label: &str) {
    if let Ok(mut at) = INTERRUPTED_SOLVE.lock() {
        *at = Some((checkpoint.to_path_buf(), label.to_string()));
    }
    static INSTALL: std::sync::Once = std::sync::Once::new();
    INSTALL.call_once(|| {
        // Another handler already installed (none today) keeps its own behaviour.
        let _ = ctrlc::set_handler(|| {
            let at = INTERRUPTED_SOLVE.lock().ok().and_then(|a| a.clone());
            match at {
                Some((path, label)) if path.exists() => eprintln!(
                    "\ninterrupted: {label} can be resumed from {}: run the same `suav solve` \
                     command with --resume",
                    path.display()
                ),
                _ => eprintln!("\ninterrupted"),
            }
            std::process::exit(130);
        });
    });
}

/// Solves `setup` with the settings of `cfg` through sdcoc's [`sdcoc::solver::Executor`] on
/// [`Setup::instance`] (as the sweeps do), with certified bounds, checkpointing into `dir`
/// when the configuration asks for it, and resuming from that checkpoint when `resume` is set
/// and it exists.
pub fn solve_setup(
    cfg: &suav::Config,
    setup: &Setup,
    dir: &Path,
    resume: bool,
    label: &str,
    quiet: bool,
) -> Result<sdcoc::solver::Report> {
    let checkpoint = dir.join("checkpoint.sdcoc");
    let mut scfg = cfg.solver.to_sdcoc();
    if cfg.solver.checkpoint_every > 0 {
        scfg.checkpoint_every = cfg.solver.checkpoint_every;
        scfg.checkpoint_path = Some(checkpoint.clone());
    }
    scfg.clone()
        .check()
        .context("checking the solver settings")?;
    let estimate =
        suav::limits::check_solve(setup, &cfg.solver).context("checking the solve's size")?;
    if !quiet {
        eprintln!("{label}: estimated {estimate}");
    }
    let instance = setup.instance().context("value iteration")?;
    if cfg.solver.checkpoint_every > 0 {
        say_resumable_on_interrupt(&checkpoint, label);
    }
    let mut progress = SolveProgress::new(label, quiet);
    let start = if resume && checkpoint.exists() {
        sdcoc::solver::Start::Checkpoint(&checkpoint)
    } else {
        sdcoc::solver::Start::Zero
    };
    let report = sdcoc::solver::Executor::new(&instance, scfg)
        .start(start)
        .observe(&mut progress)
        .certified_bounds()
        .run()
        .context("value iteration")?;
    progress.finish();
    if let Ok(mut at) = INTERRUPTED_SOLVE.lock() {
        *at = None;
    }
    // Every command that solves says so when the value it goes on with is not verified (even
    // with --quiet: this is not progress).
    let converged = report.solution.termination == sdcoc::Termination::Converged;
    let verified = report.bounds.is_some_and(|b| b.verified);
    if !converged || !verified {
        eprintln!(
            "warning: {label}: {}{}; the values and the policy that follow are not verified",
            if converged {
                "converged"
            } else {
                "NOT converged (iteration cap)"
            },
            if verified {
                ""
            } else {
                ", bounds NOT certified"
            }
        );
    }
    Ok(report)
}

/// Solves `setup` on a grid refined automatically from its own ([`sdcoc::refine::refine`]);
/// returns the last solve's report and the `refinement.json` document
/// ([`RefinementDocument`]: the rounds, why it stopped, the settings and the total seconds).
pub fn adapt(
    cfg: &suav::Config,
    setup: &Setup,
    rcfg: &sdcoc::refine::RefineConfig,
    label: &str,
    quiet: bool,
) -> Result<(sdcoc::solver::Report, RefinementDocument)> {
    let t0 = std::time::Instant::now();
    let vi = ValueIteration::new(
        cfg.solver
            .to_sdcoc()
            .check()
            .context("checking the solver settings")?,
    );
    let mut progress = SolveProgress::new(label, quiet);
    let r = sdcoc::refine::refine(
        &vi,
        &setup.problem,
        &setup.grid,
        &setup.transitions,
        rcfg,
        &mut progress,
    )
    .context("refining the grid")?;
    progress.finish();
    let seconds = t0.elapsed().as_secs_f64();
    if !quiet {
        for (k, round) in r.rounds.iter().enumerate() {
            eprintln!(
                "  round {k}: grid {:?} ({} nodes), solve {:.2} s, largest indicator per axis {:?}, inserted {:?}",
                round.shape,
                round.n_nodes,
                round.solve_seconds,
                round
                    .max_indicator
                    .iter()
                    .map(|x| format!("{x:.3}"))
                    .collect::<Vec<_>>(),
                round.inserted
            );
        }
        eprintln!("  refinement stopped: {:?}, {seconds:.1} s in all", r.stop);
    }
    let doc = RefinementDocument::of(rcfg, &r, setup.grid.shape(), seconds);
    Ok((r.report, doc))
}

/// Writes a solution folder (see the module docs; [`suav::solution_dir`]) with its own
/// `manifest.json` (so a solution folder inside a larger run is read on its own too), and
/// returns that manifest (the solution's fingerprint, and why it is not verified).
pub fn write_solution_dir(
    dir: &Path,
    cfg: &suav::Config,
    setup: &Setup,
    report: &sdcoc::solver::Report,
) -> Result<suav::output::Manifest> {
    write_solution_dir_with(dir, cfg, setup, report, None)
}

/// [`write_solution_dir`] with `extra` (a key and its record) added to `solve.json`.
pub fn write_solution_dir_with(
    dir: &Path,
    cfg: &suav::Config,
    setup: &Setup,
    report: &sdcoc::solver::Report,
    extra: Option<(&str, serde_json::Value)>,
) -> Result<suav::output::Manifest> {
    let docs = suav::solution_dir::write_files_with(dir, cfg, setup, report, extra, &mut |p, b| {
        write_atomic(p, b).map_err(|e| std::io::Error::other(format!("{e:#}")))
    })
    .context("writing the solution")?;
    let mut manifest = suav::output::Manifest::of_tree(dir, "solve")
        .with_context(|| format!("hashing {}", dir.display()))?;
    manifest.fingerprint = Some(docs.fingerprint);
    manifest.unverified = docs.unverified;
    manifest
        .write(dir)
        .with_context(|| format!("writing the manifest of {}", dir.display()))?;
    Ok(manifest)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sdcoc::refine::Split;

    #[test]
    fn split_names_parse_and_an_unknown_one_names_the_choices() {
        assert_eq!(parse_split("midpoint"), Ok(Split::Midpoint));
        assert_eq!(parse_split("graded"), Ok(Split::Graded));
        assert_eq!(parse_split("graded3"), Ok(Split::Graded3));
        let e = parse_split("graded4").unwrap_err();
        assert!(e.contains("`graded4`") && e.contains("`graded3`"), "{e}");
    }
}
