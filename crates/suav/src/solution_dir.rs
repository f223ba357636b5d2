//! The solution folder (`suav solve`; `suav.Solution.save` in Python): the bytes of its
//! documents, writing it, and loading it back with its manifest and fingerprint checked. Its
//! layout is [`crate::SOLUTION_FOLDER_FORMAT`]; every front end writes and reads it through
//! this module, so a folder written by one is read by the others.
//!
//! The folder holds `solution.sdcoc` (the value, policy table, grid, chain and settings in the
//! sdcoc binary format), `value.npy`, `policy.npy`, `residuals.npy`, `axis_<a>.npy`,
//! `config.toml` (the effective configuration), `mission.csv`, `chain.json`,
//! `convergence.csv` (iteration, residual, seconds), `solve.json` and `manifest.json`.

use crate::experiment::{self, Setup};
use crate::mission::{Mission, MissionSummary};
use crate::output::{Fingerprint, Manifest, StageOptions, Staging};
use crate::problem::SuavProblem;
use crate::{Config, Error, Result};
use sdcoc::markov::EstimatedChain;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The tool and version that every document records (`suav 0.1.0`).
fn tool() -> String {
    format!("suav {}", env!("CARGO_PKG_VERSION"))
}

fn input(file: &Path, reason: impl Into<String>) -> Error {
    Error::Input {
        file: file.to_path_buf(),
        line: None,
        reason: reason.into(),
    }
}

/// The `chain.json` document: the chain, and what made it.
#[derive(serde::Serialize)]
struct ChainDocument<'a> {
    #[serde(flatten)]
    chain: sdcoc::markov::ChainFile,
    generator: Generator<'a>,
}

#[derive(serde::Serialize)]
struct Generator<'a> {
    tool: String,
    speed_source: String,
    elevation_source: String,
    sources: Vec<String>,
    segments: &'a [crate::mission::Segment],
    fingerprint: String,
    summary: &'a MissionSummary,
    config: &'a Config,
}

/// The bytes of `mission.csv`.
pub fn mission_csv(m: &Mission) -> Result<Vec<u8>> {
    let name = Path::new("mission.csv");
    let csv_err = |e: csv::Error| input(name, format!("writing: {e}"));
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(crate::mission::MISSION_CSV_COLUMNS)
        .map_err(csv_err)?;
    for k in 0..m.len() {
        w.write_record(&[
            format!("{}", m.t_s[k]),
            format!("{:.6}", m.speed_mps[k]),
            format!("{:.6}", m.accel_mps2[k]),
            format!("{:.6}", m.gamma_deg[k]),
            format!("{:.6}", m.gamma_rate_degps[k]),
            format!("{:.3}", m.altitude_m[k]),
            format!("{:.6}", m.rho_kgpm3[k]),
            format!("{:.6}", m.thrust_n[k]),
            format!("{:.4}", m.motor_power_w[k]),
        ])
        .map_err(csv_err)?;
    }
    w.into_inner()
        .map_err(|e| input(name, format!("finishing: {e}")))
}

/// The bytes of `mission.csv` and `chain.json` of a mission and its chain, and the chain's
/// warnings (with a note when the elevation profile was flown back and forth).
pub fn mission_files(
    cfg: &Config,
    mission: &Mission,
    chain: &EstimatedChain,
) -> Result<(Vec<u8>, Vec<u8>, Vec<String>)> {
    let summary = mission.summary();
    let mut file = chain.to_file();
    if summary.back_and_forth {
        file.warnings.insert(
            0,
            format!(
                "the elevation profile ({:.1} km) is shorter than the distance flown ({:.1} km): \
                 it was flown back and forth, {} passes",
                summary.profile_length_m / 1e3,
                summary.distance_m / 1e3,
                summary.profile_passes
            ),
        );
    }
    file.warnings
        .extend(crate::mission::thin_chain_warnings(mission, chain, None));
    file.warnings
        .extend(crate::mission::unflyable_warning(&cfg.params, mission));
    let warnings = file.warnings.clone();
    let doc = ChainDocument {
        chain: file,
        generator: Generator {
            tool: tool(),
            speed_source: mission.speed_source.display().to_string(),
            elevation_source: mission.elevation_source.display().to_string(),
            sources: mission.sources(),
            segments: &mission.segments,
            fingerprint: mission.fingerprint(),
            summary: &summary,
            config: cfg,
        },
    };
    let csv_bytes = mission_csv(mission)?;
    let mut json = serde_json::to_vec_pretty(&doc)
        .map_err(|e| input(Path::new("chain.json"), format!("serialising: {e}")))?;
    json.push(b'\n');
    Ok((csv_bytes, json, warnings))
}

