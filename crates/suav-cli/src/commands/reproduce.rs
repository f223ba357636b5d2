//! `suav reproduce`: all of the paper's Section 5 in one command.
//!
//! * the policy at `delta = 0.95` (the paper's choice) and at `delta = 1` (the exact expected
//!   exit time), on the full `(P_M, gamma)` chain of the default mission;
//! * scenarios I, II, III (SOC_0 = 0.8, 0.2, 0.6; M_FR,0 = 6 g; P_FC,0 = 0 W) and "II+"
//!   (SOC_0 = 0.21): II as printed leaves the admissible set in its first second whatever the
//!   control (paper-notes), which the output states; II+ is the nearest start that can be
//!   flown;
//! * Table 2: `gamma = 0`, `delta` in 0.99, 0.97, 0.95, 0.93, 0.91 and 1, with iterations,
//!   seconds and the mean exit time from SOC_0 = 0.2 (flown from 0.21, labelled so) and 0.8;
//! * the comparison of `suav compare` (the SDCOC policies and four baselines on the scenarios'
//!   own disturbance sequences, with the clairvoyant bound), in `compare/`;
//! * `summary.json` and `summary.md`, with the paper's numbers beside this run's;
//! * then the tool's own answer: the same scenarios and comparison on the default grid (the
//!   SOC and fuel axes graded toward `SOC_min` and `M_FR,min`, `default_grid/`, 200 runs per scenario), and the
//!   accuracy of the predicted flight time on both grids (`accuracy/`, as `suav accuracy`
//!   computes it, from the delta = 1 solves above).
//!
//! Without `--config` the paper part runs the paper's exact setup (`configs/paper.toml`);
//! with it, the given configuration, and the default-grid part that configuration with the
//! default grid (skipped when its grid already is the default).
//!
//! Folder layout: `polarization.csv`, `mission/` (mission.csv, chain.json),
//! `solve_delta_<d>/` (solution folders), `scenarios/delta_<d>/<name>/` (runs.csv,
//! trajectory.csv, soc_bands.csv, simulation.json), `compare/` (compare.json, compare.md),
//! `table2/delta_<d>/` (solution folders of
//! the level-flight chain), `summary.json`, `summary.md`, `figures/` and `report.html`
//! (the last two as `suav report --from` draws them).

use crate::folder::Loaded;
use super::solve::{solve_setup, termination_text, write_solution_dir};
use crate::io::{load_config, write_atomic};
use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use suav::experiment::{self, ClosedLoop, Setup};

/// Arguments of `suav reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Configuration file (default: the paper's setup, configs/paper.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Coarser grids and fewer runs (about a minute; for tests and CI).
    #[arg(long)]
    pub quick: bool,
    /// Where the mission comes from (default: the configuration's sources, the paper's
    /// mission).
    #[command(flatten)]
    pub source: super::source::SourceArgs,
    /// No progress output.
    #[arg(long, short)]
    pub quiet: bool,
    /// Output folder (created if needed).
    #[arg(long)]
    pub out: PathBuf,
}

/// The paper's scenarios: name, SOC_0, and a note.
pub const SCENARIOS: [(&str, f64, &str); 4] = [
    ("I", 0.8, "SOC_0 = 0.8 (paper: 9890 s)"),
    (
        "II",
        0.2,
        "SOC_0 = 0.2 as printed (paper: 6019 s): at SOC_min with P_FC,0 = 0 the battery carries \
         the whole motor power in the first step, so SOC falls below 0.2 at t = 1 s whatever \
         the control",
    ),
    (
        "II+",
        0.21,
        "SOC_0 = 0.21: the nearest start to scenario II that can be flown",
    ),
    ("III", 0.6, "SOC_0 = 0.6 (paper: 8478 s)"),
];

/// The discount factors of Table 2, and delta = 1.
pub const TABLE2_DELTAS: [f64; 6] = [0.99, 0.97, 0.95, 0.93, 0.91, 1.0];

