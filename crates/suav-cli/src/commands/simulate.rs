//! `suav simulate`: the lookahead policy of a solution in closed loop on the continuous model
//! (paper Section 5.3), `w` drawn from the chain or replayed from the mission.

use crate::folder::{
    Loaded, load_solution_dir, mismatch_text, read_mission_dir, read_mission_samples,
    warn_unverified,
};
use crate::io::write_atomic;
use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::{Path, PathBuf};
use suav::experiment::{self, ClosedLoop, MissionFlown, SimulationRecord};
use suav::output::Fingerprint;
use suav::robustness::PredictionUncertainty;
use suav::solution_dir::json_bytes;

/// Arguments of `suav simulate`.
#[derive(Debug, Args)]
#[command(mut_arg("config", |a| a.help("A configuration whose `[simulation]` settings to fly \
    with; refused unless its parameters, grid, chain (its mission) and solver settings are \
    those the solution was computed with (default: the solution folder's own configuration)")))]
pub struct SimulateArgs {
    /// `--solution`: the folder flown.
    #[command(flatten)]
    pub solution: crate::args::SolutionArg,
    /// Initial SOC (default 0.8, scenario I).
    #[arg(long, default_value_t = 0.8, allow_negative_numbers = true)]
    pub soc0: f64,
    /// Initial hydrogen [g] (default: the configuration's, 6 g).
    #[arg(long, allow_negative_numbers = true)]
    pub mfr0: Option<f64>,
    /// Initial fuel cell power [W] (default: the configuration's, 0 W).
    #[arg(long, allow_negative_numbers = true)]
    pub pfc0: Option<f64>,
    /// `--runs`.
    #[command(flatten)]
    pub runs: crate::args::RunsArg,
    /// `--seed`.
    #[command(flatten)]
    pub seed: crate::args::SeedArg,
    /// Replay the mission's own (P_M, gamma) samples (from its start, repeated if the flight
    /// outlasts it) instead of drawing w from the chain: one deterministic run.
    #[arg(long)]
    pub replay: bool,
    /// `--config`: a configuration whose `[simulation]` settings to fly with (default: the
    /// solution folder's own configuration).
    #[command(flatten)]
    pub config: crate::args::ConfigArg,
    /// Fly in the mission of this folder (written by `suav mission`) instead of the solution's
    /// own: its samples with --replay, else w drawn from its chain (the policy sees the cell of
    /// its own chain each drawn representative falls in); refused unless its chain is the
    /// solution's, or --other-mission is given.
    #[arg(long, value_name = "DIR")]
    pub mission: Option<PathBuf>,
    /// Fly the policy in the mission of --mission although its chain is not the one the
    /// solution was computed for (a robustness study); recorded in simulation.json.
    #[arg(long, requires = "mission")]
    pub other_mission: bool,
    /// The controller flown (not with --replay): the in-memory lookahead or an export of it.
    #[arg(long, value_enum, default_value_t, conflicts_with = "replay")]
    pub policy: crate::commands::export::PolicyArg,
    /// `--out DIR`, `--force`.
    #[command(flatten)]
    pub output: crate::args::OutArgs,
    /// Also compute the prediction's uncertainty from the chain's counts (a solution at delta =
    /// 1, runs drawn from the chain): the policy's robust lower bound at 95% and its spread
    /// over 20 posterior samples of the chain, one evaluation of the policy each (seconds on
    /// the small grid, more on the paper's: docs/robustness.md).
    #[arg(long)]
    pub uncertainty: bool,
}

/// Runs `suav simulate`.
pub fn run(a: SimulateArgs) -> Result<()> {
    let mut l = load_solution_dir(&a.solution.solution)?;
    let unverified = warn_unverified(&a.solution.solution, &l);
    let (other_mission, other_chain) = apply_settings(&a, &mut l)?;
    let x0 = start_state(&a, &l)?;
    let mission_csv = match &a.mission {
        Some(dir) => dir.join("mission.csv"),
        None => a.solution.solution.join("mission.csv"),
    };
    let init = experiment::initial_distribution(&l.chain, &l.cells);
    let result = fly(&a, &l, x0, &init, &mission_csv, other_chain.as_ref())?;
    let st = crate::io::open_out(&a.output.out, "simulate", a.output.force, inputs(&a))?;
    // A replay starts from the mission's first sample, not from the chain's occupancy: the
    // solver's prediction for that start is not computed.
    let predicted =
        (!a.replay).then(|| experiment::predicted_value_s(&l.problem, &l.solution, x0, &init));
    // The error bars are on the expected flight time: a solution at delta = 1 only.
    let uncertainty = match predicted {
        Some(_) if a.uncertainty && l.solution.config.delta == 1.0 => Some(
            suav::robustness::prediction_uncertainty(
                &l,
                x0,
                &suav::robustness::PredictionSettings {
                    seed: l.cfg.simulation.seed,
                    ..Default::default()
                },
            )
            .context("the prediction's uncertainty from the chain's counts")?,
        ),
        _ => None,
    };
    let n_samples = read_mission_samples(&mission_csv)?.len();
    let warnings = flight_warnings(&l, &unverified, other_mission.as_ref(), &result, n_samples);
    write_simulation_with(
        st.path(),
        &l,
        &result,
        x0,
        predicted,
        &Flight {
            replay: a.replay,
            warnings: &warnings,
            mission: other_mission.as_ref(),
            policy: &policy_name(a.policy),
        },
        uncertainty.as_ref(),
    )?;
    crate::io::commit(st)?;
    print_result(
        &a,
        &l,
        &result,
        x0,
        (predicted, uncertainty.as_ref()),
        &unverified,
        &warnings,
    );
    Ok(())
}

/// The solution's simulation settings as the run flies them: `--config`'s `[simulation]`
/// (checked against the solution), then `--runs`, `--seed`, `--mfr0` and `--pfc0`; checks
/// `--mission` against the solution and returns what `simulation.json` records about it, and
/// its chain.
fn apply_settings(
    a: &SimulateArgs,
    l: &mut Loaded,
) -> Result<(Option<MissionFlown>, Option<sdcoc::markov::EstimatedChain>)> {
    if let Some(path) = &a.config.config {
        let c = crate::io::load_config(Some(path))?;
        check_config(l, &a.solution.solution, &c, path)?;
        l.cfg.simulation = c.simulation;
    }
    let (other_mission, other_chain) = match &a.mission {
        Some(dir) => {
            let (m, chain) = check_mission(l, &a.solution.solution, dir, a.other_mission)?;
            (Some(m), Some(chain))
        }
        None => (None, None),
    };
    let sim = &mut l.cfg.simulation;
    if let Some(r) = a.runs.runs {
        sim.runs = r;
    }
    if let Some(s) = a.seed.seed {
        sim.seed = s;
    }
    if let Some(m) = a.mfr0 {
        sim.m_fr0_g = m;
    }
    if let Some(p) = a.pfc0 {
        sim.p_fc0_w = p;
    }
    Ok((other_mission, other_chain))
}

/// The start state `(SOC_0, M_FR,0, P_FC,0)`, checked with the simulation settings.
fn start_state(a: &SimulateArgs, l: &Loaded) -> Result<[f64; 3]> {
    if !a.soc0.is_finite() {
        bail!("--soc0 {}: expected a finite number", a.soc0);
    }
    l.cfg
        .simulation
        .check()
        .context("checking the simulation settings")?;
    let x0 = [a.soc0, l.cfg.simulation.m_fr0_g, l.cfg.simulation.p_fc0_w];
    suav::settings::check_start_state(&l.cfg.params, x0)
        .context("the start state (--soc0, --mfr0, --pfc0)")?;
    Ok(x0)
}

/// The flights: the mission of `mission_csv` replayed (`--replay`), `w` drawn from another
/// mission's chain (`--mission` without `--replay`), or from the solution's chain with `w_0`
/// from `init`, flown by the policy of `--policy`.
fn fly(
    a: &SimulateArgs,
    l: &Loaded,
    x0: [f64; 3],
    init: &[f64],
    mission_csv: &Path,
    other_chain: Option<&sdcoc::markov::EstimatedChain>,
) -> Result<ClosedLoop> {
    if (a.replay || other_chain.is_some())
        && a.policy != crate::commands::export::PolicyArg::InMemory
    {
        bail!(
            "--policy {:?}: an exported policy is flown in the solution's own chain only; \
             --replay and --mission fly the in-memory policy (leave out --policy)",
            a.policy
        );
    }
    Ok(if a.replay {
        let samples = read_mission_samples(mission_csv)?;
        experiment::replay_mission(
            &l.problem,
            &l.solution,
            &l.chain,
            &l.cells,
            x0,
            &samples,
            l.cfg.simulation.max_steps,
        )?
    } else if let Some(chain) = other_chain {
        let flown = experiment::FlownChain::new(&l.cfg, &l.chain, &l.cells, chain)?;
        experiment::closed_loop_in(&l.problem, &l.solution, &flown, x0, &l.cfg.simulation, true)?
    } else {
        crate::commands::export::closed_loop(a.policy, l, x0, init, &l.cfg.simulation)?
    })
}

/// The folders a simulation reads, which its output may not overwrite.
fn inputs(a: &SimulateArgs) -> Vec<(PathBuf, String)> {
    let mut inputs = vec![(a.solution.solution.clone(), "--solution".to_string())];
    inputs.extend(
        a.config
            .config
            .iter()
            .map(|p| (p.clone(), "--config".to_string())),
    );
    inputs.extend(
        a.mission
            .iter()
            .map(|p| (p.clone(), "--mission".to_string())),
    );
    inputs
}

/// What the run warns about: an unverified solution, another mission than the solution's, a
/// flight longer than the mission's `n_samples` samples.
fn flight_warnings(
    l: &Loaded,
    unverified: &[String],
    other_mission: Option<&MissionFlown>,
    result: &ClosedLoop,
    n_samples: usize,
) -> Vec<String> {
    let mut warnings = Vec::new();
    if !unverified.is_empty() {
        warnings.push(format!(
            "the policy and its prediction come from a solve that {}",
            unverified.join(", ")
        ));
    }
    if let Some(m) = other_mission
        && !m.same_chain
    {
        warnings.push(format!(
            "flown in another mission than the one it was solved for ({}, --other-mission)",
            m.folder
        ));
    }
    let dt = l.cfg.params.limits.time_step_s;
    warnings.extend(experiment::beyond_data_warning(
        n_samples,
        dt,
        result.mean_exit_s,
    ));
    warnings
}

/// The flights' summary on standard output: the mean exit time, the prediction, the notes
/// and the warnings.
fn print_result(
    a: &SimulateArgs,
    l: &Loaded,
    result: &ClosedLoop,
    x0: [f64; 3],
    (predicted, uncertainty): (Option<f64>, Option<&PredictionUncertainty>),
    unverified: &[String],
    warnings: &[String],
) {
    println!(
        "{} run(s) from SOC {}, M_FR {} g, P_FC {} W{}: mean exit {:.1} s, 95% CI [{:.1}, {:.1}] s{}",
        result.exit_s.len(),
        x0[0],
        x0[1],
        x0[2],
        if a.replay { " (mission replayed)" } else { "" },
        result.mean_exit_s,
        result.ci95_s.0,
        result.ci95_s.1,
        if result.mc.n_censored > 0 {
            format!(", {} censored", result.mc.n_censored)
        } else {
            String::new()
        }
    );
    if let (Some(p), true) = (predicted, l.solution.config.delta == 1.0) {
        println!(
            "  predicted by the solver, V(x0) over the w0 distribution: {p:.1} s{}",
            if unverified.is_empty() {
                String::new()
            } else {
                format!(" ({}: not a verified value)", unverified.join(", "))
            }
        );
    }
    if let Some(u) = uncertainty {
        println!("  {}", uncertainty_text(u, Some(result.mean_exit_s)));
    }
    let dt = l.cfg.params.limits.time_step_s;
    if result.exit_s.iter().all(|&t| t <= dt) {
        println!(
            "  note: every run left the admissible set in its first step; this start cannot be flown"
        );
    }
    for w in warnings {
        println!("  warning: {w}");
    }
    println!("wrote {}", a.output.out.display());
}

/// Refuses a `--config` whose parameters, grid, chain (its mission) or solver settings are not
/// those the solution in `dir` was computed with, naming what differs.
fn check_config(l: &Loaded, dir: &Path, c: &suav::Config, path: &Path) -> Result<()> {
    c.validate()
        .with_context(|| format!("checking {}", path.display()))?;
    let setup = suav::experiment::Setup::build(c)
        .with_context(|| format!("{}: building its mission and chain", path.display()))?;
    let scfg = c.solver.to_sdcoc();
    let here = Fingerprint::of(&c.params, &setup.grid, &setup.transitions, &scfg);
    let stored = l
        .manifest
        .fingerprint
        .as_ref()
        .context("the solution has no fingerprint")?;
    let parts = stored.differences(&here);
    if !parts.is_empty() {
        bail!(
            "--config {}: {}, from those the solution in {} was computed with; simulate it with \
             its own configuration (leave out --config), or solve again with this one{}",
            path.display(),
            mismatch_text(
                &parts,
                (&l.cfg.params, &c.params),
                (&l.cfg.solver.to_sdcoc(), &scfg)
            ),
            dir.display(),
            if parts.contains(&"chain") {
                " (the chain comes from the mission: to fly the policy in another one, build it \
                 with `suav mission` and pass --mission DIR --other-mission, with --replay to fly its \
                 samples)"
            } else {
                ""
            }
        );
    }
    Ok(())
}

/// Checks the mission folder of `--mission` against the solution: its chain must be the one
/// the solution was computed for, unless `other` (`--other-mission`); returns what
/// `simulation.json` records about it, and the chain.
fn check_mission(
    l: &Loaded,
    dir: &Path,
    mdir: &Path,
    other: bool,
) -> Result<(MissionFlown, sdcoc::markov::EstimatedChain)> {
    let (_, mission, chain) = read_mission_dir(mdir)?;
    let (_, transitions) = suav::experiment::occupied_subchain(&chain)
        .with_context(|| format!("{}: its chain", mdir.display()))?;
    let here = Fingerprint::of(
        &l.cfg.params,
        &l.solution.grid,
        &transitions,
        &l.cfg.solver.to_sdcoc(),
    );
    let same = l
        .manifest
        .fingerprint
        .as_ref()
        .is_some_and(|f| f.chain == here.chain);
    if !same && !other {
        bail!(
            "--mission {}: the chain differs from the one the solution in {} was computed for \
             (another mission); pass --other-mission to fly the policy in it on purpose",
            mdir.display(),
            dir.display()
        );
    }
    let record = MissionFlown {
        folder: mdir.display().to_string(),
        fingerprint_sha256: mission.fingerprint(),
        same_chain: same,
        other_mission: other,
    };
    Ok((record, chain))
}

/// How a simulation was flown, besides its numbers (recorded in `simulation.json`).
#[derive(Clone, Copy)]
pub struct Flight<'a> {
    /// The mission's samples replayed (not drawn from the chain).
    pub replay: bool,
    /// The warnings said on the terminal.
    pub warnings: &'a [String],
    /// The mission of `--mission`, when one was given.
    pub mission: Option<&'a MissionFlown>,
    /// The controller flown (`--policy`'s name).
    pub policy: &'a str,
}

