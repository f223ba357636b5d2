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
//!   SOC axis graded toward both bounds, the fuel axis toward `M_FR,min`, `default_grid/`, 200
//!   runs per scenario), and the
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

use super::compare::Table;
use super::solve::{solve_setup, termination_text, write_solution_dir};
use crate::folder::Loaded;
use crate::io::json_number;
use crate::io::{load_config, write_atomic};
use anyhow::{Context, Result};
use clap::Args;
use std::fmt::Write as _;
use std::path::Path;
use suav::compare::CompareDocument;
use suav::experiment::{self, ClosedLoop, Setup};
use suav::protocol::{
    self, CompareEntry, DEFAULT_GRID_RUNS, DefaultGridSummary, MissionEntry, Provenance,
    SCENARIO_DELTAS, ScenarioEntry, SolveEntry, Summary, SummarySettings, Table2Row, paper_numbers,
    quick,
};
use suav::solution_dir::json_bytes;

/// Arguments of `suav reproduce`.
#[derive(Debug, Args)]
#[command(
    mut_arg("config", |a| a.help("Configuration file (default: the paper's setup, \
        configs/paper.toml)")),
    mut_arg("quick", |a| a.help("Coarser grids and fewer runs (about a minute; for tests and \
        CI)")),
)]
pub struct ReproduceArgs {
    /// `--config`: the default is the paper's setup (`suav::Config::paper()`), not the tool's
    /// defaults.
    #[command(flatten)]
    pub config: crate::args::ConfigArg,
    /// `--quick`: coarser grids and fewer runs (about a minute; for tests and CI).
    #[command(flatten)]
    pub quick: crate::args::QuickArg,
    /// Where the mission comes from (default: the configuration's sources, the paper's
    /// mission).
    #[command(flatten)]
    pub source: super::source::SourceArgs,
    /// Exit status of unverified solves on the way.
    #[command(flatten)]
    pub accept: crate::args::AcceptArg,
    /// `--quiet`, `--out DIR`, `--force`.
    #[command(flatten)]
    pub output: crate::args::OutputArgs,
}

fn tag(delta: f64) -> String {
    protocol::tag(delta)
}

/// The progress lines of the protocol's runs (none with `--quiet`).
struct Progress {
    quiet: bool,
}

impl Progress {
    fn say(&self, s: &str) {
        if !self.quiet {
            eprintln!("{s}");
        }
    }
}

impl protocol::Observer for Progress {
    fn scenario(&mut self, run: &protocol::ScenarioRun) {
        let e = &run.entry;
        self.say(&format!(
            "  scenario {:>3} (SOC_0 {}): mean exit {:.0} s [{:.0}, {:.0}]",
            e.name, e.soc0, e.mean_exit_s, e.ci95_s[0], e.ci95_s[1]
        ));
    }

    fn table2_row(&mut self, row: &Table2Row) {
        self.say(&format!(
            "table 2, delta = {}: {} iterations, {:.2} s, exit {:.0} s (SOC_0 0.21) / {:.0} s (0.8)",
            row.delta,
            row.iterations,
            row.seconds,
            row.mean_exit_soc0_0_2_s,
            row.mean_exit_soc0_0_8_s
        ));
    }
}

/// The configurations of the paper part and of the default-grid part.
fn configs(a: &ReproduceArgs) -> Result<(suav::Config, suav::Config)> {
    let mut cfg = match a.config.path() {
        Some(p) => load_config(Some(p))?,
        None => suav::Config::paper(),
    };
    a.source.apply(&mut cfg);
    let mut default_cfg = suav::Config {
        grid: suav::grid::GridConfig::default(),
        ..cfg.clone()
    };
    default_cfg.simulation.runs = DEFAULT_GRID_RUNS;
    if a.quick.quick {
        quick(&mut default_cfg);
        quick(&mut cfg);
    }
    cfg.validate().context("checking the settings")?;
    Ok((cfg, default_cfg))
}

