//! `suav compare`: the SDCOC policies (delta = 0.95 and 1) and four rule-based strategies on
//! the same disturbance sequences per scenario, with the clairvoyant bound on each sequence
//! (see `suav::compare`, `suav::strategies` and `suav::clairvoyant`).
//!
//! Writes `compare.json`, `compare.md`, `solve_delta_<d>/` (the two solutions) and
//! `figures/compare_exit_times.*` into the output folder.

use super::solve::{solve_setup, write_solution_dir};
use crate::io::{json_number, load_config, write_atomic};
use anyhow::{Context, Result};
use clap::Args;
use std::fmt::Write as _;
use std::path::Path;
use suav::compare::{CompareDocument, CompareSettings, GridDpSummary, StrategySummary};
use suav::experiment::Setup;
use suav::protocol::{CompareEntry, quick};
use suav::solution_dir::json_bytes;

/// Arguments of `suav compare`.
#[derive(Debug, Args)]
#[command(
    mut_arg("runs", |a| a.help("Runs (disturbance sequences) per scenario (default: the \
        configuration's, 100)")),
    mut_arg("quick", |a| a.help("The coarse grid and 20 runs of `suav reproduce --quick`")),
)]
pub struct CompareArgs {
    /// `--config`.
    #[command(flatten)]
    pub config: crate::args::ConfigArg,
    /// `--runs`: runs (disturbance sequences) per scenario.
    #[command(flatten)]
    pub runs: crate::args::RunsArg,
    /// `--seed`.
    #[command(flatten)]
    pub seed: crate::args::SeedArg,
    /// Also run the finite-horizon dynamic programme on the solver's grid for the first N
    /// sequences (an estimate beside the bound, about 1 s per sequence on the paper's grid;
    /// docs/compare.md).
    #[arg(long, default_value_t = 0)]
    pub grid_dp: usize,
    /// Where the mission comes from (default: the configuration's sources).
    #[command(flatten)]
    pub source: super::source::SourceArgs,
    /// `--quick`: the coarse grid and 20 runs of `suav reproduce --quick`.
    #[command(flatten)]
    pub quick: crate::args::QuickArg,
    /// Exit status of unverified solves on the way.
    #[command(flatten)]
    pub accept: crate::args::AcceptArg,
    /// `--quiet`, `--out DIR`, `--force`.
    #[command(flatten)]
    pub output: crate::args::OutputArgs,
    /// Also add to compare.md the delta = 1 policy's prediction per scenario with its error
    /// bars from the chain's counts (robust lower bound, posterior interval; one evaluation of
    /// the policy per posterior sample, docs/robustness.md).
    #[arg(long)]
    pub uncertainty: bool,
}

/// Runs every strategy on the scenarios ([`suav::protocol::comparison`]) and writes
/// `compare.json` and `compare.md` into `dir`; `solutions` are the SDCOC policies' solutions
/// with their discount factors, in the order of the table. Returns the comparison and the
/// text of compare.md.
pub fn write_comparison(
    dir: &Path,
    cfg: &suav::Config,
    setup: &Setup,
    solutions: &[(f64, &sdcoc::Solution)],
    grid_dp_runs: usize,
) -> Result<(CompareDocument, String)> {
    let doc = suav::protocol::comparison(cfg, setup, solutions, grid_dp_runs)
        .context("comparing the strategies")?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    write_atomic(&dir.join("compare.json"), &json_bytes(&doc)?)?;
    let md = markdown(&doc.settings, &Table::of_document(&doc));
    write_atomic(&dir.join("compare.md"), md.as_bytes())?;
    Ok((doc, md))
}

/// One scenario's table of compare.md: the bound, the strategies and, when it was computed,
/// the grid dynamic programme.
pub struct Table<'a> {
    name: &'a str,
    soc0: f64,
    mean_clairvoyant_s: f64,
    grid_dp: Option<&'a GridDpSummary>,
    strategies: &'a [StrategySummary],
}

