//! `suav export`: a solution's policy for a flight controller (table mode: packed controls,
//! grid axes, cell edges; C99 and/or a `no_std` Rust source), with `export.json` recording
//! sizes and settings, and optionally the closed-loop cost of the export measured on the same
//! sequences as the in-memory policy (`--fly`).

use crate::folder::{load_solution_dir, warn_unverified};
use crate::io::write_atomic;
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use serde_json::json;
use std::path::Path;
use suav::export::flight::{Exported, ExportedController, SensorNoise, same_sequences};
use suav::export::lookahead::LookaheadExport;
use suav::export::{ExportOptions, Format, Packing, PolicyExport, Rule};

/// `--format`: what to write. A new format is a new value here and a variant of
/// [`suav::export::Format`] with its writer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// C99 header and source.
    C,
    /// Rust source of a `static sdcoc_onboard::Table`.
    Rust,
    /// Both C and Rust.
    Both,
    /// A MATLAB MAT-file (v7) of the solution (value, policy, axes, chain), `solution.mat`.
    Mat,
}

impl FormatArg {
    /// The formats this value stands for.
    pub fn formats(self) -> Vec<Format> {
        match self {
            Self::C => vec![Format::C],
            Self::Rust => vec![Format::Rust],
            Self::Both => vec![Format::C, Format::Rust],
            Self::Mat => vec![Format::Mat],
        }
    }
}

/// `--mode`: what the export holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModeArg {
    /// The control at every grid node and occupied cell.
    Table,
    /// The quantized value, the chain's rows and the one-step model: the lookahead onboard.
    Lookahead,
}

/// `suav simulate --policy`: the controller flown.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ValueEnum)]
pub enum PolicyArg {
    /// The in-memory lookahead on the solver's value.
    #[default]
    InMemory,
    /// The table export (default settings: base 3, nearest node, tied nodes filled).
    Table,
    /// The table export with the vote rule.
    TableVote,
    /// The lookahead export (the quantized value and the onboard model).
    Lookahead,
}

/// The closed loop of `suav simulate` flown by `policy` (the library's
/// [`suav::experiment::closed_loop_with`] with an [`ExportedController`]).
pub fn closed_loop(
    policy: PolicyArg,
    l: &crate::folder::Loaded,
    x0: [f64; 3],
    init: &[f64],
    sim: &suav::settings::SimulationConfig,
) -> Result<suav::experiment::ClosedLoop> {
    let (p, s) = (&l.problem, &l.solution);
    let table = |rule| {
        let opts = ExportOptions {
            rule,
            ..Default::default()
        };
        PolicyExport::build(p, s, &l.chain, &l.cells, &opts).context("building the export")
    };
    Ok(match policy {
        PolicyArg::InMemory => suav::experiment::closed_loop(p, s, x0, init, sim, true)?,
        PolicyArg::Table | PolicyArg::TableVote => {
            let rule = if policy == PolicyArg::Table {
                Rule::Nearest
            } else {
                Rule::Vote
            };
            let e = table(rule)?;
            let v = e.view();
            let c = ExportedController::table(&v);
            suav::experiment::closed_loop_with(p, s, &c, x0, init, sim, true)?
        }
        PolicyArg::Lookahead => {
            let e = LookaheadExport::build(p, s, &l.chain, &l.cells, None)
                .context("building the lookahead export")?;
            let v = e.view();
            let c = ExportedController::lookahead(&v);
            suav::experiment::closed_loop_with(p, s, &c, x0, init, sim, true)?
        }
    })
}

/// `--packing`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PackingArg {
    /// Five controls per byte (1.6 bits each).
    Base3,
    /// Four controls per byte.
    TwoBit,
}

/// `--rule`: the control of a state between grid nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RuleArg {
    /// The nearest node's.
    Nearest,
    /// A vote of the grid cell's corners, weighted by their interpolation weights.
    Vote,
}