/// `polarization.csv` (Fig. 2) and `mission/` (Section 5.1); returns the chain's warnings.
fn write_mission(
    out: &Path,
    cfg: &suav::Config,
    setup: &Setup,
    progress: &Progress,
) -> Result<Vec<String>> {
    let mut pol = csv::Writer::from_writer(Vec::new());
    for row in suav::components::fuel_cell::polarization_curve(&cfg.params.fuel_cell, 1.0, 101) {
        pol.serialize(row)?;
    }
    write_atomic(&out.join("polarization.csv"), &pol.into_inner()?)?;
    let msum = setup.mission.summary();
    let mdir = out.join("mission");
    std::fs::create_dir_all(&mdir)?;
    let (mcsv, mjson, warnings) = super::mission::mission_files(cfg, &setup.mission, &setup.chain)?;
    write_atomic(&mdir.join("mission.csv"), &mcsv)?;
    write_atomic(&mdir.join("chain.json"), &mjson)?;
    progress.say(&format!(
        "mission: {:.0} s, mean motor power {:.1} W, chain {} cells ({} occupied)",
        msum.duration_s,
        msum.mean_motor_power_w,
        setup.chain.cells().len(),
        setup.chain.occupied_cells()
    ));
    Ok(warnings)
}

/// What the scenario part gives the rest: the summary's `solves` and `scenarios`, the
/// policies, and the delta = 1 solve (reused by the accuracy study).
struct ScenarioPart {
    solves: Vec<SolveEntry>,
    scenarios: Vec<ScenarioEntry>,
    policies: Vec<(f64, sdcoc::Solution)>,
    delta1: Option<sdcoc::solver::Report>,
}

/// The policies at delta = 0.95 and 1 (`solve_delta_<d>/`), and the scenarios flown by each
/// (`scenarios/delta_<d>/<name>/`).
fn scenario_part(
    out: &Path,
    cfg: &suav::Config,
    setup: &Setup,
    progress: &mut Progress,
) -> Result<ScenarioPart> {
    let init = setup.initial_distribution();
    let mut part = ScenarioPart {
        solves: Vec::new(),
        scenarios: Vec::new(),
        policies: Vec::new(),
        delta1: None,
    };
    for delta in SCENARIO_DELTAS {
        let mut c = cfg.clone();
        c.solver.delta = delta;
        let dir = out.join(format!("solve_{}", tag(delta)));
        std::fs::create_dir_all(&dir)?;
        let label = format!("solve delta={delta}");
        let report = solve_setup(&c, setup, &dir, false, &label, progress.quiet)?;
        let manifest = write_solution_dir(&dir, &c, setup, &report)?;
        if delta == 1.0 {
            part.delta1 = Some(report.clone());
        }
        part.solves.push(SolveEntry::of(
            delta,
            &report,
            format!("solve_{}", tag(delta)),
        ));
        let sol = report.solution;
        progress.say(&format!(
            "policy delta = {delta}: {} after {} iterations ({:.1} s)",
            termination_text(&sol),
            sol.iterations,
            sol.seconds
        ));
        let runs = protocol::scenarios(&c, &setup.problem, &sol, &init, delta, progress)?;
        let loaded = Loaded {
            cfg: c.clone(),
            chain: setup.chain.clone(),
            cells: setup.cells.clone(),
            problem: setup.problem.clone(),
            solution: sol,
            manifest,
        };
        for run in runs {
            let sdir = out.join(&run.entry.dir);
            std::fs::create_dir_all(&sdir)?;
            let predicted = Some(run.predicted_s);
            super::simulate::write_simulation(
                &sdir,
                &loaded,
                &run.result,
                run.x0,
                predicted,
                &super::simulate::Flight {
                    replay: false,
                    warnings: &[],
                    mission: None,
                    policy: "in-memory",
                },
            )?;
            write_bands(&sdir, &c, &run.result)?;
            part.scenarios.push(run.entry);
        }
        part.policies.push((delta, loaded.solution));
    }
    Ok(part)
}