/// What every output records about its mission: the summary, the sources, the segments,
/// the fingerprint of the samples ([`Mission::fingerprint`]) and the notes on a thin chain
/// (`mission` of `solve.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissionRecord {
    /// The mission's figures.
    #[serde(flatten)]
    pub summary: MissionSummary,
    /// Its sources.
    pub sources: Vec<String>,
    /// Its missions, when several are pooled.
    pub segments: Vec<crate::mission::Segment>,
    /// SHA-256 of its samples.
    pub fingerprint_sha256: String,
    /// The notes on a thin chain.
    pub thin_chain_warnings: Vec<String>,
}

impl MissionRecord {
    /// The record of `setup`'s mission and chain.
    pub fn of(setup: &Setup) -> Self {
        let m = &setup.mission;
        Self {
            summary: m.summary(),
            sources: m.sources(),
            segments: m.segments.clone(),
            fingerprint_sha256: m.fingerprint(),
            thin_chain_warnings: crate::mission::thin_chain_warnings(m, &setup.chain, None),
        }
    }
}

/// The bytes of a JSON document as the tool writes them: pretty, with every object's keys in
/// sorted order (whatever the order of a struct's fields).
pub fn json_bytes<T: Serialize>(doc: &T) -> serde_json::Result<Vec<u8>> {
    serde_json::to_vec_pretty(&serde_json::to_value(doc)?)
}

/// The state grid as `solve.json` records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridRecord {
    /// SOC nodes.
    pub soc_points: usize,
    /// Hydrogen nodes.
    pub fuel_points: usize,
    /// Fuel cell load nodes.
    pub p_fc_points: usize,
    /// All nodes.
    pub nodes: usize,
    /// The highest fuel cell load of the grid \[W\].
    pub p_fc_max_w: f64,
    /// The SOC axis.
    pub soc_nodes: Vec<f64>,
    /// The hydrogen axis \[g\].
    pub fuel_nodes_g: Vec<f64>,
    /// The fuel cell load axis \[W\].
    pub p_fc_nodes_w: Vec<f64>,
}

/// A number that a JSON document may hold as `null` (not a number, which JSON cannot write).
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// A number that JSON holds as `null` because it is infinite (the parts of the certified
/// bounds that are "infinite if unavailable", e.g. the shifts at `delta = 1`).
fn inf_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
}

/// [`sdcoc::solver::Bounds`] as `solve.json` holds them (its infinite parts written `null`).
#[derive(Deserialize)]
struct BoundsRecord {
    jacobi_residual: f64,
    lower_violation: f64,
    #[serde(deserialize_with = "inf_if_null")]
    upper_scale_minus_one: f64,
    #[serde(deserialize_with = "inf_if_null")]
    upper_shift: f64,
    abs_gap: f64,
    rel_gap: f64,
    verified: bool,
    lower_scale: f64,
    #[serde(deserialize_with = "inf_if_null")]
    lower_shift: f64,
    r_min: f64,
}

/// The bounds of `solve.json`, their infinite parts read back as infinite.
fn bounds_of_json<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Option<sdcoc::solver::Bounds>, D::Error> {
    Ok(
        Option::<BoundsRecord>::deserialize(d)?.map(|b| sdcoc::solver::Bounds {
            jacobi_residual: b.jacobi_residual,
            lower_violation: b.lower_violation,
            upper_scale_minus_one: b.upper_scale_minus_one,
            upper_shift: b.upper_shift,
            abs_gap: b.abs_gap,
            rel_gap: b.rel_gap,
            verified: b.verified,
            lower_scale: b.lower_scale,
            lower_shift: b.lower_shift,
            r_min: b.r_min,
        }),
    )
}