/// The paper's numbers (Sections 5.2-5.3, Table 2).
pub fn paper_numbers() -> Value {
    json!({
        "scenarios_exit_s": {"I": 9890.0, "II": 6019.0, "III": 8478.0},
        "scenario_delta": 0.95,
        "turnpike_soc": 0.5,
        "implied_mean_motor_power_w": 55.0,
        "implied_mean_motor_power_note": "paper-notes: 0.2 of SOC (about 22 Wh) bought about 1400 s between scenarios",
        "table2": [
            {"delta": 0.99, "iterations": 2258, "minutes": 830.02, "exit_soc0_0_2_s": 6358.44, "exit_soc0_0_8_s": 9742.99},
            {"delta": 0.97, "iterations": 753, "minutes": 100.69, "exit_soc0_0_2_s": 6276.18, "exit_soc0_0_8_s": 9716.86},
            {"delta": 0.95, "iterations": 448, "minutes": 58.27, "exit_soc0_0_2_s": 6221.37, "exit_soc0_0_8_s": 9640.24},
            {"delta": 0.93, "iterations": 317, "minutes": 39.22, "exit_soc0_0_2_s": 6186.50, "exit_soc0_0_8_s": 9610.22},
            {"delta": 0.91, "iterations": 244, "minutes": 30.55, "exit_soc0_0_2_s": 6159.65, "exit_soc0_0_8_s": 9602.55}
        ],
        "machine": "i7-4710MQ, Cython"
    })
}

/// The settings `--quick` changes: a coarser state grid (7 x 8 x 21 before any grading; an
/// axis given by its explicit nodes is kept) and 20 runs instead of 100.
pub fn quick(cfg: &mut suav::Config) {
    cfg.grid.normalize().ok();
    let g = &mut cfg.grid;
    for (axis, points) in [(&mut g.soc, 7), (&mut g.fuel_g, 8), (&mut g.p_fc, 21)] {
        if axis.nodes.is_none() {
            axis.points = Some(points);
        }
    }
    cfg.simulation.runs = 20;
}

/// One scenario's entry of `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ScenarioEntry {
    /// I, II, II+ or III.
    pub name: String,
    /// SOC_0.
    pub soc0: f64,
    /// The policy's discount factor.
    pub delta: f64,
    /// Mean exit time [s].
    pub mean_exit_s: f64,
    /// 95% interval of the mean [s].
    pub ci95_s: [f64; 2],
    /// Sample standard deviation [s].
    pub std_exit_s: f64,
    /// For delta = 1: V(x0, w0) averaged over the w0 distribution [s]; null otherwise.
    pub predicted_exit_s: Option<f64>,
    /// Every 250 s, the median SOC over the runs still flying.
    pub soc_median_by_time: Vec<[f64; 2]>,
    /// Runs per exit cause.
    pub exit_causes: std::collections::BTreeMap<String, usize>,
    /// Runs.
    pub runs: usize,
    /// Censored runs.
    pub censored: usize,
    /// A note on the scenario.
    pub note: String,
    /// Its folder, relative to the output folder.
    pub dir: String,
}

/// One row of Table 2.
#[derive(Debug, Clone, Serialize)]
pub struct Table2Row {
    /// Discount factor.
    pub delta: f64,
    /// Iterations to `epsilon`.
    pub iterations: usize,
    /// Whether it converged.
    pub converged: bool,
    /// Solve time [s].
    pub seconds: f64,
    /// The solution method (iterations of Gauss-Seidel and policy iteration are passes over
    /// one fuel layer, not comparable one to one with the paper's value iterations).
    pub method: sdcoc::solver::Method,
    /// Mean exit time from SOC_0 = 0.21 (the flyable stand-in for 0.2) [s].
    pub mean_exit_soc0_0_2_s: f64,
    /// Its 95% interval [s].
    pub ci95_soc0_0_2_s: [f64; 2],
    /// Mean exit time from SOC_0 = 0.2 as printed [s] (1 s: it cannot be flown).
    pub mean_exit_soc0_0_2_as_printed_s: f64,
    /// Mean exit time from SOC_0 = 0.8 [s].
    pub mean_exit_soc0_0_8_s: f64,
    /// Its 95% interval [s].
    pub ci95_soc0_0_8_s: [f64; 2],
}