impl<'a> Table<'a> {
    /// The tables of a whole comparison (`compare.json`).
    pub fn of_document(doc: &'a CompareDocument) -> Vec<Self> {
        doc.scenarios
            .iter()
            .map(|sc| Table {
                name: &sc.name,
                soc0: sc.soc0,
                mean_clairvoyant_s: sc.mean_clairvoyant_s,
                grid_dp: sc.grid_dp.as_ref(),
                strategies: &sc.strategies,
            })
            .collect()
    }

    /// The tables of a comparison as a reproduction's summary holds it (no grid programme).
    pub fn of_entry(entry: &'a CompareEntry) -> Vec<Self> {
        entry
            .scenarios
            .iter()
            .map(|sc| Table {
                name: &sc.name,
                soc0: sc.soc0,
                mean_clairvoyant_s: sc.mean_clairvoyant_s,
                grid_dp: None,
                strategies: &sc.strategies,
            })
            .collect()
    }
}

/// `compare.md`: one table per scenario, and which causal strategy flew longest.
pub fn markdown(s: &CompareSettings, tables: &[Table<'_>]) -> String {
    let mut m = String::from("## Strategies compared on the same disturbance sequences\n\n");
    let _ = writeln!(
        m,
        "{} runs per scenario (seed {}, one ChaCha stream per run, every strategy on the same \
         sequences). Baselines rate-limited like the policy, loads capped at {:.0} W (the lowest \
         P_FC,max of the chain's climb angles); constant power and the SOC-tracking feed-forward \
         use the mission's mean motor power, {:.1} W. The clairvoyant bound is an upper bound on \
         any control sequence that knows the whole sequence in advance (docs/compare.md).\n",
        s.runs, s.seed, s.fc_ceiling_w, s.mean_motor_power_w
    );
    for t in tables {
        let _ = writeln!(
            m,
            "### Scenario {} (SOC_0 = {}): clairvoyant bound {:.0} s on average\n",
            t.name,
            json_number(t.soc0),
            t.mean_clairvoyant_s
        );
        strategy_rows(&mut m, t.strategies);
        if let Some(g) = t.grid_dp {
            grid_dp_lines(&mut m, g, t.strategies);
        }
        verdict(&mut m, s, t.strategies);
    }
    m
}

/// The table of one scenario's strategies.
fn strategy_rows(m: &mut String, rows: &[StrategySummary]) {
    m.push_str("| strategy | mean exit [s] | 95% interval [s] | wins | gap to clairvoyant [s] | u sign changes per h | SOC at exit | exit causes |\n");
    m.push_str("|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let causes: Vec<String> = r
            .exit_causes
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        let _ = writeln!(
            m,
            "| {} | {:.0} | [{:.0}, {:.0}] | {:.0}% | {:.0} | {:.1} | {:.3} | {} |",
            r.name,
            r.mean_exit_s,
            r.ci95_s[0],
            r.ci95_s[1],
            100.0 * r.win_share,
            r.mean_gap_to_clairvoyant_s,
            r.chatter_per_h,
            r.mean_soc_at_exit,
            causes.join(", ")
        );
    }
}

/// What the grid dynamic programme says beside the strategies and the bound.
fn grid_dp_lines(m: &mut String, g: &GridDpSummary, rows: &[StrategySummary]) {
    let _ = writeln!(
        m,
        "\nGrid dynamic programme over time (an estimate, {} runs): mean {:.0} s, {:+.0} s from the \
         best strategy on average; below the best strategy's exit on {} runs, above the bound on {}.",
        g.runs,
        g.mean_s,
        g.mean_minus_best_strategy_s,
        g.runs_below_best_strategy,
        g.runs_above_bound
    );
    let _ = writeln!(
        m,
        "Its clairvoyant control flown on the model: mean {:.0} s, longer than every causal strategy on {} runs. \
         On these runs the clairvoyant optimum lies between {:.0} s (the best flight known with foresight) \
         and {:.0} s (the bound).",
        g.flown_mean_s,
        g.flown_runs_above_best_strategy,
        g.clairvoyant_lower_mean_s,
        g.bound_mean_s
    );
    if let Some(i) = rows.iter().position(|r| r.name == SDCOC_DELTA_1) {
        let (lower, bound) = (g.clairvoyant_lower_mean_s, g.bound_mean_s);
        let policy = g.strategy_mean_s.get(i).copied().unwrap_or(f64::NAN);
        let _ = writeln!(
            m,
            "Gap of sdcoc_delta_1 to the bound on these runs: {:.0} s, of which at most {:.0} s is the bound's own slack \
             and at least {:.0} s the cost of not knowing the future.",
            bound - policy,
            bound - lower,
            lower - policy
        );
    }
}

/// The name of the SDCOC policy at delta = 1.
const SDCOC_DELTA_1: &str = "sdcoc_delta_1";

/// Whether the SDCOC policy at delta = 1 flew longest, and if not, by how much and why.
fn verdict(m: &mut String, s: &CompareSettings, rows: &[StrategySummary]) {
    let best = rows
        .iter()
        .max_by(|a, b| a.mean_exit_s.total_cmp(&b.mean_exit_s));
    let sd1 = rows.iter().find(|r| r.name == SDCOC_DELTA_1);
    let (Some(best), Some(sd1)) = (best, sd1) else {
        return;
    };
    if best.name == SDCOC_DELTA_1 {
        m.push_str("\nThe SDCOC policy at delta = 1 has the highest mean exit time of the causal strategies.\n\n");
    } else {
        let overlap = sd1.ci95_s[1] >= best.ci95_s[0];
        let _ = writeln!(
            m,
            "\n**The SDCOC policy at delta = 1 does not have the highest mean here:** {} \
             flies {:.0} s longer on average ({:.0} s against {:.0} s; the 95% intervals {}). {}\n",
            best.name,
            best.mean_exit_s - sd1.mean_exit_s,
            best.mean_exit_s,
            sd1.mean_exit_s,
            if overlap { "overlap" } else { "do not overlap" },
            why_not_first(s, sd1, best),
        );
    }
}

/// What the run's own numbers say about why `best` flew longer than the SDCOC policy at
/// delta = 1 (`sd1`): the battery energy the policy leaves within one SOC grid step of the
/// grid's lower end, or a difference within the intervals, or nothing this run can tell.
fn why_not_first(
    settings: &CompareSettings,
    sd1: &StrategySummary,
    best: &StrategySummary,
) -> String {
    let soc = &settings.grid.soc;
    let min = soc.min.unwrap_or(f64::NAN);
    let max = soc.max.unwrap_or(f64::NAN);
    let points = soc.points.map_or(f64::NAN, |p| p as f64);
    let step = (max - min) / (points - 1.0);
    let (a, b) = (sd1.mean_soc_at_exit, best.mean_soc_at_exit);
    let name = &best.name;
    if a - b > 0.01 && a <= min + 1.5 * step {
        format!(
            "At the exit the policy leaves SOC {a:.3} on average and {name} {b:.3}: on a SOC grid of \
             step {step:.3} the interpolated value treats SOC within one step of the lower bound as \
             nearly an exit, so the policy does not spend it (docs/compare.md; a finer SOC grid \
             removes most of the difference)."
        )
    } else if sd1.ci95_s[1] >= best.ci95_s[0] {
        "The difference is within the 95% intervals of the means; the win shares compare the \
         strategies run by run, on the same sequences."
            .to_string()
    } else {
        "The SOC at exit and the exit causes above are the run's own evidence; docs/compare.md \
         discusses the default case."
            .to_string()
    }
}

/// The section of compare.md on the SDCOC policy at delta = 1: per scenario its prediction
/// with the error bars from the chain's counts ([`suav::robustness::predictions`]) beside its
/// flown mean.
fn prediction_section(
    cfg: &suav::Config,
    setup: &Setup,
    solution: &sdcoc::Solution,
    doc: &CompareDocument,
) -> Result<String> {
    use suav::robustness::{PredictionInput, PredictionSettings, PredictionUncertainty};
    let starts: Vec<[f64; 3]> = doc
        .scenarios
        .iter()
        .map(|sc| [sc.soc0, cfg.simulation.m_fr0_g, cfg.simulation.p_fc0_w])
        .collect();
    let settings = PredictionSettings {
        seed: cfg.simulation.seed,
        ..PredictionSettings::default()
    };
    let input = PredictionInput::of_setup(cfg, setup, solution);
    let preds = suav::robustness::predictions(input, &starts, &settings)
        .context("the predictions' uncertainty from the chain's counts")?;
    let mut m = format!(
        "## The SDCOC policy's prediction with its error bars (delta = 1)\n\n\
         The policy evaluated in the estimated chain, its mean and 95% interval over {} chains \
         drawn from the rows' Dirichlet posterior (counts plus prior pseudo-counts), and its \
         robust value over the rows' L1 balls at 95% for all rows at once (a lower bound on its \
         expected flight time in the true chain at that confidence); docs/robustness.md.\n\n\
         | scenario | SOC_0 | prediction [s] | posterior mean [s] | 95% posterior interval [s] | robust lower bound [s] | flown mean [s] |\n\
         |---|---|---|---|---|---|---|\n",
        settings.samples
    );
    for (sc, u) in doc.scenarios.iter().zip(&preds) {
        let flown = sc
            .strategies
            .iter()
            .find(|r| r.name == SDCOC_DELTA_1)
            .map_or(f64::NAN, |r| r.mean_exit_s);
        match u {
            PredictionUncertainty::Available(p) => {
                let _ = writeln!(
                    m,
                    "| {} | {} | {:.0} | {:.0} | [{:.0}, {:.0}] | {:.0}{} | {:.0} |",
                    sc.name,
                    json_number(sc.soc0),
                    p.nominal_s,
                    p.posterior_mean_s,
                    p.posterior_q025_s,
                    p.posterior_q975_s,
                    p.robust_lower_s,
                    if p.converged {
                        ""
                    } else {
                        " (an evaluation stopped at the cap)"
                    },
                    flown
                );
            }
            PredictionUncertainty::Unavailable { reason } => {
                let _ = writeln!(
                    m,
                    "| {} | {} | unavailable: {reason} | | | | {:.0} |",
                    sc.name,
                    json_number(sc.soc0),
                    flown
                );
            }
        }
    }
    m.push('\n');
    Ok(m)
}

/// Runs `suav compare`.
pub fn run(a: CompareArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    let mut cfg = load_config(a.config.path())?;
    if a.quick.quick {
        quick(&mut cfg);
    }
    if let Some(r) = a.runs.runs {
        cfg.simulation.runs = r;
    }
    if let Some(s) = a.seed.seed {
        cfg.simulation.seed = s;
    }
    a.source.apply(&mut cfg);
    cfg.validate().context("checking the settings")?;
    let setup = Setup::build(&cfg).context("building the mission and its chain")?;
    let st = crate::io::open_out_of(
        a.output.out(),
        "compare",
        a.output.force(),
        &cfg,
        a.config.path(),
    )?;
    let out = st.path();
    let mut solved = Vec::new();
    for delta in [1.0, 0.95] {
        let mut c = cfg.clone();
        c.solver.delta = delta;
        let dir = out.join(format!("solve_delta_{delta}"));
        std::fs::create_dir_all(&dir)?;
        let report = solve_setup(
            &c,
            &setup,
            &dir,
            false,
            &format!("solve delta={delta}"),
            a.output.quiet(),
        )?;
        write_solution_dir(&dir, &c, &setup, &report)?;
        solved.push((delta, report.solution));
    }
    let sols: Vec<(f64, &sdcoc::Solution)> = solved.iter().map(|(d, s)| (*d, s)).collect();
    let (doc, mut markdown) = write_comparison(out, &cfg, &setup, &sols, a.grid_dp)?;
    if let Some((_, sol)) = sols.iter().find(|(d, _)| a.uncertainty && *d == 1.0) {
        markdown.push_str(&prediction_section(&cfg, &setup, sol, &doc)?);
        write_atomic(&out.join("compare.md"), markdown.as_bytes())?;
    }
    let figures = crate::figures::render_compare(out).context("drawing the figures")?;
    crate::io::commit(st)?;
    if !a.output.quiet() {
        println!("{markdown}");
        eprintln!(
            "compare: {:.1} s; wrote {} ({} figure files)",
            t0.elapsed().as_secs_f64(),
            a.output.out().display(),
            figures.iter().map(|f| f.files.len()).sum::<usize>()
        );
    }
    crate::io::check_solutions(a.output.out(), a.accept)
}