/// `solve.json`: the solve's settings, figures, verification and mission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveDocument {
    /// The tool that wrote it.
    pub tool: String,
    /// The folder's format ([`crate::SOLUTION_FOLDER_FORMAT`]).
    pub folder_format: u32,
    /// The state grid.
    pub grid: GridRecord,
    /// The solver's disturbance states.
    pub disturbance_states: usize,
    /// Cells of the chain.
    pub chain_cells: usize,
    /// The chain cells of the solver's disturbance states.
    pub solver_cells: Vec<usize>,
    /// Discount factor.
    pub delta: f64,
    /// Stopping tolerance asked for.
    pub epsilon: f64,
    /// The solution method.
    pub method: sdcoc::solver::Method,
    /// Storage precision of the value.
    pub precision: sdcoc::solver::Precision,
    /// The tolerance the solve stopped at.
    #[serde(deserialize_with = "nan_if_null")]
    pub stop_tolerance: f64,
    /// Iterations (or passes).
    pub iterations: usize,
    /// The last residual.
    #[serde(deserialize_with = "nan_if_null")]
    pub final_residual: f64,
    /// Solve time \[s\].
    #[serde(deserialize_with = "nan_if_null")]
    pub seconds: f64,
    /// Why it stopped.
    pub termination: sdcoc::Termination,
    /// Whether it converged.
    pub converged: bool,
    /// Whether it converged with certified bounds.
    pub verified: bool,
    /// Why it is not verified; empty when it is.
    pub unverified: Vec<String>,
    /// The solution's fingerprint.
    pub fingerprint: Fingerprint,
    /// Bellman sweeps, in units of one full sweep.
    #[serde(deserialize_with = "nan_if_null")]
    pub sweeps: f64,
    /// The certified bounds (infinite parts written `null`, read back as infinite).
    #[serde(deserialize_with = "bounds_of_json")]
    pub bounds: Option<sdcoc::solver::Bounds>,
    /// The mission.
    pub mission: MissionRecord,
    /// Records a command adds beside the solve's own (`robust`: the robust solve of `suav
    /// solve --robust`, [`crate::robustness::solve_for_folder`]), by key.
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl SolveDocument {
    /// The document of `report`, solved on `setup`, with its fingerprint and why it is not
    /// verified.
    pub fn of(
        setup: &Setup,
        report: &sdcoc::solver::Report,
        fingerprint: Fingerprint,
        unverified: Vec<String>,
    ) -> Self {
        let sol = &report.solution;
        let axes = sol.grid.axes();
        Self {
            tool: tool(),
            folder_format: crate::SOLUTION_FOLDER_FORMAT,
            grid: GridRecord {
                soc_points: axes[0].len(),
                fuel_points: axes[1].len(),
                p_fc_points: axes[2].len(),
                nodes: sol.grid.n_nodes(),
                p_fc_max_w: axes[2].max(),
                soc_nodes: axes[0].points().to_vec(),
                fuel_nodes_g: axes[1].points().to_vec(),
                p_fc_nodes_w: axes[2].points().to_vec(),
            },
            disturbance_states: setup.cells.len(),
            chain_cells: setup.chain.cells().len(),
            solver_cells: setup.cells.clone(),
            delta: sol.config.delta,
            epsilon: sol.config.epsilon,
            method: sol.config.method,
            precision: sol.config.precision,
            stop_tolerance: report.stop_tolerance,
            iterations: sol.iterations,
            final_residual: sol.final_residual(),
            seconds: sol.seconds,
            termination: sol.termination,
            converged: sol.termination == sdcoc::Termination::Converged,
            verified: unverified.is_empty(),
            unverified,
            fingerprint,
            sweeps: report.sweeps,
            bounds: report.bounds,
            mission: MissionRecord::of(setup),
            extra: serde_json::Map::new(),
        }
    }

    /// Reads the `solve.json` of a solution folder.
    pub fn read(dir: &Path) -> Result<Self> {
        let path = dir.join("solve.json");
        let text = std::fs::read_to_string(&path).map_err(|source| Error::Io {
            path: path.clone(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|e| input(&path, format!("not a solve.json: {e}")))
    }
}

/// Why a solve's result is not verified: it did not converge, or its bounds are not
/// certified; empty when it is.
pub fn unverified_reasons(report: &sdcoc::solver::Report) -> Vec<String> {
    let mut out = Vec::new();
    if report.solution.termination != sdcoc::Termination::Converged {
        out.push("did NOT converge (iteration cap)".to_string());
    }
    match report.bounds {
        Some(b) if b.verified => {}
        Some(_) => out.push("bounds NOT certified".to_string()),
        None => out.push("no certified bounds".to_string()),
    }
    out
}

/// The documents of a solution folder besides the solver's own files (`solution.sdcoc` and
/// the `.npy` arrays): their names and bytes, the solution's fingerprint and why it is not
/// verified.
#[derive(Debug, Clone)]
pub struct SolutionDocuments {
    /// `config.toml`, `mission.csv`, `chain.json`, `convergence.csv`, `solve.json`, in the
    /// order they are written.
    pub files: Vec<(&'static str, Vec<u8>)>,
    /// The solution's fingerprint (recorded in the manifest and `solve.json`).
    pub fingerprint: Fingerprint,
    /// Why the solve is not verified; empty when it is.
    pub unverified: Vec<String>,
}

/// The documents of the solution folder of `report`, solved with `cfg` on `setup`.
pub fn solution_documents(
    cfg: &Config,
    setup: &Setup,
    report: &sdcoc::solver::Report,
) -> Result<SolutionDocuments> {
    solution_documents_with(cfg, setup, report, None)
}

/// [`solution_documents`] with `extra`, a key and its record (e.g. `robust`, the robust
/// solve's record of `suav::robustness`), added to `solve.json`.
pub fn solution_documents_with(
    cfg: &Config,
    setup: &Setup,
    report: &sdcoc::solver::Report,
    extra: Option<(&str, serde_json::Value)>,
) -> Result<SolutionDocuments> {
    let sol = &report.solution;
    let fingerprint = Fingerprint::of(&cfg.params, &sol.grid, &sol.chain, &cfg.solver.to_sdcoc());
    let unverified = unverified_reasons(report);
    let toml_text = toml::to_string(cfg).map_err(|e| Error::Config {
        file: "config.toml".into(),
        message: format!("serialising the configuration: {e}"),
    })?;
    let config_toml = format!(
        "# Effective configuration of this run ({}).\n{toml_text}",
        tool()
    );
    let (csv_bytes, chain_json, _) = mission_files(cfg, &setup.mission, &setup.chain)?;
    let conv_name = Path::new("convergence.csv");
    let csv_err = |e: csv::Error| input(conv_name, format!("writing: {e}"));
    let mut conv = csv::Writer::from_writer(Vec::new());
    conv.write_record(["iteration", "residual", "seconds"])
        .map_err(csv_err)?;
    let mut elapsed = 0.0;
    for (k, (r, s)) in sol.residuals.iter().zip(&sol.iteration_seconds).enumerate() {
        elapsed += s;
        conv.write_record(&[
            (k + 1).to_string(),
            format!("{r:e}"),
            format!("{elapsed:.6}"),
        ])
        .map_err(csv_err)?;
    }
    let conv = conv
        .into_inner()
        .map_err(|e| input(conv_name, format!("finishing: {e}")))?;
    let mut doc = SolveDocument::of(setup, report, fingerprint.clone(), unverified.clone());
    if let Some((key, record)) = extra {
        doc.extra.insert(key.to_string(), record);
    }
    let solve_json = json_bytes(&doc)
        .map_err(|e| input(Path::new("solve.json"), format!("serialising: {e}")))?;
    Ok(SolutionDocuments {
        files: vec![
            ("config.toml", config_toml.into_bytes()),
            ("mission.csv", csv_bytes),
            ("chain.json", chain_json),
            ("convergence.csv", conv),
            ("solve.json", solve_json),
        ],
        fingerprint,
        unverified,
    })
}

/// Writes the files of a solution folder into `dir` (the solver's files, then the documents,
/// each through `write`, which writes one file atomically) and returns the folder's manifest
/// with the fingerprint, not yet written (the caller commits it: [`Staging::commit`], or
/// [`Manifest::write`] for a folder inside a larger run).
pub fn write_files(
    dir: &Path,
    cfg: &Config,
    setup: &Setup,
    report: &sdcoc::solver::Report,
    write: &mut dyn FnMut(&Path, &[u8]) -> std::io::Result<()>,
) -> Result<SolutionDocuments> {
    write_files_with(dir, cfg, setup, report, None, write)
}

/// [`write_files`] with `extra` added to `solve.json` ([`solution_documents_with`]).
pub fn write_files_with(
    dir: &Path,
    cfg: &Config,
    setup: &Setup,
    report: &sdcoc::solver::Report,
    extra: Option<(&str, serde_json::Value)>,
    write: &mut dyn FnMut(&Path, &[u8]) -> std::io::Result<()>,
) -> Result<SolutionDocuments> {
    let sol = &report.solution;
    sol.save(&dir.join("solution.sdcoc"))?;
    sol.write_npy(dir)?;
    let docs = solution_documents_with(cfg, setup, report, extra)?;
    for (name, bytes) in &docs.files {
        let path = dir.join(name);
        write(&path, bytes).map_err(|source| Error::Io { path, source })?;
    }
    Ok(docs)
}

/// Saves the solution folder of `report` into `out` (created if needed) through a staging
/// folder committed with its manifest ([`Staging`]), as `suav solve --out` does: a folder
/// that holds another command's output, or files no run of suav wrote, is refused unless
/// `force`.
pub fn save(
    out: &Path,
    cfg: &Config,
    setup: &Setup,
    report: &sdcoc::solver::Report,
    force: bool,
) -> Result<Manifest> {
    let st = Staging::begin(
        out,
        StageOptions {
            command: "solve".into(),
            force,
            inputs: Vec::new(),
        },
    )?;
    let docs = write_files(st.path(), cfg, setup, report, &mut |p, b| {
        crate::output::write_file_atomic(p, b).map_err(std::io::Error::other)
    })?;
    Ok(st.commit(Some(docs.fingerprint), docs.unverified)?)
}

/// A loaded solution folder.
#[derive(Debug, Clone)]
pub struct LoadedSolution {
    /// The configuration it was solved with.
    pub cfg: Config,
    /// The chain of chain.json.
    pub chain: EstimatedChain,
    /// The solver's disturbance states (chain cells).
    pub cells: Vec<usize>,
    /// The problem.
    pub problem: SuavProblem,
    /// The solution.
    pub solution: sdcoc::Solution,
    /// The folder's manifest (checked): its fingerprint, and why the solve is not verified.
    pub manifest: Manifest,
}

/// Reads a `chain.json` written by `suav mission` or `suav solve` (its `generator` block is
/// ignored).
pub fn read_chain_json(path: &Path) -> Result<EstimatedChain> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| input(path, format!("not JSON: {e}")))?;
    if let Some(o) = v.as_object_mut() {
        o.remove("generator");
    }
    let file: sdcoc::markov::ChainFile =
        serde_json::from_value(v).map_err(|e| input(path, format!("not a chain file: {e}")))?;
    EstimatedChain::from_file(file).map_err(|e| input(path, format!("invalid chain: {e}")))
}

/// Loads a solution folder written by `suav solve` (or [`save`]): its manifest is required and
/// every file checked against it; its configuration, chain and solution must match the
/// fingerprint it records.
pub fn load(dir: &Path) -> Result<LoadedSolution> {
    let manifest = Manifest::read_verified(dir)?;
    let Some(stored) = manifest.fingerprint.clone() else {
        return Err(input(
            dir,
            format!(
                "not a solution folder (its manifest, written by `suav {}`, has no solution \
                 fingerprint); give a folder written by `suav solve`",
                manifest.command
            ),
        ));
    };
    let cfg_path = dir.join("config.toml");
    let cfg = Config::from_file(&cfg_path)?;
    let chain = read_chain_json(&dir.join("chain.json"))?;
    let (cells, transitions, problem) = experiment::problem_of(&cfg, &chain)?;
    let solution = sdcoc::Solution::load(&dir.join("solution.sdcoc"))?;
    let grid = cfg.grid.grid(&cfg.params)?;
    let scfg = cfg.solver.to_sdcoc();
    let of_files = Fingerprint::of(&cfg.params, &grid, &transitions, &scfg);
    let of_solution = Fingerprint::of(&cfg.params, &solution.grid, &solution.chain, &scfg);
    for (what, fp) in [
        ("config.toml and chain.json", of_files),
        ("solution.sdcoc", of_solution),
    ] {
        let parts = stored.differences(&fp);
        if !parts.is_empty() {
            return Err(input(
                dir,
                format!(
                    "the {} of {what} differ from the solution's fingerprint in its manifest: \
                     the folder's files do not belong to one solve; solve again",
                    parts.join(", ")
                ),
            ));
        }
    }
    Ok(LoadedSolution {
        cfg,
        chain,
        cells,
        problem,
        solution,
        manifest,
    })
}

/// A solution folder read back whole: its configuration, the [`Setup`] it was solved on (the
/// mission of `mission.csv`, the chain of `chain.json`) and the solve's report (the solution,
/// and the bounds, sweeps and seconds that `solve.json` records).
#[derive(Debug)]
pub struct LoadedRun {
    /// The configuration it was solved with.
    pub cfg: Config,
    /// Mission, chain, problem and grid of the solve.
    pub setup: Setup,
    /// The solve's report.
    pub report: sdcoc::solver::Report,
    /// The folder's manifest (checked).
    pub manifest: Manifest,
}

/// Loads a solution folder as [`load`] does, and rebuilds its [`Setup`] and report (for
/// writers that take them, such as [`crate::matfile::write_mat`], and for the Python
/// package's `Solution.load`). A `solve.json` that cannot be read leaves the report's bounds
/// unset and its counts not-a-number.
pub fn load_run(dir: &Path) -> Result<LoadedRun> {
    let l = load(dir)?;
    let mission = Mission::from_mission_csv(&dir.join("mission.csv"))?;
    let doc = SolveDocument::read(dir).ok();
    let report = sdcoc::solver::Report {
        bounds: doc.as_ref().and_then(|d| d.bounds),
        sweeps: doc.as_ref().map_or(f64::NAN, |d| d.sweeps),
        solve_seconds: doc.as_ref().map_or(f64::NAN, |d| d.seconds),
        stop_tolerance: doc
            .as_ref()
            .map(|d| d.stop_tolerance)
            .filter(|t| !t.is_nan())
            .unwrap_or(l.solution.config.epsilon),
        solution: l.solution,
    };
    let setup = Setup {
        mission,
        chain: l.chain,
        cells: l.cells,
        transitions: report.solution.chain.clone(),
        problem: l.problem,
        grid: report.solution.grid.clone(),
    };
    Ok(LoadedRun {
        cfg: l.cfg,
        setup,
        report,
        manifest: l.manifest,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{AxisSpec, GridConfig};

    /// A tiny configuration: one HWFET cycle, a 4 x 3 x 5 grid, a coarse chain.
    fn tiny(power_bins: usize) -> Config {
        let mut cfg = Config::default();
        cfg.mission.repetitions = 1;
        cfg.mission.chain.power_bins = power_bins;
        cfg.mission.chain.gamma_bins = 2;
        cfg.grid = GridConfig {
            soc: AxisSpec::uniform(0.2, 0.8, 4),
            fuel_g: AxisSpec::uniform(2.0, 9.0, 3),
            p_fc: AxisSpec {
                points: Some(5),
                ..AxisSpec::default()
            },
            ..GridConfig::paper()
        };
        cfg.solver.epsilon = 1e-6;
        cfg
    }

    /// Solves `cfg` and saves its solution folder into `dir`.
    fn solved(cfg: &Config, dir: &Path) {
        let setup = Setup::build(cfg).unwrap();
        let instance = setup.instance().unwrap();
        let report = sdcoc::solver::Executor::new(&instance, cfg.solver.to_sdcoc())
            .certified_bounds()
            .run()
            .unwrap();
        save(dir, cfg, &setup, &report, false).unwrap();
    }

    /// Hashes the folder's files again into its manifest, keeping the recorded fingerprint:
    /// the manifest then vouches for every byte, and only recomputing the fingerprint from
    /// the files can tell that they are not the solve's.
    fn rehash(dir: &Path) {
        let old = Manifest::read(dir).unwrap();
        let mut m = Manifest::of_tree(dir, &old.command).unwrap();
        m.fingerprint = old.fingerprint;
        m.unverified = old.unverified;
        m.write(dir).unwrap();
        Manifest::read_verified(dir).unwrap();
    }

    /// The folder's `config.toml` with `edit` applied, written back and re-hashed.
    fn with_config(dir: &Path, edit: impl Fn(&mut Config)) {
        let path = dir.join("config.toml");
        let mut cfg = Config::from_file(&path).unwrap();
        edit(&mut cfg);
        std::fs::write(&path, toml::to_string(&cfg).unwrap()).unwrap();
        rehash(dir);
    }

    fn refusal(dir: &Path) -> String {
        load(dir).unwrap_err().to_string()
    }

    #[test]
    fn files_changed_and_rehashed_are_caught_by_the_fingerprint_naming_the_part() {
        let tmp = tempfile::tempdir().unwrap();
        let (base, other) = (tmp.path().join("base"), tmp.path().join("other"));
        solved(&tiny(4), &base);
        solved(&tiny(3), &other);
        load(&base).unwrap();
        let copy = |name: &str| {
            let d = tmp.path().join(name);
            std::fs::create_dir_all(&d).unwrap();
            for e in std::fs::read_dir(&base).unwrap() {
                let e = e.unwrap();
                if e.file_type().unwrap().is_file() {
                    std::fs::copy(e.path(), d.join(e.file_name())).unwrap();
                }
            }
            load(&d).unwrap();
            d
        };
        // the parts the refusal names (exactly those)
        let says = |dir: &Path, parts: &str| {
            let msg = refusal(dir);
            let tail = " of config.toml and chain.json differ from the solution's fingerprint \
                        in its manifest";
            let named = msg
                .split_once(tail)
                .and_then(|(head, _)| head.rsplit_once("the "))
                .map(|(_, p)| p.to_string());
            assert_eq!(named.as_deref(), Some(parts), "{msg}");
        };
        // the parameters: another battery capacity
        let d = copy("params");
        with_config(&d, |c| c.params.battery.capacity_c = 10_000.0);
        says(&d, "parameters");
        // the grid: another SOC axis
        let d = copy("grid");
        with_config(&d, |c| c.grid.soc = AxisSpec::uniform(0.2, 0.8, 5));
        says(&d, "grid");
        // the solver settings: another delta
        let d = copy("solver");
        with_config(&d, |c| c.solver.delta = 0.9);
        says(&d, "solver");
        // the chain: another solve's chain.json
        let d = copy("chain");
        std::fs::copy(other.join("chain.json"), d.join("chain.json")).unwrap();
        rehash(&d);
        says(&d, "chain");
        // two parts at once are both named
        let d = copy("two");
        with_config(&d, |c| {
            c.params.battery.capacity_c = 10_000.0;
            c.solver.delta = 0.9;
        });
        says(&d, "parameters, solver");
    }
}