fn tag(delta: f64) -> String {
    format!("delta_{delta}")
}

/// Runs `suav reproduce`.
pub fn run(a: ReproduceArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    let mut cfg = match a.config.as_deref() {
        Some(p) => load_config(Some(p))?,
        None => suav::Config::paper(),
    };
    a.source.apply(&mut cfg);
    let mut default_cfg = suav::Config {
        grid: suav::grid::GridConfig::default(),
        ..cfg.clone()
    };
    default_cfg.simulation.runs = DEFAULT_GRID_RUNS;
    if a.quick {
        quick(&mut default_cfg);
    }
    if a.quick {
        quick(&mut cfg);
    }
    cfg.validate().context("checking the settings")?;
    let out = &a.out;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let say = |s: &str| {
        if !a.quiet {
            eprintln!("{s}");
        }
    };

    // Fig. 2: the polarization curve.
    let mut pol = csv::Writer::from_writer(Vec::new());
    for row in suav::components::fuel_cell::polarization_curve(&cfg.params.fuel_cell, 1.0, 101) {
        pol.serialize(row)?;
    }
    write_atomic(&out.join("polarization.csv"), &pol.into_inner()?)?;

    // The mission and its chain (Section 5.1).
    let setup = Setup::build(&cfg).context("building the mission and its chain")?;
    let msum = setup.mission.summary();
    let mdir = out.join("mission");
    std::fs::create_dir_all(&mdir)?;
    let (mcsv, mjson, warnings) =
        super::mission::mission_files(&cfg, &setup.mission, &setup.chain)?;
    write_atomic(&mdir.join("mission.csv"), &mcsv)?;
    write_atomic(&mdir.join("chain.json"), &mjson)?;
    say(&format!(
        "mission: {:.0} s, mean motor power {:.1} W, chain {} cells ({} occupied)",
        msum.duration_s,
        msum.mean_motor_power_w,
        setup.chain.cells().len(),
        setup.chain.occupied_cells()
    ));

    // The policies at delta = 0.95 and 1, and the scenarios.
    let init = setup.initial_distribution();
    let mut scenarios = Vec::new();
    let mut solves = Vec::new();
    let mut policies: Vec<(f64, sdcoc::Solution)> = Vec::new();
    // The delta = 1 solve, reused by the accuracy study.
    let mut paper_delta1: Option<sdcoc::solver::Report> = None;
    for delta in [0.95, 1.0] {
        let mut c = cfg.clone();
        c.solver.delta = delta;
        let dir = out.join(format!("solve_{}", tag(delta)));
        std::fs::create_dir_all(&dir)?;
        let label = format!("solve delta={delta}");
        let report = solve_setup(&c, &setup, &dir, false, &label, a.quiet)?;
        write_solution_dir(&dir, &c, &setup, &report)?;
        if delta == 1.0 {
            paper_delta1 = Some(report.clone());
        }
        let bounds = report.bounds;
        let sol = report.solution;
        say(&format!(
            "policy delta = {delta}: {} after {} iterations ({:.1} s)",
            termination_text(&sol),
            sol.iterations,
            sol.seconds
        ));
        solves.push(json!({
            "delta": delta, "iterations": sol.iterations, "seconds": sol.seconds,
            "final_residual": sol.final_residual(), "converged": sol.termination == sdcoc::Termination::Converged,
            "method": sol.config.method, "certified_rel_gap": bounds.map(|b| b.rel_gap),
            "dir": format!("solve_{}", tag(delta)),
        }));
        policies.push((delta, sol.clone()));
        let loaded = Loaded {
            cfg: c.clone(),
            chain: setup.chain.clone(),
            cells: setup.cells.clone(),
            problem: setup.problem.clone(),
            solution: sol,
        };
        for (name, soc0, note) in SCENARIOS {
            let x0 = [soc0, c.simulation.m_fr0_g, c.simulation.p_fc0_w];
            let r = experiment::closed_loop(
                &loaded.problem,
                &loaded.solution,
                x0,
                &init,
                &c.simulation,
                true,
            )?;
            let rel = format!("scenarios/{}/{name}", tag(delta));
            let sdir = out.join(&rel);
            std::fs::create_dir_all(&sdir)?;
            let predicted =
                experiment::predicted_value_s(&loaded.problem, &loaded.solution, x0, &init);
            super::simulate::write_simulation(&sdir, &loaded, &r, x0, Some(predicted), false, &[])?;
            let entry = scenario_entry(&c, name, soc0, delta, note, &r, predicted, rel);
            write_bands(&sdir, &c, &r)?;
            say(&format!(
                "  scenario {name:>3} (SOC_0 {soc0}): mean exit {:.0} s [{:.0}, {:.0}]",
                entry.mean_exit_s, entry.ci95_s[0], entry.ci95_s[1]
            ));
            scenarios.push(entry);
        }
    }

    // Every strategy on the same sequences as the scenarios above (`suav compare`).
    // delta = 1 first, as in `suav compare`.
    let sols: Vec<(f64, &sdcoc::Solution)> = policies.iter().rev().map(|(d, s)| (*d, s)).collect();
    let written = super::compare::write_comparison(&out.join("compare"), &cfg, &setup, &sols, 0)?;
    say(&compare_lines(&written, "compare"));
    let compare_summary = compare_summary(&written, "compare");

    // Table 2: level flight, several discount factors.
    let mut c0 = cfg.clone();
    c0.mission.gamma_zero = true;
    let setup0 = Setup::build(&c0).context("building the level-flight mission")?;
    let init0 = setup0.initial_distribution();
    let mut table2 = Vec::new();
    for delta in TABLE2_DELTAS {
        let mut c = c0.clone();
        c.solver.delta = delta;
        let dir = out.join("table2").join(tag(delta));
        std::fs::create_dir_all(&dir)?;
        // Every solve starts from V_0 = 0, as in the paper; the method is the configuration's
        // (plain value iteration for delta < 1, modified policy iteration for delta = 1 by
        // default).
        let label = format!("solve delta={delta} (gamma = 0)");
        let report = solve_setup(&c, &setup0, &dir, false, &label, a.quiet)?;
        write_solution_dir(&dir, &c, &setup0, &report)?;
        let sol = report.solution;
        let mut row = Table2Row {
            delta,
            iterations: sol.iterations,
            converged: sol.termination == sdcoc::Termination::Converged,
            seconds: sol.seconds,
            method: sol.config.method,
            mean_exit_soc0_0_2_s: 0.0,
            ci95_soc0_0_2_s: [0.0; 2],
            mean_exit_soc0_0_2_as_printed_s: 0.0,
            mean_exit_soc0_0_8_s: 0.0,
            ci95_soc0_0_8_s: [0.0; 2],
        };
        for soc0 in [0.21, 0.2, 0.8] {
            let x0 = [soc0, c.simulation.m_fr0_g, c.simulation.p_fc0_w];
            let r =
                experiment::closed_loop(&setup0.problem, &sol, x0, &init0, &c.simulation, false)?;
            if soc0 == 0.21 {
                row.mean_exit_soc0_0_2_s = r.mean_exit_s;
                row.ci95_soc0_0_2_s = [r.ci95_s.0, r.ci95_s.1];
            } else if soc0 == 0.2 {
                row.mean_exit_soc0_0_2_as_printed_s = r.mean_exit_s;
            } else {
                row.mean_exit_soc0_0_8_s = r.mean_exit_s;
                row.ci95_soc0_0_8_s = [r.ci95_s.0, r.ci95_s.1];
            }
        }
        say(&format!(
            "table 2, delta = {delta}: {} iterations, {:.2} s, exit {:.0} s (SOC_0 0.21) / {:.0} s (0.8)",
            row.iterations, row.seconds, row.mean_exit_soc0_0_2_s, row.mean_exit_soc0_0_8_s
        ));
        table2.push(row);
    }

    // The tool's own answer: the default grid, and the accuracy of both grids.
    let default_part = if default_cfg.grid != cfg.grid {
        Some(default_grid_part(
            out,
            &cfg,
            &default_cfg,
            &setup,
            paper_delta1.as_ref(),
            a.quiet,
        )?)
    } else {
        None
    };

    let summary = json!({
        "default_grid": default_part.as_ref().map(|d| &d.summary),
        "mission": {
            "mean_motor_power_w": msum.mean_motor_power_w,
            "max_motor_power_w": msum.max_motor_power_w,
            "duration_s": msum.duration_s,
            "distance_m": msum.distance_m,
            "gamma_range_deg": [msum.gamma_range_deg.0, msum.gamma_range_deg.1],
            "chain_cells": setup.chain.cells().len(),
            "occupied_cells": setup.chain.occupied_cells(),
            "level_flight_mean_motor_power_w": setup0.mission.summary().mean_motor_power_w,
            "warnings": warnings,
            "sources": setup.mission.sources(),
            "fingerprint_sha256": setup.mission.fingerprint(),
        },
        "solves": solves,
        "scenarios": scenarios,
        "table2": table2,
        "compare": compare_summary,
        "paper": paper_numbers(),
        "settings": {
            "quick": a.quick,
            "grid": cfg.grid,
            "solver": cfg.solver,
            "simulation": cfg.simulation,
            "w0_distribution": "the cells' share of the mission's samples",
        },
        "provenance": {
            "tool": format!("suav {}", env!("CARGO_PKG_VERSION")),
            "config": a.config.as_ref().map_or("the paper's setup (configs/paper.toml)".to_string(), |p| p.display().to_string()),
            "seed": cfg.simulation.seed,
            "speed_source": setup.mission.speed_source.display().to_string(),
            "elevation_source": setup.mission.elevation_source.display().to_string(),
            "seconds": t0.elapsed().as_secs_f64(),
        },
    });
    write_atomic(
        &out.join("summary.json"),
        &serde_json::to_vec_pretty(&summary)?,
    )?;
    let md = summary_markdown(&summary);
    write_atomic(&out.join("summary.md"), md.as_bytes())?;
    // Figures and the report, from the files just written (as `suav report --from` does).
    let mut figures = crate::figures::render_all(out).context("drawing the figures")?;
    if default_part.is_some() {
        figures.extend(default_grid_figures(out)?);
    }
    crate::report::write_report(out, &figures).context("writing report.html")?;
    say(&format!(
        "{} figures in {}, report {}",
        figures.iter().filter(|f| f.missing.is_none()).count(),
        crate::figures::figures_dir(out).display(),
        out.join("report.html").display()
    ));
    if !a.quiet {
        println!("{md}");
        eprintln!(
            "reproduce: {:.1} s; wrote {}",
            t0.elapsed().as_secs_f64(),
            out.display()
        );
    }
    Ok(())
}

