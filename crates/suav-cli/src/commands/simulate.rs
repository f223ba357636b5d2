//! `suav simulate`: the lookahead policy of a solution in closed loop on the continuous model
//! (paper Section 5.3), `w` drawn from the chain or replayed from the mission.

use crate::folder::{Loaded, load_solution_dir, read_mission_samples};
use crate::io::write_atomic;
use anyhow::{Context, Result, bail};
use clap::Args;
use serde_json::json;
use std::path::{Path, PathBuf};
use suav::experiment::{self, ClosedLoop};
use suav::hybrid::Operating;

/// Arguments of `suav simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// A folder written by `suav solve`.
    #[arg(long)]
    pub solution: PathBuf,
    /// Initial SOC (default 0.8, scenario I).
    #[arg(long, default_value_t = 0.8)]
    pub soc0: f64,
    /// Initial hydrogen [g] (default: the configuration's, 6 g).
    #[arg(long)]
    pub mfr0: Option<f64>,
    /// Initial fuel cell power [W] (default: the configuration's, 0 W).
    #[arg(long)]
    pub pfc0: Option<f64>,
    /// Number of runs (default: the configuration's, 100).
    #[arg(long)]
    pub runs: Option<usize>,
    /// Seed of the random streams (default: the configuration's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Replay the mission's own (P_M, gamma) samples (from its start, repeated if the flight
    /// outlasts it) instead of drawing w from the chain: one deterministic run.
    #[arg(long)]
    pub replay: bool,
    /// Output folder (created if needed).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `suav simulate`.
pub fn run(a: SimulateArgs) -> Result<()> {
    let mut l = load_solution_dir(&a.solution)?;
    if let Some(r) = a.runs {
        l.cfg.simulation.runs = r;
    }
    if let Some(s) = a.seed {
        l.cfg.simulation.seed = s;
    }
    if let Some(m) = a.mfr0 {
        l.cfg.simulation.m_fr0_g = m;
    }
    if let Some(p) = a.pfc0 {
        l.cfg.simulation.p_fc0_w = p;
    }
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
    let init = experiment::initial_distribution(&l.chain, &l.cells);
    let result = if a.replay {
        let samples = read_mission_samples(&a.solution.join("mission.csv"))?;
        let reps = l.cfg.simulation.max_steps.div_ceil(samples.len()).max(1);
        let seq: Vec<Operating> = samples
            .iter()
            .copied()
            .cycle()
            .take(reps * samples.len())
            .collect();
        let states = experiment::states_of_samples(&l.chain, &l.cells, &seq);
        experiment::replay(&l.problem, &l.solution, x0, &seq, &states)?
    } else {
        experiment::closed_loop(&l.problem, &l.solution, x0, &init, &l.cfg.simulation, true)?
    };
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("creating output folder {}", a.out.display()))?;
    // A replay starts from the mission's first sample, not from the chain's occupancy: the
    // solver's prediction for that start is not computed.
    let predicted =
        (!a.replay).then(|| experiment::predicted_value_s(&l.problem, &l.solution, x0, &init));
    let dt = l.cfg.params.limits.time_step_s;
    // The flight against the data it was planned from: a mission shorter than the flight means
    // the chain is used beyond what it has seen.
    let n_samples = read_mission_samples(&a.solution.join("mission.csv"))?.len();
    let data_s = n_samples.saturating_sub(1) as f64 * dt;
    let mut warnings = Vec::new();
    let verification = solve_verification(&a.solution, &l.solution);
    if let Err(why) = &verification {
        warnings.push(format!(
            "the policy and its prediction come from a solve that {why}"
        ));
    }
    if result.mean_exit_s > data_s {
        warnings.push(format!(
            "the mission ({data_s:.0} s of data) is shorter than the flights it plans (mean \
             {:.0} s): the chain is used beyond the conditions it has seen",
            result.mean_exit_s
        ));
    }
    write_simulation(&a.out, &l, &result, x0, predicted, a.replay, &warnings)?;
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
            match &verification {
                Ok(()) => String::new(),
                Err(why) => format!(" ({why}: not a verified value)"),
            }
        );
    }
    if result.exit_s.iter().all(|&t| t <= dt) {
        println!(
            "  note: every run left the admissible set in its first step; this start cannot be flown"
        );
    }
    for w in &warnings {
        println!("  warning: {w}");
    }
    println!("wrote {}", a.out.display());
    Ok(())
}

/// Whether the folder's solve converged and its bounds were certified (from the solution and
/// `solve.json`); `Err` says what is missing.
fn solve_verification(dir: &Path, sol: &sdcoc::Solution) -> std::result::Result<(), String> {
    if sol.termination != sdcoc::Termination::Converged {
        return Err("did NOT converge (iteration cap)".into());
    }
    let doc = std::fs::read_to_string(dir.join("solve.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
    match doc.as_ref().map(|d| &d["bounds"]["verified"]) {
        Some(serde_json::Value::Bool(true)) => Ok(()),
        Some(serde_json::Value::Bool(false)) => Err("has bounds that are NOT verified".into()),
        _ => Err("has no certified bounds (solve.json gives none)".into()),
    }
}

/// Writes `runs.csv`, `trajectory.csv` (first run) and `simulation.json`.
pub fn write_simulation(
    out: &Path,
    l: &Loaded,
    r: &ClosedLoop,
    x0: [f64; 3],
    predicted: Option<f64>,
    replay: bool,
    warnings: &[String],
) -> Result<()> {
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
    let mut causes = std::collections::BTreeMap::new();
    for c in &r.exit_cause {
        *causes.entry(*c).or_insert(0usize) += 1;
    }
    let doc = json!({
        "tool": format!("suav {}", env!("CARGO_PKG_VERSION")),
        "x0": {"soc": x0[0], "m_fr_g": x0[1], "p_fc_w": x0[2]},
        "replay": replay,
        "runs": r.exit_s.len(),
        "seed": l.cfg.simulation.seed,
        "delta": l.solution.config.delta,
        "mean_exit_s": r.mean_exit_s,
        "std_exit_s": r.std_exit_s,
        "ci95_s": [r.ci95_s.0, r.ci95_s.1],
        "censored": r.mc.n_censored,
        "exit_causes": causes,
        "predicted_value_s": predicted,
        "predicted_is_exit_time": l.solution.config.delta == 1.0,
        "warnings": warnings,
    });
    write_atomic(
        &out.join("simulation.json"),
        &serde_json::to_vec_pretty(&doc)?,
    )?;
    Ok(())
}