/// The prediction's uncertainty in one line: the policy's value, the posterior interval and
/// mean, the robust lower bound, and beside them the Monte Carlo mean `flown_s` when given;
/// or why it is unavailable.
pub fn uncertainty_text(u: &PredictionUncertainty, flown_s: Option<f64>) -> String {
    match u {
        PredictionUncertainty::Available(p) => format!(
            "prediction from the chain's counts ({} posterior samples, {} transitions over {} \
             rows): policy evaluated {:.1} s, posterior mean {:.1} s, 95% interval [{:.1}, \
             {:.1}] s; robust lower bound {:.1} s at {:.0}% (all rows at once){}{}",
            p.samples,
            p.counts.transitions,
            p.counts.counted_rows,
            p.nominal_s,
            p.posterior_mean_s,
            p.posterior_q025_s,
            p.posterior_q975_s,
            p.robust_lower_s,
            100.0 * p.confidence,
            flown_s.map_or_else(String::new, |m| format!("; Monte Carlo mean {m:.1} s")),
            if p.converged {
                ""
            } else {
                " (an evaluation stopped at the iteration cap)"
            }
        ),
        PredictionUncertainty::Unavailable { reason } => {
            format!("the prediction's uncertainty is unavailable (not zero): {reason}")
        }
    }
}