/// One progress line per scenario of a comparison: the longest mean and the bound.
fn compare_lines(written: &super::compare::Written, label: &str) -> String {
    let lines: Vec<String> = written
        .scenarios
        .iter()
        .map(|sc| {
            let best = sc
                .strategies
                .iter()
                .max_by(|a, b| a.mean_exit_s.total_cmp(&b.mean_exit_s));
            format!(
                "  {label} {:>3}: longest mean {} ({:.0} s), clairvoyant bound {:.0} s",
                sc.name,
                best.map_or("?", |b| b.name.as_str()),
                best.map_or(f64::NAN, |b| b.mean_exit_s),
                sc.mean_clairvoyant_s
            )
        })
        .collect();
    lines.join("\n")
}

/// The comparison's entry of `summary.json` (settings, per scenario the bound and the
/// strategies' summaries, the folder).
fn compare_summary(written: &super::compare::Written, dir: &str) -> Value {
    json!({
        "settings": written.settings,
        "scenarios": written.scenarios.iter().map(|sc| json!({
            "name": sc.name, "soc0": sc.soc0, "mean_clairvoyant_s": sc.mean_clairvoyant_s,
            "strategies": sc.strategies,
        })).collect::<Vec<_>>(),
        "dir": dir,
    })
}

/// Runs per scenario and per start of the default-grid part (the accuracy criteria are
/// stated for 200 runs).
pub const DEFAULT_GRID_RUNS: usize = 200;