/// Arguments of `suav export`.
#[derive(Debug, Args)]
#[command(mut_arg("runs", |a| {
    a.help("Runs per scenario of --fly (default: the configuration's)")
        .requires("fly")
}))]
pub struct ExportArgs {
    /// `--solution`: the folder exported.
    #[command(flatten)]
    pub solution: crate::args::SolutionArg,
    /// `--out DIR`, `--force`.
    #[command(flatten)]
    pub output: crate::args::OutArgs,
    /// What to write.
    #[arg(long, value_enum, default_value_t = FormatArg::Both)]
    pub format: FormatArg,
    /// What the export holds.
    #[arg(long, value_enum, default_value_t = ModeArg::Table)]
    pub mode: ModeArg,
    /// How the controls are packed.
    #[arg(long, value_enum, default_value_t = PackingArg::Base3)]
    pub packing: PackingArg,
    /// The rule between grid nodes.
    #[arg(long, value_enum, default_value_t = RuleArg::Nearest)]
    pub rule: RuleArg,
    /// Hysteresis of the cell mapping: the margins [W] and [deg] (one per chain axis) within
    /// which the previous cell's bin is kept (default: a quarter of each axis' narrowest bin).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub margin: Option<Vec<f32>>,
    /// Store the tie-break's neutral control at nodes where every control ties (instead of
    /// the nearest untied node's control; see suav::export::ExportOptions::fill_tied).
    #[arg(long)]
    pub keep_ties: bool,
    /// Prefix of the C names and files.
    #[arg(long, default_value = "suav_policy")]
    pub prefix: String,
    /// Also fly the paper's flyable scenarios with the export and with the in-memory policy on
    /// the same sequences (the configuration's runs and seed), for both rules, and write
    /// closed_loop.json.
    #[arg(long)]
    pub fly: bool,
    /// `--runs`: runs per scenario of --fly (only with it).
    #[command(flatten)]
    pub runs: crate::args::RunsArg,
    /// Sensor noise of --fly: standard deviation of the measured motor power [W].
    #[arg(long, default_value_t = 0.0, requires = "fly")]
    pub noise_pm_w: f64,
    /// Sensor noise of --fly: standard deviation of the measured climb angle [deg].
    #[arg(long, default_value_t = 0.0, requires = "fly")]
    pub noise_climb_deg: f64,
    /// Sensor noise of --fly: standard deviation of the measured state of charge [-].
    #[arg(long, default_value_t = 0.0, requires = "fly")]
    pub noise_soc: f64,
    /// Sensor noise of --fly: standard deviation of the measured hydrogen mass [g].
    #[arg(long, default_value_t = 0.0, requires = "fly")]
    pub noise_mfr_g: f64,
}

/// The export built, of either mode.
enum Built {
    Table(Box<PolicyExport>),
    Lookahead(Box<LookaheadExport>),
}

impl Built {
    fn exported(&self) -> Exported<'_> {
        match self {
            Self::Table(e) => Exported::Table(e),
            Self::Lookahead(e) => Exported::Lookahead(e),
        }
    }
}

