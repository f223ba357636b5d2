//! `suav sweep`: design studies over any configuration keys (docs/sweep.md). The planning,
//! running and collecting are the library's ([`suav::sweep`]); this front end parses, shows
//! progress, submits to Slurm and draws.
//!
//! - `suav sweep plan SWEEP.toml --out DIR`: validates every point and writes the plan;
//! - `suav sweep run DIR [--shard K/N | --index I] [--jobs J]`: runs the points not finished;
//! - `suav sweep slurm DIR [--tasks N] [--time T] [--mem M] [--partition P] [--submit]`:
//!   writes `DIR/sweep.sbatch` (a job array, one shard per task) and submits it;
//! - `suav sweep status DIR`: done, failed (with the reasons), missing;
//! - `suav sweep collect DIR`: `table.csv`, `table.json`, `summary.md` and the figure.

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;
use suav::sweep::run::{PointStatus, RunObserver};
use suav::sweep::{Plan, PointResult, Selection, SweepSpec};

/// The subcommands of `suav sweep`.
#[derive(Debug, Subcommand)]
pub enum SweepCommand {
    /// Validate every point of a sweep file and write the plan (manifest, fingerprints).
    Plan(PlanArgs),
    /// Run the points of a planned sweep that are not finished (all, a shard or one).
    Run(RunArgs),
    /// Write the sbatch script of a Slurm job array running the shards; submit it.
    Slurm(SlurmArgs),
    /// How many points are done, failed (with the reasons) and missing.
    Status(crate::args::SweepDirArg),
    /// One table (CSV, JSON), a summary and the figure of a sweep's results.
    Collect(CollectArgs),
    /// Print one point's full configuration (TOML), to run it by hand with `suav solve`.
    Config(PointArgs),
}

/// A point of a sweep.
#[derive(Debug, Args)]
pub struct PointArgs {
    /// The sweep folder.
    #[command(flatten)]
    pub dir: crate::args::SweepDirArg,
    /// The point's index.
    #[arg(long)]
    pub index: usize,
}

/// Arguments of `suav sweep plan`.
#[derive(Debug, Args)]
#[command(mut_arg("out", |a| a.help("The sweep folder (created)")))]
pub struct PlanArgs {
    /// The sweep file (TOML, docs/sweep.md).
    pub sweep: PathBuf,
    /// `--out DIR` (the sweep folder, created), `--force`.
    #[command(flatten)]
    pub output: crate::args::OutArgs,
}

/// Arguments of `suav sweep run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The sweep folder.
    #[command(flatten)]
    pub dir: crate::args::SweepDirArg,
    /// Run shard K of N (0 <= K < N; contiguous blocks of points).
    #[arg(long, value_parser = parse_shard, conflicts_with = "index")]
    pub shard: Option<(usize, usize)>,
    /// Run the point of this index only.
    #[arg(long)]
    pub index: Option<usize>,
    /// Threads per point (default: SLURM_CPUS_PER_TASK where set, else every core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run failed points again (by default a rerun skips them with the finished ones).
    #[arg(long)]
    pub retry_failed: bool,
    /// `--quiet`.
    #[command(flatten)]
    pub quiet: crate::args::QuietArg,
}

/// Arguments of `suav sweep slurm`.
#[derive(Debug, Args)]
pub struct SlurmArgs {
    /// The sweep folder.
    #[command(flatten)]
    pub dir: crate::args::SweepDirArg,
    /// Array tasks (shards; default 4, at most the number of points).
    #[arg(long, default_value_t = 4)]
    pub tasks: usize,
    /// CPUs per task, the threads of each point (default 1).
    #[arg(long, default_value_t = 1)]
    pub cpus_per_task: usize,
    /// Time limit per task (sbatch --time, e.g. 01:00:00).
    #[arg(long)]
    pub time: Option<String>,
    /// Memory per task (sbatch --mem, e.g. 2G).
    #[arg(long)]
    pub mem: Option<String>,
    /// Partition (sbatch --partition).
    #[arg(long)]
    pub partition: Option<String>,
    /// Submit the script with sbatch.
    #[arg(long)]
    pub submit: bool,
    /// Overwriting a `sweep.sbatch` of the sweep folder that suav did not write.
    #[command(flatten)]
    pub force: crate::args::ForceArg,
    /// With --submit: wait until every task has ended (sbatch --wait).
    #[arg(long, requires = "submit")]
    pub wait: bool,
}

/// Arguments of `suav sweep collect`.
#[derive(Debug, Args)]
pub struct CollectArgs {
    /// The sweep folder.
    #[command(flatten)]
    pub dir: crate::args::SweepDirArg,
    /// Write the table and the summary only.
    #[arg(long)]
    pub no_figures: bool,
    /// Overwriting files of the sweep folder that suav did not write.
    #[command(flatten)]
    pub force: crate::args::ForceArg,
}