/// Table 2: level flight, several discount factors (`table2/delta_<d>/`). Every solve starts
/// from V_0 = 0, as in the paper; the method is the configuration's (plain value iteration for
/// delta < 1, modified policy iteration for delta = 1 by default).
fn table2_part(
    out: &Path,
    cfg: &suav::Config,
    progress: &mut Progress,
) -> Result<(Setup, Vec<Table2Row>)> {
    let c0 = protocol::table2_config(cfg);
    let setup0 = Setup::build(&c0).context("building the level-flight mission")?;
    let quiet = progress.quiet;
    let solve = |c: &suav::Config| -> Result<sdcoc::Solution> {
        let delta = c.solver.delta;
        let dir = out.join("table2").join(tag(delta));
        std::fs::create_dir_all(&dir)?;
        let label = format!("solve delta={delta} (gamma = 0)");
        let report = solve_setup(c, &setup0, &dir, false, &label, quiet)?;
        write_solution_dir(&dir, c, &setup0, &report)?;
        Ok(report.solution)
    };
    let rows = protocol::table2(&c0, &setup0, solve, progress)?;
    Ok((setup0, rows))
}

/// Runs `suav reproduce`.
pub fn run(a: ReproduceArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    let (cfg, default_cfg) = configs(&a)?;
    let mut progress = Progress {
        quiet: a.output.quiet(),
    };

    let setup = Setup::build(&cfg).context("building the mission and its chain")?;
    let st = crate::io::open_out_of(
        a.output.out(),
        "reproduce",
        a.output.force(),
        &cfg,
        a.config.path(),
    )?;
    let out = st.path();
    let warnings = write_mission(out, &cfg, &setup, &progress)?;
    let part = scenario_part(out, &cfg, &setup, &mut progress)?;

    // Every strategy on the same sequences as the scenarios above (`suav compare`).
    // delta = 1 first, as in `suav compare`.
    let sols: Vec<(f64, &sdcoc::Solution)> =
        part.policies.iter().rev().map(|(d, s)| (*d, s)).collect();
    let (compared, _) =
        super::compare::write_comparison(&out.join("compare"), &cfg, &setup, &sols, 0)?;
    progress.say(&compare_lines(&compared, "compare"));

    let (setup0, table2) = table2_part(out, &cfg, &mut progress)?;

    // The tool's own answer: the default grid, and the accuracy of both grids.
    let default_part = if default_cfg.grid != cfg.grid {
        Some(default_grid_part(
            out,
            &cfg,
            &default_cfg,
            &setup,
            part.delta1.as_ref(),
            a.output.quiet(),
        )?)
    } else {
        None
    };

    let summary = Summary {
        default_grid: default_part,
        mission: MissionEntry::of(&setup, &setup0, warnings),
        solves: part.solves,
        scenarios: part.scenarios,
        table2,
        compare: CompareEntry::of(&compared, "compare"),
        paper: paper_numbers(),
        settings: SummarySettings {
            quick: a.quick.quick,
            grid: cfg.grid.clone(),
            solver: cfg.solver.clone(),
            simulation: cfg.simulation.clone(),
            w0_distribution: "the cells' share of the mission's samples".to_string(),
        },
        provenance: Provenance {
            tool: format!("suav {}", env!("CARGO_PKG_VERSION")),
            config: a
                .config
                .config
                .as_ref()
                .map_or("the paper's setup (configs/paper.toml)".to_string(), |p| {
                    p.display().to_string()
                }),
            seed: cfg.simulation.seed,
            speed_source: setup.mission.speed_source.display().to_string(),
            elevation_source: setup.mission.elevation_source.display().to_string(),
            seconds: t0.elapsed().as_secs_f64(),
        },
    };
    finish(st, &summary, a.output.quiet(), t0)?;
    crate::io::check_solutions(a.output.out(), a.accept)
}

