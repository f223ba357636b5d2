//! Readers of the folders the commands write: solution folders (`suav solve`), mission
//! folders and `chain.json` files (`suav mission`), and `mission.csv` samples. Below both the
//! commands and the figures, so either can read what the other wrote.

use anyhow::{Context, Result, bail};
use std::path::Path;
use suav::hybrid::Operating;
use suav::mission::Mission;
use suav::output::{CheckpointRecord, Fingerprint, Manifest, SolverPart, differing_keys};

/// A loaded solution folder ([`suav::solution_dir::LoadedSolution`]).
pub type Loaded = suav::solution_dir::LoadedSolution;

/// Reads a folder's manifest and checks every file it lists ([`Manifest::read_verified`]).
pub fn read_manifest(dir: &Path) -> Result<Manifest> {
    Manifest::read_verified(dir).with_context(|| format!("reading the folder {}", dir.display()))
}

/// Loads a solution folder written by `suav solve` ([`suav::solution_dir::load`]): its
/// manifest is required and every file checked against it; its configuration, chain and
/// solution must match the fingerprint it records.
pub fn load_solution_dir(dir: &Path) -> Result<Loaded> {
    suav::solution_dir::load(dir)
        .with_context(|| format!("reading the solution folder {}", dir.display()))
}

/// Says on standard error, for every command that uses a solution, that it is not verified
/// (an unconverged solve, uncertified bounds), naming the folder; returns the reasons.
pub fn warn_unverified(dir: &Path, l: &Loaded) -> Vec<String> {
    let why = &l.manifest.unverified;
    if !why.is_empty() {
        eprintln!(
            "warning: the solution in {} is NOT verified: its solve {}; what follows from it \
             is not a verified value",
            dir.display(),
            why.join(", ")
        );
    }
    why.clone()
}

/// A mismatch between what a solution (or checkpoint) was computed with and what a run is
/// asked to use: the differing parts, and for the parameters and solver settings the keys.
pub fn mismatch_text(
    parts: &[&str],
    params: (&suav::params::SuavParams, &suav::params::SuavParams),
    solver: (&sdcoc::Config, &sdcoc::Config),
) -> String {
    let json = |v: serde_json::Result<serde_json::Value>| v.unwrap_or_default();
    let mut keys = differing_keys(
        "params",
        &json(serde_json::to_value(params.0)),
        &json(serde_json::to_value(params.1)),
        5,
    );
    keys.extend(differing_keys(
        "solver",
        &json(serde_json::to_value(SolverPart::of(solver.0))),
        &json(serde_json::to_value(SolverPart::of(solver.1))),
        5,
    ));
    let parts: Vec<&str> = parts
        .iter()
        .copied()
        .filter(|p| *p != "folder format")
        .collect();
    let verb = if parts.len() == 1 && parts[0] != "parameters" {
        "differs"
    } else {
        "differ"
    };
    format!(
        "the {} {verb}{}",
        parts.join(", "),
        if keys.is_empty() {
            String::new()
        } else {
            format!(" ({})", keys.join("; "))
        }
    )
}

/// Before a solve into `dir`: with `resume` and a checkpoint there, refuses it unless
/// `checkpoint.json` beside it records the same parameters, grid, chain and solver settings;
/// when the run writes checkpoints, records its own fingerprint in `checkpoint.json`.
pub fn guard_checkpoint(
    cfg: &suav::Config,
    setup: &suav::experiment::Setup,
    dir: &Path,
    resume: bool,
) -> Result<()> {
    let checkpoint = dir.join("checkpoint.sdcoc");
    let record_path = dir.join("checkpoint.json");
    let scfg = cfg.solver.to_sdcoc();
    let here = CheckpointRecord {
        fingerprint: Fingerprint::of(&cfg.params, &setup.grid, &setup.transitions, &scfg),
        params: cfg.params.clone(),
        solver: scfg,
    };
    if resume && checkpoint.exists() {
        let text = std::fs::read_to_string(&record_path).with_context(|| {
            format!(
                "--resume: {} has no readable {} beside it to say which run wrote it (an older \
                 suav, or not suav); solve again without --resume",
                checkpoint.display(),
                record_path.display()
            )
        })?;
        let stored: CheckpointRecord = serde_json::from_str(&text).with_context(|| {
            format!(
                "--resume: {} is not a checkpoint record; solve again without --resume",
                record_path.display()
            )
        })?;
        let parts = stored.fingerprint.differences(&here.fingerprint);
        if !parts.is_empty() {
            bail!(
                "--resume: {} was written by a run with other settings: {}; resume with that \
                 run's configuration, or solve again without --resume",
                checkpoint.display(),
                mismatch_text(
                    &parts,
                    (&stored.params, &here.params),
                    (&stored.solver, &here.solver)
                )
                .replace(" in the solution,", " in the checkpoint,")
            );
        }
    }
    if cfg.solver.checkpoint_every > 0 {
        crate::io::write_atomic(
            &record_path,
            &serde_json::to_vec_pretty(&here).context("serialising checkpoint.json")?,
        )?;
    }
    Ok(())
}

/// Reads the `(P_M, gamma)` columns of a mission.csv.
pub fn read_mission_samples(path: &Path) -> Result<Vec<Operating>> {
    let mut r =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    let headers = r.headers()?.clone();
    let col = |name: &str| {
        headers
            .iter()
            .position(|h| h == name)
            .with_context(|| format!("{}: no column `{name}`", path.display()))
    };
    let (pm, g) = (col("motor_power_w")?, col("gamma_deg")?);
    let mut out = Vec::new();
    for (k, rec) in r.records().enumerate() {
        let rec = rec.with_context(|| format!("{}: line {}", path.display(), k + 2))?;
        let num = |c: usize| -> Result<f64> {
            rec.get(c)
                .unwrap_or("")
                .parse::<f64>()
                .with_context(|| format!("{}: line {}: not a number", path.display(), k + 2))
        };
        out.push(Operating {
            p_m_w: num(pm)?,
            gamma_deg: num(g)?,
        });
    }
    if out.is_empty() {
        bail!("{}: no samples", path.display());
    }
    Ok(out)
}

/// Reads a `chain.json` written by `suav mission` or `suav solve`
/// ([`suav::solution_dir::read_chain_json`]).
pub fn read_chain_json(path: &Path) -> Result<sdcoc::markov::EstimatedChain> {
    suav::solution_dir::read_chain_json(path).map_err(Into::into)
}

/// Reads a folder written by `suav mission` (or `suav solve`): the `[mission]` settings it was
/// built with (from `chain.json`'s generator, [`suav::mission::ChainGenerator`]), its mission (`mission.csv`) and its chain as
/// built (`chain.json`, used as it is: not recounted from the printed samples).
pub fn read_mission_dir(
    dir: &Path,
) -> Result<(
    suav::mission::MissionConfig,
    Mission,
    sdcoc::markov::EstimatedChain,
)> {
    read_manifest(dir)?;
    let chain_path = dir.join("chain.json");
    let generator = suav::mission::ChainGenerator::read(&chain_path)?;
    let chain = read_chain_json(&chain_path)?;
    let mut mission = Mission::from_mission_csv(&dir.join("mission.csv"))
        .context("reading the mission's samples")?;
    if let Some(segs) = generator.segments
        && segs.iter().map(|s| s.len).sum::<usize>() == mission.len()
    {
        mission.segments = segs;
    }
    Ok((generator.mission, mission, chain))
}