/// Runs `suav export`.
pub fn run(a: ExportArgs) -> Result<()> {
    let p = &a.prefix;
    if p.is_empty()
        || p.starts_with(|c: char| c.is_ascii_digit())
        || !p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    {
        bail!("--prefix {p:?}: expected a C identifier (letters, digits, '_', not a digit first)");
    }
    let mut l = load_solution_dir(&a.solution.solution)?;
    let unverified = warn_unverified(&a.solution.solution, &l);
    let opts = ExportOptions {
        packing: match a.packing {
            PackingArg::Base3 => Packing::Base3,
            PackingArg::TwoBit => Packing::TwoBit,
        },
        rule: match a.rule {
            RuleArg::Nearest => Rule::Nearest,
            RuleArg::Vote => Rule::Vote,
        },
        margin: a.margin.clone(),
        fill_tied: !a.keep_ties,
    };
    let built = match a.mode {
        ModeArg::Table => Built::Table(Box::new(
            PolicyExport::build(&l.problem, &l.solution, &l.chain, &l.cells, &opts)
                .context("building the export")?,
        )),
        ModeArg::Lookahead => Built::Lookahead(Box::new(
            LookaheadExport::build(
                &l.problem,
                &l.solution,
                &l.chain,
                &l.cells,
                a.margin.as_deref(),
            )
            .context("building the lookahead export")?,
        )),
    };
    let provenance = format!(
        "From the solution folder {} (delta {}, {} grid nodes, {} disturbance states).",
        a.solution.solution.display(),
        l.solution.config.delta,
        l.solution.grid.n_nodes(),
        l.cells.len()
    );
    let st = crate::io::open_out(
        &a.output.out,
        "export",
        a.output.force,
        vec![(a.solution.solution.clone(), "--solution".to_string())],
    )?;
    let files = write_formats(&a, &built, &provenance, st.path())?;
    if a.fly {
        if let Some(r) = a.runs.runs {
            l.cfg.simulation.runs = r;
        }
        fly(&a, &l, &built, st.path())?;
    }
    let mut meta = match &built {
        Built::Table(e) => table_meta(e, &l, &opts),
        Built::Lookahead(e) => lookahead_meta(e),
    };
    let states = match &built {
        Built::Table(e) => suav::export::random_states(&e.g_lo, &e.g_hi, &e.edges, 4096, 18),
        Built::Lookahead(e) => {
            suav::export::random_states(&e.cells.g_lo, &e.cells.g_hi, &e.cells.edges, 4096, 18)
        }
    };
    let ns = match &built {
        Built::Table(e) => {
            let v = e.view();
            let t = v.table();
            suav::export::time_per_decision_ns(&states, 20, |s| {
                t.decide(&s.x, &s.meas[..e.edges.len()])
            })
        }
        Built::Lookahead(e) => {
            let v = e.view();
            let t = v.lookahead();
            let n = e.cells.edges.len();
            suav::export::time_per_decision_ns(&states, 5, |s| t.decide(&s.x, &s.meas[..n]))
        }
    };
    meta["decision_ns_this_build"] = json!(ns);
    meta["formats"] = json!(a.format.formats());
    meta["files"] = json!(files);
    meta["solution"] = json!(a.solution.solution.display().to_string());
    meta["unverified"] = json!(unverified);
    write_atomic(
        &st.path().join("export.json"),
        serde_json::to_string_pretty(&meta)?.as_bytes(),
    )?;
    crate::io::commit(st)?;
    println!(
        "exported {}: {}; {ns:.0} ns per decision (this build, {} random states); wrote {}",
        meta["mode"].as_str().unwrap_or("?"),
        meta["summary"].as_str().unwrap_or(""),
        states.len(),
        files.join(", ")
    );
    Ok(())
}

/// Writes the files of `--format`; returns their names.
fn write_formats(
    a: &ExportArgs,
    built: &Built,
    provenance: &str,
    dir: &Path,
) -> Result<Vec<String>> {
    let p = &a.prefix;
    let mut files = Vec::new();
    for f in a.format.formats() {
        match (f, built) {
            (Format::C, b) => {
                let c = match b {
                    Built::Table(e) => suav::export::c::sources(e, p, provenance),
                    Built::Lookahead(e) => suav::export::lookahead::c_sources(e, p, provenance),
                };
                write_atomic(&dir.join(&c.header_name), c.header.as_bytes())?;
                write_atomic(&dir.join(&c.source_name), c.source.as_bytes())?;
                files.push(c.header_name);
                files.push(c.source_name);
            }
            (Format::Rust, b) => {
                let name = format!("{p}.rs");
                let s = match b {
                    Built::Table(e) => suav::export::rust::source(e, provenance),
                    Built::Lookahead(e) => suav::export::lookahead::rust_source(e, provenance),
                };
                write_atomic(&dir.join(&name), s.as_bytes())?;
                files.push(name);
            }
            (Format::Mat, _) => {
                let run = suav::solution_dir::load_run(&a.solution.solution)
                    .with_context(|| format!("reading {}", a.solution.solution.display()))?;
                let path = dir.join("solution.mat");
                suav::matfile::write_mat(&path, &run.setup, &run.report)
                    .context("writing solution.mat")?;
                files.push("solution.mat".to_string());
            }
            _ => bail!("format {f:?} has no writer"),
        }
    }
    Ok(files)
}