/// Parses `K/N`.
fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| format!("`{s}`: expected K/N, e.g. 0/4"))?;
    let k: usize = k
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: K is not a number"))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: N is not a number"))?;
    if n == 0 || k >= n {
        return Err(format!("`{s}`: expected 0 <= K < N"));
    }
    Ok((k, n))
}

/// Runs `suav sweep`.
pub fn run(c: SweepCommand) -> Result<()> {
    match c {
        SweepCommand::Plan(a) => plan(a),
        SweepCommand::Run(a) => run_points(a),
        SweepCommand::Slurm(a) => slurm(a),
        SweepCommand::Status(a) => status(&a.dir),
        SweepCommand::Collect(a) => collect(a),
        SweepCommand::Config(a) => {
            let plan = Plan::read(&a.dir.dir)?;
            let cfg = plan.config(a.index)?;
            print!(
                "# Point {} of the sweep {} ({}).\n{}",
                a.index,
                a.dir.dir.display(),
                plan.assignments(&plan.points[a.index].values),
                toml::to_string(&cfg).context("serialising the configuration")?
            );
            Ok(())
        }
    }
}

fn plan(a: PlanArgs) -> Result<()> {
    let text = std::fs::read_to_string(&a.sweep)
        .with_context(|| format!("reading the sweep file {}", a.sweep.display()))?;
    let spec = SweepSpec::from_toml_str(&text, &a.sweep.display().to_string())?;
    let plan = Plan::new(spec, &a.sweep).context("planning the sweep")?;
    plan.write(
        &a.output.out,
        &text,
        a.output.force.force,
        vec![(a.sweep.clone(), "the sweep file".to_string())],
    )
    .with_context(|| format!("writing the plan into {}", a.output.out.display()))?;
    eprintln!(
        "planned {} points ({} axes, {:?} design), every configuration valid; wrote {}",
        plan.points.len(),
        plan.spec.axes.len(),
        plan.spec.design.kind,
        a.output.out.join(suav::sweep::plan::PLAN_FILE).display()
    );
    Ok(())
}

/// The threads per point: `--jobs`, else `SLURM_CPUS_PER_TASK`, else none (every core).
fn threads(jobs: Option<usize>) -> Result<Option<usize>> {
    if let Some(j) = jobs {
        if j == 0 {
            bail!("--jobs 0: expected at least 1 thread");
        }
        return Ok(Some(j));
    }
    match std::env::var("SLURM_CPUS_PER_TASK") {
        Ok(v) if v.trim().is_empty() => Ok(None),
        Ok(v) => match v.trim().parse::<usize>() {
            Ok(n) if n > 0 => Ok(Some(n)),
            _ => bail!("SLURM_CPUS_PER_TASK = `{v}`: expected a positive integer"),
        },
        Err(_) => Ok(None),
    }
}

/// The progress of a run: a bar with the time left on a terminal, a line per point otherwise.
struct Progress {
    bar: Option<ProgressBar>,
    quiet: bool,
    total: usize,
    finished: usize,
    failed: usize,
    started: Instant,
}

impl RunObserver for Progress {
    fn begin(&mut self, to_run: usize, skipped: usize) {
        self.total = to_run;
        self.started = Instant::now();
        if self.quiet {
            return;
        }
        if skipped > 0 {
            eprintln!("{skipped} points already finished: skipped");
        }
        if std::io::stderr().is_terminal() {
            let b = ProgressBar::new(to_run as u64);
            b.set_style(
                ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} points [{elapsed_precise}, {eta_precise} left] {msg}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            self.bar = Some(b);
        }
    }

    fn point(&mut self, r: &PointResult) {
        self.finished += 1;
        if r.status == PointStatus::Failed {
            self.failed += 1;
        }
        // For the resume test: stall after this many points, to be killed there.
        if std::env::var("SUAV_TEST_SWEEP_STALL_AFTER")
            .ok()
            .and_then(|v| v.parse::<usize>().ok())
            == Some(self.finished)
        {
            std::thread::sleep(std::time::Duration::from_secs(3600));
        }
        if self.quiet {
            return;
        }
        let per = self.started.elapsed().as_secs_f64() / self.finished as f64;
        let left = per * (self.total - self.finished) as f64;
        match &self.bar {
            Some(b) => {
                b.set_message(format!("{} failed", self.failed));
                b.inc(1);
            }
            None => eprintln!(
                "point {} {} in {:.2} s ({}/{}, about {:.0} s left){}",
                r.index,
                if r.status == PointStatus::Done {
                    "done"
                } else {
                    "FAILED"
                },
                r.wall.total_s,
                self.finished,
                self.total,
                left,
                r.error.as_ref().map_or(String::new(), |e| format!(": {e}"))
            ),
        }
    }
}

