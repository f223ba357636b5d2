//! `suav accuracy`: the predicted flight time against the closed loop, for the paper's
//! uniform grid and the tool's default grid side by side (see `suav::accuracy`).
//!
//! Solves `delta = 1` on each grid (`solve_<grid>/`, solution folders), flies the policy from
//! SOC_0 = 0.205, 0.21, 0.25, 0.3, ..., 0.8 (M_FR,0 and P_FC,0 of the configuration) and from
//! random starts over G, and writes `accuracy.json`, `accuracy.md` and
//! `figures/accuracy_exit_time.*`.

use super::solve::{solve_setup, write_solution_dir};
use crate::io::{load_config, write_atomic};
use anyhow::{Context, Result};
use clap::Args;
use std::fmt::Write as _;
use std::path::Path;
use suav::accuracy::{AccuracyReport, AccuracySettings, Estimator, grid_accuracy};
use suav::experiment::Setup;
use suav::grid::GridConfig;

/// Arguments of `suav accuracy`.
#[derive(Debug, Args)]
#[command(
    mut_arg("config", |a| a.help("Configuration file (default: the tool's defaults). Its grid \
        is the one studied beside the paper's uniform grid")),
    mut_arg("quick", |a| a.help("Coarser grids, 20 runs and 4 random starts (for tests)")),
)]
pub struct AccuracyArgs {
    /// `--config`: its grid is the one studied beside the paper's uniform grid.
    #[command(flatten)]
    pub config: crate::args::ConfigArg,
    // `--runs` defaults to 200 per start, not the configuration's: not `crate::args::RunsArg`.
    /// Monte Carlo runs per start (default 200).
    #[arg(long, default_value_t = 200)]
    pub runs: usize,
    /// `--seed`.
    #[command(flatten)]
    pub seed: crate::args::SeedArg,
    /// Number of random starts over G, besides the listed SOCs (default 20).
    #[arg(long, default_value_t = 20)]
    pub random_starts: usize,
    /// The estimator of the closed-loop mean the prediction is tested against: the
    /// control-variate estimate (the same expectation, much less variance) or the plain
    /// sample mean; the plain mean is reported beside the control variate's either way.
    #[arg(long, value_enum, default_value = "control-variate")]
    pub estimator: EstimatorArg,
    /// `--quick`: coarser grids, 20 runs and 4 random starts (for tests).
    #[command(flatten)]
    pub quick: crate::args::QuickArg,
    /// Where the mission comes from (default: the configuration's sources).
    #[command(flatten)]
    pub source: super::source::SourceArgs,
    /// Exit status of unverified solves on the way.
    #[command(flatten)]
    pub accept: crate::args::AcceptArg,
    /// `--quiet`, `--out DIR`, `--force`.
    #[command(flatten)]
    pub output: crate::args::OutputArgs,
}

/// `--estimator`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum EstimatorArg {
    /// Exit times minus the martingale of the solver's value along each run.
    ControlVariate,
    /// The sample mean of the exit times.
    Plain,
}

impl From<EstimatorArg> for Estimator {
    fn from(e: EstimatorArg) -> Self {
        match e {
            EstimatorArg::ControlVariate => Estimator::ControlVariate,
            EstimatorArg::Plain => Estimator::Plain,
        }
    }
}

/// The grids compared: the paper's uniform grid and the configuration's (when they differ),
/// each with the `--quick` coarsening applied to both alike.
pub fn grids(cfg: &suav::Config, quick: bool) -> Vec<(String, GridConfig)> {
    let mut paper = GridConfig::paper();
    let mut own = cfg.grid.clone();
    if quick {
        for g in [&mut paper, &mut own] {
            let mut c = suav::Config {
                grid: g.clone(),
                ..suav::Config::paper()
            };
            suav::protocol::quick(&mut c);
            *g = c.grid;
        }
    }
    let mut out = vec![("paper".to_string(), paper.clone())];
    if own != paper {
        let name = if cfg.grid == GridConfig::default() {
            "default"
        } else {
            "configured"
        };
        out.push((name.to_string(), own));
    }
    out
}