/// Writes `runs.csv`, `trajectory.csv` (first run) and `simulation.json` (with the mission
/// flown, when `--mission` gave one), without the prediction's uncertainty.
pub fn write_simulation(
    out: &Path,
    l: &Loaded,
    r: &ClosedLoop,
    x0: [f64; 3],
    predicted: Option<f64>,
    flight: &Flight<'_>,
) -> Result<()> {
    write_simulation_with(out, l, r, x0, predicted, flight, None)
}

/// [`write_simulation`] with the prediction's uncertainty, when it was computed.
pub fn write_simulation_with(
    out: &Path,
    l: &Loaded,
    r: &ClosedLoop,
    x0: [f64; 3],
    predicted: Option<f64>,
    flight: &Flight<'_>,
    uncertainty: Option<&PredictionUncertainty>,
) -> Result<()> {
    let Flight {
        replay,
        warnings,
        mission,
        policy,
    } = *flight;
    let mut runs = csv::Writer::from_writer(Vec::new());
    runs.write_record(["run", "exit_s", "cause"])?;
    for (k, (t, c)) in r.exit_s.iter().zip(&r.exit_cause).enumerate() {
        runs.write_record(&[k.to_string(), format!("{t}"), c.to_string()])?;
    }
    write_atomic(&out.join("runs.csv"), &runs.into_inner()?)?;
    let mut tw = csv::Writer::from_writer(Vec::new());
    for row in &r.first_run {
        tw.serialize(row)?;
    }
    write_atomic(&out.join("trajectory.csv"), &tw.into_inner()?)?;
    let mut exit_causes = std::collections::BTreeMap::new();
    for c in &r.exit_cause {
        *exit_causes.entry(c.to_string()).or_insert(0usize) += 1;
    }
    let doc = SimulationRecord {
        tool: format!("suav {}", env!("CARGO_PKG_VERSION")),
        x0: x0.into(),
        replay,
        runs: r.exit_s.len(),
        seed: l.cfg.simulation.seed,
        delta: l.solution.config.delta,
        mean_exit_s: r.mean_exit_s,
        std_exit_s: r.std_exit_s,
        ci95_s: [r.ci95_s.0, r.ci95_s.1],
        censored: r.mc.n_censored,
        exit_causes,
        predicted_value_s: predicted,
        predicted_is_exit_time: l.solution.config.delta == 1.0,
        warnings: warnings.to_vec(),
        solution_verified: l.manifest.unverified.is_empty(),
        solution_fingerprint: l.manifest.fingerprint.clone(),
        mission: mission.cloned(),
        policy: policy.to_string(),
        prediction_uncertainty: uncertainty.cloned(),
    };
    write_atomic(&out.join("simulation.json"), &json_bytes(&doc)?)?;
    Ok(())
}

/// The name of `--policy` as given on the command line (`in-memory`, `table`, ...).
fn policy_name(p: crate::commands::export::PolicyArg) -> String {
    clap::ValueEnum::to_possible_value(&p)
        .map_or_else(|| format!("{p:?}"), |v| v.get_name().to_string())
}