/// Writes `summary.json` and `summary.md`, draws the figures and writes the report (as
/// `suav report --from` does, from the files just written).
fn finish(
    st: suav::output::Staging,
    summary: &Summary,
    quiet: bool,
    t0: std::time::Instant,
) -> Result<()> {
    let out = st.path();
    write_atomic(&out.join("summary.json"), &json_bytes(summary)?)?;
    let md = summary_markdown(summary);
    write_atomic(&out.join("summary.md"), md.as_bytes())?;
    let mut figures = crate::figures::render_all(out).context("drawing the figures")?;
    if summary.default_grid.is_some() {
        figures.extend(default_grid_figures(out)?);
    }
    crate::report::write_report(out, &figures).context("writing report.html")?;
    let dest = st.dir().to_path_buf();
    crate::io::commit(st)?;
    let out = dest.as_path();
    if !quiet {
        eprintln!(
            "{} figures in {}, report {}",
            figures.iter().filter(|f| f.missing.is_none()).count(),
            crate::figures::figures_dir(out).display(),
            out.join("report.html").display()
        );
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
fn compare_lines(doc: &CompareDocument, label: &str) -> String {
    let lines: Vec<String> = doc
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
) -> Result<DefaultGridSummary> {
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
        solves.push(SolveEntry::on_grid(
            delta,
            &report,
            format!("default_grid/solve_{}", tag(delta)),
        ));
        solved.push((delta, report.solution));
    }
    let sols: Vec<(f64, &sdcoc::Solution)> = solved.iter().map(|(d, s)| (*d, s)).collect();
    let (compared, _) =
        super::compare::write_comparison(&ddir.join("compare"), dcfg, &dsetup, &sols, 0)?;
    say(&compare_lines(&compared, "default grid, compare"));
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
    Ok(DefaultGridSummary {
        grid: dcfg.grid.clone(),
        description: dcfg.grid.describe(&dcfg.params)?,
        solves,
        compare: CompareEntry::of(&compared, "default_grid/compare"),
        accuracy: report,
        accuracy_dir: "accuracy".to_string(),
    })
}

/// The comparison figure of the default grid, with its paths relative to the run folder.
fn default_grid_figures(out: &Path) -> Result<Vec<crate::figures::FigureInfo>> {
    let rel = Path::new("default_grid").join("compare");
    let mut infos = crate::figures::render_compare(&out.join(&rel))?;
    for f in &mut infos {
        f.name = format!("default_grid_{}", f.name);
        f.caption = format!(
            "On the tool's default grid (SOC graded toward both bounds, fuel toward M_FR,min): {}",
            f.caption
        );
        for p in &mut f.files {
            *p = rel.join(&*p);
        }
    }
    Ok(infos)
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

/// The tables of `summary.md`: this run's numbers beside the paper's.
pub fn summary_markdown(s: &Summary) -> String {
    let mut md = String::new();
    mission_markdown(&mut md, s);
    scenarios_markdown(&mut md, s);
    table2_markdown(&mut md, s);
    md.push('\n');
    md.push_str(&super::compare::markdown(
        &s.compare.settings,
        &Table::of_entry(&s.compare),
    ));
    if let Some(d) = &s.default_grid {
        let _ = writeln!(
            md,
            "\n# The tool's default grid: {}\n\nThe paper's setup with the SOC axis graded toward \
             both bounds, the fuel axis toward M_FR,min and 46 P_FC points (docs/accuracy.md); {} \
             runs per scenario.\n",
            d.description, d.compare.settings.runs
        );
        md.push_str(&super::compare::markdown(
            &d.compare.settings,
            &Table::of_entry(&d.compare),
        ));
        md.push('\n');
        md.push_str(&super::accuracy::markdown(&d.accuracy));
    }
    md
}

/// The heading and the mission paragraph of `summary.md`: its figures, sources and notes.
fn mission_markdown(md: &mut String, s: &Summary) {
    let m = &s.mission;
    let _ = writeln!(md, "# Reproduction of Section 5\n");
    let _ = writeln!(
        md,
        "Mission: {:.0} s, mean motor power **{:.1} W** (paper: about {:.0} W, implied by its exit times), max {:.1} W; \
         chain {} cells, {} occupied.\n",
        m.duration_s,
        m.mean_motor_power_w,
        s.paper.implied_mean_motor_power_w,
        m.max_motor_power_w,
        m.chain_cells,
        m.occupied_cells
    );
    let _ = writeln!(
        md,
        "Mission source{}: {} (samples' SHA-256 {}).\n",
        if m.sources.len() > 1 { "s, pooled" } else { "" },
        m.sources.join("; "),
        m.fingerprint_sha256
    );
    if !m.warnings.is_empty() {
        let _ = writeln!(md, "Notes on the chain:\n");
        for x in &m.warnings {
            let _ = writeln!(md, "- {x}");
        }
        md.push('\n');
    }
}

/// The scenario section of `summary.md`.
fn scenarios_markdown(md: &mut String, s: &Summary) {
    let _ = writeln!(md, "## Scenarios (Section 5.3)\n");
    let _ = writeln!(
        md,
        "| scenario | SOC_0 | delta | mean exit [s] | 95% CI [s] | predicted V [s] | paper [s] | note |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    for e in &s.scenarios {
        let paper = s
            .paper
            .scenarios_exit_s
            .get(&e.name)
            .map_or("—".to_string(), |v| format!("{v:.0} (delta 0.95)"));
        let pred = e
            .predicted_exit_s
            .filter(|v| !v.is_nan())
            .map_or("—".to_string(), |v| format!("{v:.0}"));
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.0} | [{:.0}, {:.0}] | {pred} | {paper} | {} |",
            e.name,
            json_number(e.soc0),
            json_number(e.delta),
            e.mean_exit_s,
            e.ci95_s[0],
            e.ci95_s[1],
            e.note
        );
    }
}

