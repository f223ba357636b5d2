//! Readers of the folders the commands write: solution folders (`suav solve`), mission
//! folders and `chain.json` files (`suav mission`), and `mission.csv` samples. Below both the
//! commands and the figures, so either can read what the other wrote.

use anyhow::{Context, Result, bail};
use std::path::Path;
use suav::experiment;
use suav::hybrid::Operating;
use suav::mission::Mission;
use suav::problem::SuavProblem;

/// A loaded solution folder.
pub struct Loaded {
    /// The configuration it was solved with.
    pub cfg: suav::Config,
    /// The chain of chain.json.
    pub chain: sdcoc::markov::EstimatedChain,
    /// The solver's disturbance states (chain cells).
    pub cells: Vec<usize>,
    /// The problem.
    pub problem: SuavProblem,
    /// The solution.
    pub solution: sdcoc::Solution,
}

/// Loads a solution folder written by `suav solve`.
pub fn load_solution_dir(dir: &Path) -> Result<Loaded> {
    check_folder_format(dir)?;
    let cfg_path = dir.join("config.toml");
    let cfg = suav::Config::from_file(&cfg_path)
        .with_context(|| format!("reading {}", cfg_path.display()))?;
    let chain = read_chain_json(&dir.join("chain.json"))?;
    let (cells, transitions, problem) =
        experiment::problem_of(&cfg, &chain).context("rebuilding the problem")?;
    let sol_path = dir.join("solution.sdcoc");
    let solution = sdcoc::Solution::load(&sol_path)
        .with_context(|| format!("reading {}", sol_path.display()))?;
    if solution.chain != transitions {
        bail!(
            "{} was not solved with the chain of {}",
            sol_path.display(),
            dir.join("chain.json").display()
        );
    }
    Ok(Loaded {
        cfg,
        chain,
        cells,
        problem,
        solution,
    })
}

/// Refuses a solution folder of a later layout than this build reads
/// ([`suav::SOLUTION_FOLDER_FORMAT`]); a folder without the key is format 1, read as it is.
pub fn check_folder_format(dir: &Path) -> Result<()> {
    let path = dir.join("solve.json");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(());
    };
    let doc: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let format = match &doc["folder_format"] {
        serde_json::Value::Null => 1,
        v => v.as_u64().with_context(|| {
            format!(
                "{}: `folder_format` = {v}, expected an integer",
                path.display()
            )
        })?,
    };
    if format > u64::from(suav::SOLUTION_FOLDER_FORMAT) {
        bail!(
            "{}: folder format {format}, written by a newer suav; this build reads formats up to {} \
             (update suav, or solve again with this one)",
            path.display(),
            suav::SOLUTION_FOLDER_FORMAT
        );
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

/// Reads a `chain.json` written by `suav mission` or `suav solve` (its `generator` block is
/// ignored).
pub fn read_chain_json(path: &Path) -> Result<sdcoc::markov::EstimatedChain> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    if let Some(o) = v.as_object_mut() {
        o.remove("generator");
    }
    let file: sdcoc::markov::ChainFile = serde_json::from_value(v)
        .with_context(|| format!("{}: not a chain file", path.display()))?;
    sdcoc::markov::EstimatedChain::from_file(file)
        .with_context(|| format!("{}: invalid chain", path.display()))
}

/// Reads a folder written by `suav mission` (or `suav solve`): the `[mission]` settings it was
/// built with (from `chain.json`'s generator), its mission (`mission.csv`) and its chain as
/// built (`chain.json`, used as it is: not recounted from the printed samples).
pub fn read_mission_dir(
    dir: &Path,
) -> Result<(
    suav::mission::MissionConfig,
    Mission,
    sdcoc::markov::EstimatedChain,
)> {
    let chain_path = dir.join("chain.json");
    let text = std::fs::read_to_string(&chain_path)
        .with_context(|| format!("reading {}", chain_path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", chain_path.display()))?;
    let mission_cfg: suav::mission::MissionConfig = serde_json::from_value(
        v["generator"]["config"]["mission"].clone(),
    )
    .with_context(|| {
        format!(
            "{}: no `generator.config.mission` block (expected a folder written by `suav mission`)",
            chain_path.display()
        )
    })?;
    let chain = read_chain_json(&chain_path)?;
    let mut mission = Mission::from_mission_csv(&dir.join("mission.csv"))
        .context("reading the mission's samples")?;
    if let Ok(segs) =
        serde_json::from_value::<Vec<suav::mission::Segment>>(v["generator"]["segments"].clone())
        && segs.iter().map(|s| s.len).sum::<usize>() == mission.len()
    {
        mission.segments = segs;
    }
    Ok((mission_cfg, mission, chain))
}