/// `--fly`: the paper's flyable scenarios flown by the export (both rules in table mode) and
/// by the in-memory policy on the same sequences; writes closed_loop.json.
fn fly(a: &ExportArgs, l: &crate::folder::Loaded, built: &Built, dir: &Path) -> Result<()> {
    let noise = SensorNoise {
        sigma_p_m_w: a.noise_pm_w,
        sigma_gamma_deg: a.noise_climb_deg,
        sigma_soc: a.noise_soc,
        sigma_m_fr_g: a.noise_mfr_g,
        noise_seed: l.cfg.simulation.seed,
    };
    let init = suav::experiment::initial_distribution(&l.chain, &l.cells);
    let variants: Vec<(String, Built)> = match built {
        Built::Table(e) => [Rule::Nearest, Rule::Vote]
            .into_iter()
            .map(|r| {
                (
                    format!("{r:?}").to_lowercase(),
                    Built::Table(Box::new(e.with_rule(r))),
                )
            })
            .collect(),
        Built::Lookahead(e) => vec![("lookahead".to_string(), Built::Lookahead(e.clone()))],
    };
    let mut flights = Vec::new();
    for sc in suav::protocol::SCENARIOS.iter().filter(|s| s.flyable) {
        let x0 = [sc.soc0, l.cfg.simulation.m_fr0_g, l.cfg.simulation.p_fc0_w];
        for (rule, b) in &variants {
            let r = same_sequences(
                &l.problem,
                &l.solution,
                b.exported(),
                x0,
                &init,
                &l.cfg.simulation,
                noise,
            )
            .with_context(|| format!("flying scenario {}", sc.name))?;
            println!(
                "scenario {:4} {:9}: in-memory {:8.1} s, exported {:8.1} s ({:+.3}%), \
                 {} of {} steps differ, {} error returns",
                sc.name,
                rule,
                r.in_memory_mean_s,
                r.exported_mean_s,
                100.0 * r.relative_loss,
                r.differing_steps,
                r.steps,
                r.error_returns
            );
            let mut f = serde_json::to_value(&r)?;
            f["scenario"] = json!(sc.name);
            f["x0"] = json!(x0);
            f["rule"] = json!(rule);
            f["runs"] = json!(l.cfg.simulation.runs);
            f["seed"] = json!(l.cfg.simulation.seed);
            f["noise"] = json!(noise);
            flights.push(f);
        }
    }
    let margin = built.exported().margin().to_vec();
    let text = serde_json::to_string_pretty(&json!({ "margin": margin, "flights": flights }))?;
    write_atomic(&dir.join("closed_loop.json"), text.as_bytes())?;
    Ok(())
}

/// export.json's table-mode fields.
fn table_meta(
    export: &PolicyExport,
    l: &crate::folder::Loaded,
    opts: &ExportOptions,
) -> serde_json::Value {
    let (differ, compared) = export.differences_from_solution(&l.solution);
    let sizes = export.sizes();
    json!({
        "mode": "table",
        "summary": format!(
            "{} grid nodes x {} disturbance states: controls {} bytes, other tables {} bytes \
             ({:.0} bytes per 10,000 nodes); {differ} of {compared} admissible untied nodes \
             differ from the solution's policy table",
            sizes.nodes, sizes.disturbances, sizes.controls_bytes, sizes.other_bytes,
            sizes.bytes_per_10k_nodes
        ),
        "packing": format!("{:?}", export.packing).to_lowercase(),
        "rule": format!("{:?}", export.rule).to_lowercase(),
        "axes": export.axis_names,
        "chain_axes": export.edge_names,
        "margin": export.margin,
        "sizes": sizes,
        "fill_tied": opts.fill_tied,
        "tied_nodes": export.tied.iter().filter(|&&t| t).count(),
        "nodes_differing_from_the_solution_policy": differ,
        "admissible_untied_nodes_compared": compared,
    })
}

/// export.json's lookahead-mode fields.
fn lookahead_meta(e: &LookaheadExport) -> serde_json::Value {
    let z = e.sizes();
    json!({
        "mode": "lookahead",
        "summary": format!(
            "{} grid nodes x {} disturbance states: {} of {} values stored ({} bytes), chain \
             {} bytes, other {} bytes, {} bytes in all; Q-difference bound {:.3e}",
            z.nodes, z.disturbances, z.values_stored, z.nodes * z.disturbances, z.value_bytes,
            z.chain_bytes, z.other_bytes, z.total_bytes, e.bound()
        ),
        "axes": e.axis_names,
        "chain_axes": e.cells.edge_names,
        "margin": e.cells.margin,
        "sizes": z,
        "value_offset": e.offset,
        "value_scale": e.scale,
        "q_difference_bound": e.bound(),
    })
}
