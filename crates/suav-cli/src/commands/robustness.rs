//! `suav robustness`: the data-sufficiency study (see `suav::robustness`): chains counted from
//! growing parts of the mission and from block-bootstrap resamples of its cycles (or of its
//! logs, for a mission pooled from several sources), each solved
//! nominally, with a prior and robustly at `delta = 1`, and flown in the full-data chain.
//! Writes `robustness.json`, `robustness.md` and `figures/robustness_learning_curve.*`.

use crate::io::{load_config, write_atomic};
use anyhow::{Context, Result};
use clap::Args;
use suav::robustness::{StudyConfig, markdown, run as run_study};

/// Arguments of `suav robustness`.
#[derive(Debug, Args)]
#[command(
    mut_arg("config", |a| a.help("Configuration file (default: the tool's defaults; \
        `configs/paper.toml` for the paper's grid)")),
)]
pub struct RobustnessArgs {
    /// `--config`.
    #[command(flatten)]
    pub config: crate::args::ConfigArg,
    /// The amounts of data, in cycles of the mission, or in logs when the mission pools several
    /// sources (each log a block; comma-separated; default 1,3,9).
    #[arg(long, value_delimiter = ',', default_values_t = [1usize, 3, 9])]
    pub cycles: Vec<usize>,
    /// Block-bootstrap resamples per amount, beside the first cycles (default 2).
    #[arg(long, default_value_t = 2)]
    pub resamples: usize,
    /// Start SOCs (comma-separated; default 0.21,0.5,0.8).
    #[arg(long, value_delimiter = ',', default_values_t = [0.21, 0.5, 0.8])]
    pub starts: Vec<f64>,
    /// Confidence 1 - alpha of the robust sets (default 0.95).
    #[arg(long, default_value_t = 0.95)]
    pub confidence: f64,
    /// Shape of the robust sets: l1 (an L1 ball per row, Weissman's radius), kl (a box of
    /// binomial Chernoff/KL intervals per successor; tighter for concentrated rows) or
    /// dirichlet (an L1 ball per row whose radius is the credible radius of the row's Dirichlet
    /// posterior: a Bayesian statement, with smaller radii than l1).
    #[arg(long, value_enum, default_value = "l1")]
    pub robust_set: RobustSet,
    /// The policies solved and flown per case (comma-separated; default the four solves:
    /// nominal, prior, robust, robust_row). The robust solves are the slow part: `nominal,prior`
    /// gives the learning curve of the counted and the prior-smoothed chains alone.
    /// `percentile`, listed last, adds per start the policy of the others with the largest
    /// posterior quantile (its promise; needs `--posterior-samples` of 2 or more).
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [
        VariantArg::Nominal, VariantArg::Prior, VariantArg::Robust, VariantArg::RobustRow])]
    pub variants: Vec<VariantArg>,
    /// The prior of the prior-smoothed and robust chains: the least pseudo-count per row
    /// (default 1), spread uniformly over the cells within `--prior-reach` bins.
    #[arg(long, default_value_t = 1.0)]
    pub prior_pseudo_count: f64,
    /// The prior: the least total count per row, prior included (default 20).
    #[arg(long, default_value_t = 20.0)]
    pub prior_min_count: f64,
    /// The prior: how far, in bins along each axis of the chain, it spreads (default 1). A
    /// reach of 2 or more gives rows to cells two bins beyond the logged ones (steeper climbs
    /// than any in the data, where the cells exist: with `gamma_envelope_deg`).
    #[arg(long, default_value_t = 1)]
    pub prior_reach: usize,
    /// The cells each case's chain is counted on: full (the full data's cells for every case,
    /// default) or own (each case's own, as `[mission.chain]` sets them for the data it
    /// counts: a short log has no cell beyond its range unless an envelope gives one).
    #[arg(long, value_enum, default_value = "full")]
    pub cells: CellsArg,
    /// Posterior samples of each case's chain behind every policy's posterior lower bound
    /// (the `1 - confidence` quantile of the policy's value over chains drawn from the
    /// rows' Dirichlet posterior; default 40; 0: none).
    #[arg(long, default_value_t = 40)]
    pub posterior_samples: usize,
    // `--runs` and `--seed` have defaults of the study's own (`StudyConfig::default()`), not
    // the configuration's: not `crate::args::{RunsArg, SeedArg}`.
    /// Monte Carlo runs per flight (default 300).
    #[arg(long, default_value_t = 300)]
    pub runs: usize,
    /// Seed of the runs and resamples (default 17).
    #[arg(long, default_value_t = 17)]
    pub seed: u64,
    /// Where the mission comes from (default: the configuration's sources).
    #[command(flatten)]
    pub source: super::source::SourceArgs,
    /// `--quiet`, `--out DIR`, `--force`.
    #[command(flatten)]
    pub output: crate::args::OutputArgs,
}

/// `--cells`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CellsArg {
    /// The full data's cells for every case.
    Full,
    /// Each case's own cells.
    Own,
}

/// `--variants`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum VariantArg {
    /// The counts as they are.
    Nominal,
    /// The counts with the prior's pseudo-counts.
    Prior,
    /// The prior's chain solved robustly, all rows' sets at once.
    Robust,
    /// The prior's chain solved robustly, each row's set on its own.
    RobustRow,
    /// Per start, the policy of the others with the largest posterior quantile (listed last).
    Percentile,
}