/// What the default-grid part of `reproduce` gives `summary.json`.
struct DefaultPart {
    summary: Value,
}

/// The default grid's policies (delta 1 and 0.95) in `default_grid/solve_delta_<d>/`, the
/// comparison of `suav compare` on them in `default_grid/compare/`, and the accuracy study of
/// the paper grid (`cfg`'s) and the default grid (`dcfg`'s) in `accuracy/`.
fn default_grid_part(
    out: &Path,
    cfg: &suav::Config,
    dcfg: &suav::Config,
    setup: &Setup,
    paper_delta1: Option<&sdcoc::solver::Report>,
    quiet: bool,
) -> Result<DefaultPart> {
    let say = |s: &str| {
        if !quiet {
            eprintln!("{s}");
        }
    };
    let mut dsetup = setup.clone();
    dsetup.grid = dcfg.grid.grid(&dcfg.params)?;
    let ddir = out.join("default_grid");
    say(&format!(
        "default grid: {}",
        dcfg.grid.describe(&dcfg.params)?
    ));
    let mut solved = Vec::new();
    let mut solves = Vec::new();
    let mut default_delta1 = None;
    for delta in [1.0, 0.95] {
        let mut c = dcfg.clone();
        c.solver.delta = delta;
        let dir = ddir.join(format!("solve_{}", tag(delta)));
        std::fs::create_dir_all(&dir)?;
        let label = format!("solve delta={delta} (default grid)");
        let report = solve_setup(&c, &dsetup, &dir, false, &label, quiet)?;
        write_solution_dir(&dir, &c, &dsetup, &report)?;
        if delta == 1.0 {
            default_delta1 = Some(report.clone());
        }
        let sol = report.solution;
        solves.push(json!({
            "delta": delta, "iterations": sol.iterations, "seconds": sol.seconds,
            "converged": sol.termination == sdcoc::Termination::Converged,
            "method": sol.config.method, "certified_rel_gap": report.bounds.map(|b| b.rel_gap),
            "nodes": sol.grid.n_nodes(), "shape": sol.grid.shape(),
            "dir": format!("default_grid/solve_{}", tag(delta)),
        }));
        solved.push((delta, sol));
    }
    let sols: Vec<(f64, &sdcoc::Solution)> = solved.iter().map(|(d, s)| (*d, s)).collect();
    let written = super::compare::write_comparison(&ddir.join("compare"), dcfg, &dsetup, &sols, 0)?;
    say(&compare_lines(&written, "default grid, compare"));
    // The accuracy of both grids, as `suav accuracy` computes it.
    let adir = out.join("accuracy");
    std::fs::create_dir_all(&adir)?;
    let grids = vec![
        ("paper".to_string(), cfg.grid.clone()),
        ("default".to_string(), dcfg.grid.clone()),
    ];
    let quick = dcfg.simulation.runs < DEFAULT_GRID_RUNS;
    let settings = super::accuracy::settings(quick, 20);
    // The delta = 1 solves of both grids are the ones above (same settings), not solved again.
    let mut solved: Vec<(&str, &sdcoc::solver::Report)> = Vec::new();
    if let Some(r) = paper_delta1 {
        solved.push(("paper", r));
    }
    if let Some(r) = default_delta1.as_ref() {
        solved.push(("default", r));
    }
    let report = super::accuracy::study(dcfg, setup, &grids, &solved, &settings, &adir, quiet)?;
    super::accuracy::write_report(&adir, &report)?;
    Ok(DefaultPart {
        summary: json!({
            "grid": dcfg.grid,
            "description": dcfg.grid.describe(&dcfg.params)?,
            "solves": solves,
            "compare": compare_summary(&written, "default_grid/compare"),
            "accuracy": report,
            "accuracy_dir": "accuracy",
        }),
    })
}