/// The Table 2 section of `summary.md`.
fn table2_markdown(md: &mut String, s: &Summary) {
    let _ = writeln!(md, "\n## Table 2 (gamma = 0)\n");
    let _ = writeln!(
        md,
        "| delta | iterations | paper iterations | seconds | paper minutes | exit, SOC_0 0.21 [s] | paper, SOC_0 0.2 [s] | exit, SOC_0 0.8 [s] | paper, SOC_0 0.8 [s] |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for r in &s.table2 {
        let d = r.delta;
        let p = s.paper.table2.iter().find(|p| (p.delta - d).abs() < 1e-9);
        let pv = |v: Option<f64>, digits: usize| {
            v.map_or("—".to_string(), |v| format!("{v:.digits$}"))
        };
        let method = match r.method {
            sdcoc::solver::Method::Fast => String::new(),
            m => format!(" ({} passes over one fuel layer)", method_name(m)),
        };
        let _ = writeln!(
            md,
            "| {d} | {}{}{method} | {} | {:.2} | {} | {:.0} | {} | {:.0} | {} |",
            r.iterations,
            if r.converged { "" } else { " (not converged)" },
            pv(p.map(|p| p.iterations as f64), 0),
            r.seconds,
            pv(p.map(|p| p.minutes), 2),
            r.mean_exit_soc0_0_2_s,
            pv(p.map(|p| p.exit_soc0_0_2_s), 2),
            r.mean_exit_soc0_0_8_s,
            pv(p.map(|p| p.exit_soc0_0_8_s), 2),
        );
    }
    let _ = writeln!(
        md,
        "\nThe SOC_0 = 0.2 column is flown from 0.21: from 0.2 itself every run leaves the admissible set at t = 1 s \
         (the battery alone carries the first second's motor power). Exit times are the mean over the runs of \
         `settings.simulation.runs` closed-loop flights with w drawn from the chain."
    );
}

/// A method's name as the configuration and the JSON documents write it (`policy_iteration`).
fn method_name(m: sdcoc::solver::Method) -> String {
    serde_json::to_value(m)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| format!("{m:?}"))
}