impl VariantArg {
    /// The library's variant.
    pub fn variant(self) -> suav::robustness::Variant {
        use suav::robustness::Variant;
        match self {
            VariantArg::Nominal => Variant::Nominal,
            VariantArg::Prior => Variant::Prior,
            VariantArg::Robust => Variant::Robust,
            VariantArg::RobustRow => Variant::RobustRow,
            VariantArg::Percentile => Variant::Percentile,
        }
    }
}

/// `--robust-set`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RobustSet {
    /// An L1 ball per row.
    L1,
    /// A box of KL intervals per row.
    Kl,
    /// An L1 ball per row, radius from the row's Dirichlet posterior (a Bayesian credible set).
    Dirichlet,
}

impl RobustSet {
    /// The library's shape.
    pub fn shape(self) -> sdcoc::robust::SetShape {
        match self {
            RobustSet::L1 => sdcoc::robust::SetShape::L1,
            RobustSet::Kl => sdcoc::robust::SetShape::Kl,
            RobustSet::Dirichlet => sdcoc::robust::SetShape::Dirichlet,
        }
    }
}

/// Runs `suav robustness`.
pub fn run(a: RobustnessArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    let mut cfg = load_config(a.config.path())?;
    a.source.apply(&mut cfg);
    cfg.validate().context("checking the settings")?;
    let study = StudyConfig {
        amounts: a.cycles.clone(),
        resamples: a.resamples,
        starts: a.starts.clone(),
        confidence: a.confidence,
        shape: a.robust_set.shape(),
        runs: a.runs,
        seed: a.seed,
        variants: a.variants.iter().map(|v| v.variant()).collect(),
        posterior_samples: a.posterior_samples,
        cells: match a.cells {
            CellsArg::Full => suav::robustness::CaseCells::Full,
            CellsArg::Own => suav::robustness::CaseCells::Own,
        },
        prior: sdcoc::markov::Prior {
            pseudo_count: a.prior_pseudo_count,
            min_count: a.prior_min_count,
            reach: a.prior_reach,
        },
        ..StudyConfig::default()
    };
    // Before the output folder is touched; where the blocks are known only from the data (a
    // PX4 log's segments), the study checks the amounts against them when it has read it.
    study
        .check(suav::robustness::blocks_in(&cfg).unwrap_or(usize::MAX))
        .context("checking the study's settings")?;
    let out = &a.output;
    let st = crate::io::open_out_of(out.out(), "robustness", out.force(), &cfg, a.config.path())?;
    let quiet = out.quiet();
    let mut progress = |s: &str| {
        if !quiet {
            eprintln!("  [{:6.1} s] {s}", t0.elapsed().as_secs_f64());
        }
    };
    let result = run_study(&cfg, &study, &mut progress).context("running the study")?;
    write_atomic(
        &st.path().join("robustness.json"),
        &serde_json::to_vec_pretty(&result).context("serialising robustness.json")?,
    )?;
    let md = markdown(&result);
    write_atomic(&st.path().join("robustness.md"), md.as_bytes())?;
    crate::figures::render_robustness(st.path(), &result).context("drawing the figure")?;
    crate::io::commit(st)?;
    if !quiet {
        println!("{md}");
        eprintln!(
            "robustness: {:.1} s; wrote {}",
            t0.elapsed().as_secs_f64(),
            out.out().display()
        );
    }
    Ok(())
}

/// The flags of `suav solve --robust` (flattened into `suav solve`'s arguments).
#[derive(Debug, Args)]
pub struct RobustSolveArgs {
    /// Robust solve (sdcoc::robust, robust modified policy iteration): the worst case over a
    /// set around each row of the chain (`--robust-set`), sized from the row's counts; from the nominal
    /// value. solve.json records the robust value and its certified lower bound per start
    /// (key `robust`).
    #[arg(long, conflicts_with_all = ["adapt_grid", "resume"])]
    pub robust: bool,
    /// Confidence 1 - alpha of the robust sets (default 0.95).
    #[arg(long, default_value_t = 0.95, requires = "robust")]
    pub robust_confidence: f64,
    /// The level holds for each row's set on its own instead of for all rows at once
    /// (smaller radii, a weaker statement; docs/robustness.md).
    #[arg(long, requires = "robust")]
    pub robust_per_row: bool,
    /// Shape of the robust sets: l1 (Weissman's radius, default), kl (boxes of KL intervals)
    /// or dirichlet (L1 balls of the rows' Dirichlet credible radius; a Bayesian statement).
    #[arg(long, value_enum, default_value = "l1", requires = "robust")]
    pub robust_set: RobustSet,
}

impl RobustSolveArgs {
    /// The robust solve of `setup` with `cfg`'s solver settings, if `--robust` is given.
    pub fn solve(
        &self,
        cfg: &suav::Config,
        setup: &suav::experiment::Setup,
    ) -> Result<Option<suav::robustness::RobustSolve>> {
        if !self.robust {
            return Ok(None);
        }
        let statement = if self.robust_per_row {
            sdcoc::robust::Confidence::PerRow
        } else {
            sdcoc::robust::Confidence::AllRows
        };
        let sets = (self.robust_confidence, statement, self.robust_set.shape());
        suav::robustness::solve_for_folder(cfg, setup, sets)
            .map(Some)
            .context("the robust solve")
    }
}

/// The `robust` record of `solve.json` of a robust solve.
pub fn record_of(
    robust: &Option<suav::robustness::RobustSolve>,
) -> Result<Option<(&'static str, serde_json::Value)>> {
    robust
        .as_ref()
        .map(|r| {
            serde_json::to_value(&r.record)
                .map(|v| ("robust", v))
                .context("serialising the robust record")
        })
        .transpose()
}