fn run_points(a: RunArgs) -> Result<()> {
    let selection = match (a.shard, a.index) {
        (Some((k, n)), _) => Selection::Shard { k, n },
        (None, Some(i)) => Selection::Index(i),
        (None, None) => Selection::All,
    };
    let threads = threads(a.jobs)?;
    let mut progress = Progress {
        bar: None,
        quiet: a.quiet.quiet,
        total: 0,
        finished: 0,
        failed: 0,
        started: Instant::now(),
    };
    let t0 = Instant::now();
    let summary = suav::sweep::run::run(
        &a.dir.dir,
        selection,
        threads,
        a.retry_failed,
        &mut progress,
    )
    .with_context(|| format!("running the sweep {}", a.dir.dir.display()))?;
    if let Some(b) = &progress.bar {
        b.finish_and_clear();
    }
    if !a.quiet.quiet {
        eprintln!(
            "{} done, {} failed, {} skipped (finished before) in {:.1} s",
            summary.done,
            summary.failed,
            summary.skipped,
            t0.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

fn slurm(a: SlurmArgs) -> Result<()> {
    let plan = Plan::read(&a.dir.dir)?;
    if a.tasks == 0 {
        bail!("--tasks 0: expected at least 1");
    }
    let tasks = a.tasks.min(plan.points.len().max(1));
    let dir = std::fs::canonicalize(&a.dir.dir)
        .with_context(|| format!("resolving {}", a.dir.dir.display()))?;
    let exe = std::env::current_exe().context("finding the suav binary")?;
    let script = suav::sweep::slurm::sbatch_script(
        &dir,
        &exe,
        &suav::sweep::slurm::SbatchOptions {
            tasks,
            cpus_per_task: a.cpus_per_task,
            time: a.time,
            mem: a.mem,
            partition: a.partition,
            job_name: "suav-sweep".into(),
        },
    );
    let st = suav::sweep::update(&a.dir.dir, a.force.force, &["sweep.sbatch"])?;
    crate::io::write_atomic(&st.path().join("sweep.sbatch"), script.as_bytes())?;
    crate::io::commit(st)?;
    std::fs::create_dir_all(dir.join("logs"))
        .with_context(|| format!("creating {}", dir.join("logs").display()))?;
    let path = dir.join("sweep.sbatch");
    eprintln!("wrote {} ({tasks} array tasks)", path.display());
    if a.submit {
        let mut cmd = std::process::Command::new("sbatch");
        cmd.arg("--parsable");
        if a.wait {
            cmd.arg("--wait");
        }
        let out = cmd
            .arg(&path)
            .output()
            .context("running sbatch (is Slurm installed and on PATH?)")?;
        let stdout = String::from_utf8_lossy(&out.stdout);
        if !out.status.success() {
            bail!(
                "sbatch {} failed ({}): {}{}",
                path.display(),
                out.status,
                stdout.trim(),
                String::from_utf8_lossy(&out.stderr).trim()
            );
        }
        println!("{}", stdout.trim());
        eprintln!(
            "submitted job {}{}",
            stdout.trim(),
            if a.wait { ", every task ended" } else { "" }
        );
    }
    Ok(())
}

fn status(dir: &Path) -> Result<()> {
    let s = suav::sweep::collect::status(dir)?;
    println!(
        "{} points: {} done, {} failed, {} missing",
        s.total,
        s.done,
        s.failed.len(),
        s.missing.len()
    );
    for (i, e) in &s.failed {
        println!("failed {i}: {e}");
    }
    if !s.missing.is_empty() {
        let shown: Vec<String> = s.missing.iter().take(20).map(|i| i.to_string()).collect();
        println!(
            "missing: {}{}",
            shown.join(", "),
            if s.missing.len() > 20 { ", ..." } else { "" }
        );
    }
    Ok(())
}

fn collect(a: CollectArgs) -> Result<()> {
    let (c, st) = suav::sweep::collect::collect(&a.dir.dir, a.force.force)
        .with_context(|| format!("collecting {}", a.dir.dir.display()))?;
    if !a.no_figures {
        crate::figures::sweep::render_sweep(st.path(), &c.plan, &c.table, &c.status)
            .context("drawing the sweep's figure")?;
    }
    crate::io::commit(st)?;
    print!("{}", c.summary);
    eprintln!(
        "wrote {}, table.json and summary.md",
        a.dir.dir.join("table.csv").display()
    );
    Ok(())
}