/// Flies the accuracy study on each grid. A grid whose `delta = 1` solve is given in `solved`
/// (by name; `suav reproduce` has solved them already) uses it; the others are solved into
/// `out/solve_<name>/`.
pub fn study(
    cfg: &suav::Config,
    setup: &Setup,
    grids: &[(String, GridConfig)],
    solved: &[(&str, &sdcoc::solver::Report)],
    settings: &AccuracySettings,
    out: &Path,
    quiet: bool,
) -> Result<AccuracyReport> {
    let mut entries = Vec::new();
    for (name, g) in grids {
        let mut c = cfg.clone();
        c.grid = g.clone();
        c.solver.delta = 1.0;
        c.validate()
            .with_context(|| format!("checking the {name} grid"))?;
        let mut s = setup.clone();
        s.grid = g.grid(&c.params)?;
        let own;
        let report = match solved.iter().find(|(n, _)| n == name) {
            Some((_, r)) => *r,
            None => {
                let dir = out.join(format!("solve_{name}"));
                std::fs::create_dir_all(&dir)?;
                let label = format!("solve delta=1 ({name} grid, {} nodes)", s.grid.n_nodes());
                own = solve_setup(&c, &s, &dir, false, &label, quiet)?;
                write_solution_dir(&dir, &c, &s, &own)?;
                &own
            }
        };
        let acc = grid_accuracy(name, &c, &s, report, settings, &c.simulation)
            .with_context(|| format!("flying the {name} grid's policy"))?;
        if !quiet {
            eprintln!(
                "  {name} grid: {} nodes, {:.1} s; prediction inside the widened interval from {}/{} listed and {}/{} random starts",
                acc.nodes,
                acc.solve_seconds,
                acc.listed_inside,
                settings.soc0.len(),
                acc.random_inside,
                settings.random_starts
            );
        }
        entries.push(acc);
    }
    Ok(AccuracyReport {
        settings: settings.clone(),
        simulation: cfg.simulation.clone(),
        grids: entries,
    })
}

/// The tables of `accuracy.md`.
pub fn markdown(r: &AccuracyReport) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "## Accuracy of the predicted flight time (delta = 1, {} runs per start)\n",
        r.simulation.runs
    );
    let _ = writeln!(
        md,
        "Predicted V(x0) beside the closed-loop mean and its 95% interval; **in** when the \
         prediction is inside the interval widened by {}% on each side. Starts at M_FR,0 = {} g, \
         P_FC,0 = {} W.\n\n{}\n",
        100.0 * r.settings.widen,
        r.simulation.m_fr0_g,
        r.simulation.p_fc0_w,
        estimator_text(r.settings.estimator)
    );
    table_head(&mut md, r, "| SOC_0 |", "|---|");
    let n_listed = r.settings.soc0.len();
    for k in 0..n_listed {
        let soc0 = r.grids.first().map_or(f64::NAN, |g| g.starts[k].x0[0]);
        let _ = write!(md, "| {soc0} |");
        start_cells(&mut md, r, k);
    }
    let n_random = r.grids.first().map_or(0, |g| g.starts.len() - n_listed);
    if n_random > 0 {
        let _ = writeln!(
            md,
            "\nRandom starts over G (seed {}): q is the share of the initial w_0 for which the \
             start is admissible; the runs are flown from those and the mean and interval are q \
             times theirs (the others end at t = 0).\n",
            r.settings.random_seed
        );
        table_head(
            &mut md,
            r,
            "| SOC_0 | M_FR,0 [g] | P_FC,0 [W] | q |",
            "|---|---|---|---|",
        );
        for k in n_listed..n_listed + n_random {
            let first = &r.grids[0].starts[k];
            let _ = write!(
                md,
                "| {:.3} | {:.2} | {:.0} | {:.2} |",
                first.x0[0], first.x0[1], first.x0[2], first.admissible_share
            );
            start_cells(&mut md, r, k);
        }
    }
    let _ = writeln!(
        md,
        "\n| grid | axes | nodes | solve [s] | certified gap | listed starts in | random starts in | largest error, random starts | mean SOC at exit from 0.8 | variance ratio, median (range) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for g in &r.grids {
        let soc_exit = g
            .starts
            .iter()
            .find(|s| !s.random && s.x0[0] == 0.8)
            .map_or("—".to_string(), |s| format!("{:.3}", s.mean_soc_at_exit));
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.2} | {} | {}/{} | {}/{} | {:.1}% | {soc_exit} | {} |",
            g.name,
            g.description,
            g.nodes,
            g.solve_seconds,
            g.certified_rel_gap
                .map_or("—".to_string(), |x| format!("{x:.1e}")),
            g.listed_inside,
            n_listed,
            g.random_inside,
            r.settings.random_starts,
            100.0 * g.random_max_rel_error,
            variance_ratios(g),
        );
    }
    md
}

/// The median and range of a grid's variance ratios ("—" without any).
fn variance_ratios(g: &suav::accuracy::GridAccuracy) -> String {
    let mut v: Vec<f64> = g.starts.iter().filter_map(|s| s.variance_ratio).collect();
    if v.is_empty() {
        return "—".into();
    }
    v.sort_by(f64::total_cmp);
    format!(
        "{:.0} ({:.1} to {:.0})",
        v[v.len() / 2],
        v[0],
        v[v.len() - 1]
    )
}

