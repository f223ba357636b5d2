//! `suav mission`: build the Section 5.1 mission (speed trace, terrain, motor power) and count
//! the operating-variable Markov chain from it (eqs. 34-35); write `mission.csv` and
//! `chain.json` and print a summary.

use crate::io::{load_config, write_atomic};
use anyhow::{Context, Result};
use clap::Args;
use sdcoc::markov::EstimatedChain;
use std::io::Write;
use std::path::Path;
use suav::mission::Mission;
use suav::mission::flight::PowerCheck;

/// Arguments of `suav mission`.
#[derive(Debug, Args)]
#[command(
    mut_arg("config", |a| a.help("Configuration file (default: the paper's parameters and the \
        default mission)")),
    mut_arg("out", |a| a.help("Output folder for `mission.csv` and `chain.json` (created if \
        needed)")),
)]
pub struct MissionArgs {
    /// `--config`.
    #[command(flatten)]
    config: crate::args::ConfigArg,
    /// Where the mission comes from (default: the configuration's sources).
    #[command(flatten)]
    source: super::source::SourceArgs,
    /// `--gamma-zero`.
    #[command(flatten)]
    gamma_zero: crate::args::GammaZeroArg,
    /// `--out DIR` (for `mission.csv` and `chain.json`), `--force`.
    #[command(flatten)]
    output: crate::args::OutArgs,
}

pub use suav::solution_dir::mission_files;

/// Runs `suav mission`. Everything is read and computed before the output folder is touched,
/// so bad input leaves it as it was.
pub fn run(a: MissionArgs) -> Result<()> {
    let mut cfg = load_config(a.config.path())?;
    if a.gamma_zero.gamma_zero {
        cfg.mission.gamma_zero = true;
    }
    a.source.apply(&mut cfg);
    cfg.mission
        .check()
        .context("checking the [mission] configuration")?;
    let mission =
        Mission::from_config(&cfg.params, &cfg.mission).context("building the mission")?;
    let chain = mission
        .chain(&cfg.mission.chain)
        .context("estimating the Markov chain")?;
    let (csv_bytes, json, warnings) = mission_files(&cfg, &mission, &chain)?;
    let checks = power_checks(&cfg)?;

    let st = crate::io::open_out_of(
        &a.output.out,
        "mission",
        a.output.force,
        &cfg,
        a.config.path(),
    )?;
    let w = st.path();
    write_atomic(&w.join("mission.csv"), &csv_bytes)?;
    write_atomic(&w.join("chain.json"), &json)?;
    if !checks.is_empty() {
        write_power_checks(w, &checks)?;
    }
    crate::io::commit(st)?;
    print_summary(&a, &mission, &chain, &checks, &warnings)?;
    Ok(())
}

/// The model against each flight log of the sources that carries the battery's voltage and
/// current.
fn power_checks(cfg: &suav::Config) -> Result<Vec<PowerCheck>> {
    let mut checks = Vec::new();
    for src in &cfg.mission.sources {
        if let suav::mission::SourceSpec::Px4Ulog { path, segments, .. } = src {
            checks.extend(
                suav::mission::flight::log_power_checks(&cfg.params, &cfg.mission, path, *segments)
                    .with_context(|| format!("checking the model against {}", path.display()))?,
            );
        }
    }
    Ok(checks)
}

/// One check's entry of `model_vs_log.json`.
#[derive(serde::Serialize)]
struct PowerCheckEntry<'a> {
    source: &'a str,
    samples: usize,
    mean_modelled_w: f64,
    mean_measured_w: f64,
    bias_w: f64,
    rmse_w: f64,
    correlation: f64,
}

/// `model_vs_log.json` and the figure `model_vs_log` into `dir`.
fn write_power_checks(dir: &Path, checks: &[PowerCheck]) -> Result<()> {
    let stats: Vec<PowerCheckEntry<'_>> = checks
        .iter()
        .map(|c| PowerCheckEntry {
            source: &c.source,
            samples: c.t_s.len(),
            mean_modelled_w: c.mean_modelled_w,
            mean_measured_w: c.mean_measured_w,
            bias_w: c.bias_w,
            rmse_w: c.rmse_w,
            correlation: c.correlation,
        })
        .collect();
    write_atomic(
        &dir.join("model_vs_log.json"),
        &suav::solution_dir::json_bytes(&stats).context("serialising model_vs_log.json")?,
    )?;
    crate::figures::render_power_check(dir, checks).context("drawing model_vs_log")?;
    Ok(())
}

/// The mission's figures, its chain, the model checks and the warnings on standard output.
fn print_summary(
    a: &MissionArgs,
    mission: &Mission,
    chain: &EstimatedChain,
    checks: &[PowerCheck],
    warnings: &[String],
) -> Result<()> {
    let s = &mission.summary();
    let mut o = std::io::stdout().lock();
    for src in mission.sources() {
        writeln!(
            o,
            "mission: {src}{}",
            if s.gamma_zero { ", gamma = 0" } else { "" }
        )?;
    }
    writeln!(
        o,
        "  duration            {:.0} s ({} samples)",
        s.duration_s, s.n_samples
    )?;
    writeln!(
        o,
        "  distance            {:.1} km{}",
        s.distance_m / 1e3,
        match (s.profile_length_m > 0.0, s.back_and_forth) {
            (false, _) => String::new(),
            (true, false) => format!(" (profile {:.1} km)", s.profile_length_m / 1e3),
            (true, true) => format!(
                " (profile {:.1} km, flown back and forth: {} passes)",
                s.profile_length_m / 1e3,
                s.profile_passes
            ),
        }
    )?;
    writeln!(
        o,
        "  airspeed            mean {:.2} m/s, {:.2} to {:.2} m/s",
        s.mean_speed_mps, s.speed_range_mps.0, s.speed_range_mps.1
    )?;
    writeln!(
        o,
        "  motor power         mean {:.1} W, max {:.1} W (min {:.1} W)",
        s.mean_motor_power_w, s.max_motor_power_w, s.min_motor_power_w
    )?;
    writeln!(
        o,
        "  climb angle         {:.2} to {:.2} deg",
        s.gamma_range_deg.0, s.gamma_range_deg.1
    )?;
    writeln!(
        o,
        "  chain               {} cells, {} occupied, {} rows given a self-loop ({} of them occupied)",
        chain.cells().len(),
        chain.occupied_cells(),
        chain.self_loop_rows().len(),
        chain.occupied_self_loop_rows().len()
    )?;
    for c in checks {
        writeln!(
            o,
            "  model vs log        modelled P_M mean {:.1} W, measured V I mean {:.1} W: bias {:+.1} W, RMSE {:.1} W, r = {:.2} ({} s)",
            c.mean_modelled_w,
            c.mean_measured_w,
            c.bias_w,
            c.rmse_w,
            c.correlation,
            c.t_s.len()
        )?;
    }
    for w in warnings {
        writeln!(o, "  warning: {w}")?;
    }
    writeln!(
        o,
        "wrote {} and {}",
        a.output.out.join("mission.csv").display(),
        a.output.out.join("chain.json").display()
    )?;
    Ok(())
}