/// The comparison figure of the default grid, with its paths relative to the run folder.
fn default_grid_figures(out: &Path) -> Result<Vec<crate::figures::FigureInfo>> {
    let rel = Path::new("default_grid").join("compare");
    let mut infos = crate::figures::render_compare(&out.join(&rel))?;
    for f in &mut infos {
        f.name = format!("default_grid_{}", f.name);
        f.caption = format!(
            "On the tool's default grid (SOC and fuel graded toward their minima): {}",
            f.caption
        );
        for p in &mut f.files {
            *p = rel.join(&*p);
        }
    }
    Ok(infos)
}

#[allow(clippy::too_many_arguments)]
fn scenario_entry(
    cfg: &suav::Config,
    name: &str,
    soc0: f64,
    delta: f64,
    note: &str,
    r: &ClosedLoop,
    predicted: f64,
    dir: String,
) -> ScenarioEntry {
    let dt = cfg.params.limits.time_step_s;
    let mut causes = std::collections::BTreeMap::new();
    for c in &r.exit_cause {
        *causes.entry(c.to_string()).or_insert(0) += 1;
    }
    ScenarioEntry {
        name: name.to_string(),
        soc0,
        delta,
        mean_exit_s: r.mean_exit_s,
        ci95_s: [r.ci95_s.0, r.ci95_s.1],
        std_exit_s: r.std_exit_s,
        predicted_exit_s: (delta == 1.0).then_some(predicted),
        soc_median_by_time: experiment::soc_median_by_time(r, dt, 250.0)
            .into_iter()
            .map(|(t, m)| [t, m])
            .collect(),
        exit_causes: causes,
        runs: r.exit_s.len(),
        censored: r.mc.n_censored,
        note: note.to_string(),
        dir,
    }
}