/// What the closed-loop column is, in words.
fn estimator_text(e: Estimator) -> &'static str {
    match e {
        Estimator::Plain => "Closed loop: the sample mean of the runs' exit times.",
        Estimator::ControlVariate => {
            "Closed loop: the control-variate estimate (each run's exit time minus the \
             martingale of the solver's value along the run, `sdcoc::montecarlo::control_variate`): \
             the same expectation as the plain sample mean whatever the value is, with less \
             variance; the plain mean and its interval are in the `plain` column, and the \
             variance ratio (plain over control variate) in the last table."
        }
    }
}

/// A table's header: the given first columns, then predicted, closed loop and error per grid.
fn table_head(md: &mut String, r: &AccuracyReport, head: &str, rule: &str) {
    let (mut head, mut rule) = (head.to_string(), rule.to_string());
    for g in &r.grids {
        let _ = write!(
            head,
            " {0}: predicted [s] | {0}: closed loop [s] | {0}: error |",
            g.name
        );
        rule.push_str("---|---|---|");
        if r.settings.estimator != Estimator::Plain {
            let _ = write!(head, " {0}: plain [s] |", g.name);
            rule.push_str("---|");
        }
    }
    let _ = writeln!(md, "{head}\n{rule}");
}

/// Start `k`'s cells for every grid, and the end of the row.
fn start_cells(md: &mut String, r: &AccuracyReport, k: usize) {
    for g in &r.grids {
        let s = &g.starts[k];
        let err = if s.mean_s > 0.0 {
            format!("{:+.1}%", 100.0 * (s.predicted_s - s.mean_s) / s.mean_s)
        } else {
            "—".to_string()
        };
        let _ = write!(
            md,
            " {:.0} | {:.0} [{:.0}, {:.0}] | {err}{} |",
            s.predicted_s,
            s.mean_s,
            s.ci95_s[0],
            s.ci95_s[1],
            if s.inside { " in" } else { " **out**" }
        );
        if r.settings.estimator != Estimator::Plain {
            match (s.plain_mean_s, s.plain_ci95_s) {
                (Some(m), Some([lo, hi])) => {
                    let _ = write!(md, " {m:.0} [{lo:.0}, {hi:.0}] |");
                }
                _ => md.push_str(" — |"),
            }
        }
    }
    md.push('\n');
}

/// Writes `accuracy.json` and `accuracy.md` into `dir`; returns the markdown.
pub fn write_report(dir: &Path, r: &AccuracyReport) -> Result<String> {
    write_atomic(
        &dir.join("accuracy.json"),
        &serde_json::to_vec_pretty(r).context("serialising accuracy.json")?,
    )?;
    let md = markdown(r);
    write_atomic(&dir.join("accuracy.md"), md.as_bytes())?;
    Ok(md)
}

/// The study's settings for `--quick` or not, with `random` random starts.
pub fn settings(quick: bool, random: usize) -> AccuracySettings {
    AccuracySettings {
        random_starts: if quick { random.min(4) } else { random },
        ..AccuracySettings::default()
    }
}

/// Runs `suav accuracy`.
pub fn run(a: AccuracyArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    let mut cfg = load_config(a.config.path())?;
    a.source.apply(&mut cfg);
    cfg.simulation.runs = if a.quick.quick {
        a.runs.min(20)
    } else {
        a.runs
    };
    if let Some(s) = a.seed.seed {
        cfg.simulation.seed = s;
    }
    cfg.validate().context("checking the settings")?;
    let settings = AccuracySettings {
        estimator: a.estimator.into(),
        ..settings(a.quick.quick, a.random_starts)
    };
    settings.check()?;
    let setup = Setup::build(&cfg).context("building the mission and its chain")?;
    let st = crate::io::open_out_of(
        a.output.out(),
        "accuracy",
        a.output.force(),
        &cfg,
        a.config.path(),
    )?;
    let report = study(
        &cfg,
        &setup,
        &grids(&cfg, a.quick.quick),
        &[],
        &settings,
        st.path(),
        a.output.quiet(),
    )?;
    let md = write_report(st.path(), &report)?;
    crate::figures::render_accuracy(st.path()).context("drawing the figure")?;
    crate::io::commit(st)?;
    if !a.output.quiet() {
        println!("{md}");
        eprintln!(
            "accuracy: {:.1} s; wrote {}",
            t0.elapsed().as_secs_f64(),
            a.output.out().display()
        );
    }
    crate::io::check_solutions(a.output.out(), a.accept)
}