/// `soc_bands.csv`: every 50 s, the quartiles of SOC over the runs still flying.
fn write_bands(dir: &Path, cfg: &suav::Config, r: &ClosedLoop) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["t_s", "q25", "median", "q75"])?;
    for (t, q) in experiment::soc_quantiles_by_time(r, cfg.params.limits.time_step_s, 50.0) {
        w.write_record(&[
            format!("{t}"),
            format!("{}", q[0]),
            format!("{}", q[1]),
            format!("{}", q[2]),
        ])?;
    }
    write_atomic(&dir.join("soc_bands.csv"), &w.into_inner()?)?;
    Ok(())
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// The tables of `summary.md`: this run's numbers beside the paper's.
pub fn summary_markdown(s: &Value) -> String {
    let mut md = String::new();
    let m = &s["mission"];
    let _ = writeln!(md, "# Reproduction of Section 5\n");
    let _ = writeln!(
        md,
        "Mission: {:.0} s, mean motor power **{:.1} W** (paper: about {:.0} W, implied by its exit times), max {:.1} W; \
         chain {} cells, {} occupied.\n",
        f(&m["duration_s"]),
        f(&m["mean_motor_power_w"]),
        f(&s["paper"]["implied_mean_motor_power_w"]),
        f(&m["max_motor_power_w"]),
        m["chain_cells"],
        m["occupied_cells"]
    );
    if let Some(src) = m["sources"].as_array() {
        let list: Vec<&str> = src.iter().filter_map(Value::as_str).collect();
        let _ = writeln!(
            md,
            "Mission source{}: {} (samples' SHA-256 {}).\n",
            if list.len() > 1 { "s, pooled" } else { "" },
            list.join("; "),
            m["fingerprint_sha256"].as_str().unwrap_or("—")
        );
    }
    if let Some(w) = m["warnings"].as_array().filter(|w| !w.is_empty()) {
        let _ = writeln!(md, "Notes on the chain:\n");
        for x in w.iter().filter_map(Value::as_str) {
            let _ = writeln!(md, "- {x}");
        }
        md.push('\n');
    }
    let _ = writeln!(md, "## Scenarios (Section 5.3)\n");
    let _ = writeln!(
        md,
        "| scenario | SOC_0 | delta | mean exit [s] | 95% CI [s] | predicted V [s] | paper [s] | note |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    if let Some(sc) = s["scenarios"].as_array() {
        for e in sc {
            let name = e["name"].as_str().unwrap_or("");
            let paper = s["paper"]["scenarios_exit_s"][name]
                .as_f64()
                .map_or("—".to_string(), |v| format!("{v:.0} (delta 0.95)"));
            let pred = e["predicted_exit_s"]
                .as_f64()
                .map_or("—".to_string(), |v| format!("{v:.0}"));
            let _ = writeln!(
                md,
                "| {name} | {} | {} | {:.0} | [{:.0}, {:.0}] | {pred} | {paper} | {} |",
                e["soc0"],
                e["delta"],
                f(&e["mean_exit_s"]),
                f(&e["ci95_s"][0]),
                f(&e["ci95_s"][1]),
                e["note"].as_str().unwrap_or("")
            );
        }
    }
    let _ = writeln!(md, "\n## Table 2 (gamma = 0)\n");
    let _ = writeln!(
        md,
        "| delta | iterations | paper iterations | seconds | paper minutes | exit, SOC_0 0.21 [s] | paper, SOC_0 0.2 [s] | exit, SOC_0 0.8 [s] | paper, SOC_0 0.8 [s] |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    let paper = s["paper"]["table2"].as_array().cloned().unwrap_or_default();
    if let Some(rows) = s["table2"].as_array() {
        for r in rows {
            let d = f(&r["delta"]);
            let p = paper.iter().find(|p| (f(&p["delta"]) - d).abs() < 1e-9);
            let pv = |k: &str, digits: usize| {
                p.and_then(|p| p[k].as_f64())
                    .map_or("—".to_string(), |v| format!("{v:.digits$}"))
            };
            let _ = writeln!(
                md,
                "| {d} | {}{}{} | {} | {:.2} | {} | {:.0} | {} | {:.0} | {} |",
                r["iterations"],
                if r["converged"].as_bool() == Some(false) {
                    " (not converged)"
                } else {
                    ""
                },
                match r["method"].as_str() {
                    Some(m) if m != "fast" => format!(" ({m} passes over one fuel layer)"),
                    _ => String::new(),
                },
                pv("iterations", 0),
                f(&r["seconds"]),
                pv("minutes", 2),
                f(&r["mean_exit_soc0_0_2_s"]),
                pv("exit_soc0_0_2_s", 2),
                f(&r["mean_exit_soc0_0_8_s"]),
                pv("exit_soc0_0_8_s", 2),
            );
        }
    }
    let _ = writeln!(
        md,
        "\nThe SOC_0 = 0.2 column is flown from 0.21: from 0.2 itself every run leaves the admissible set at t = 1 s \
         (the battery alone carries the first second's motor power). Exit times are the mean over the runs of \
         `settings.simulation.runs` closed-loop flights with w drawn from the chain."
    );
    if s["compare"].is_object() {
        md.push('\n');
        md.push_str(&super::compare::markdown(&s["compare"]));
    }
    let d = &s["default_grid"];
    if d.is_object() {
        let _ = writeln!(
            md,
            "\n# The tool's default grid: {}\n\nThe paper's setup with the SOC and fuel axes graded \
             toward SOC_min and M_FR,min (docs/accuracy.md); {} runs per scenario.\n",
            d["description"].as_str().unwrap_or(""),
            d["compare"]["settings"]["runs"]
        );
        md.push_str(&super::compare::markdown(&d["compare"]));
        if let Ok(r) =
            serde_json::from_value::<suav::accuracy::AccuracyReport>(d["accuracy"].clone())
        {
            md.push('\n');
            md.push_str(&super::accuracy::markdown(&r));
        }
    }
    md
}
