//! Running the points of a sweep: each point is the pipeline of `suav solve` and `suav
//! simulate` on its configuration (the mission and its chain, [`Setup::from_chain`], the
//! solve by [`sdcoc::solver::Executor`] with certified bounds, the closed loop of
//! [`experiment::closed_loop`] from each scenario), its result written atomically to
//! `points/NNNNNN.json`.
//!
//! A rerun skips the points whose result file is there with the planned fingerprint (resume
//! after a crash, a kill or a time limit); a point whose pipeline fails records the error in
//! its file (status `failed`) and the others go on; `retry_failed` runs failed points again.
//! Points that share their parameters and mission settings share the mission and its chain
//! (built once per runner).

use super::SweepError;
use super::plan::{POINTS_DIR, Plan};
use crate::experiment::{self, Setup};
use crate::mission::Mission;
use crate::{Config, Result};
use sdcoc::markov::EstimatedChain;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Which points a runner takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Selection {
    /// Every point.
    All,
    /// Shard `k` of `n` (0-based `k`): the `k`-th of `n` contiguous blocks of points.
    Shard {
        /// This shard, `0 <= k < n`.
        k: usize,
        /// Shards in all.
        n: usize,
    },
    /// One point.
    Index(usize),
}

impl Selection {
    /// The indices of the selection among `total` points.
    pub fn indices(&self, total: usize) -> std::result::Result<Vec<usize>, String> {
        match *self {
            Selection::All => Ok((0..total).collect()),
            Selection::Shard { k, n } => {
                if n == 0 || k >= n {
                    return Err(format!(
                        "shard {k}/{n}: expected K/N with N >= 1 and 0 <= K < N"
                    ));
                }
                Ok((k * total / n..(k + 1) * total / n).collect())
            }
            Selection::Index(i) if i < total => Ok(vec![i]),
            Selection::Index(i) => Err(format!(
                "index {i}: the sweep has {total} points (0 to {})",
                total.saturating_sub(1)
            )),
        }
    }
}

/// How a point ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PointStatus {
    /// Solved and flown.
    Done,
    /// The pipeline refused it (its error is recorded).
    Failed,
}

/// The solve of a point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveFigures {
    /// Iterations (or passes).
    pub iterations: usize,
    /// Whether it converged.
    pub converged: bool,
    /// Whether it converged with certified bounds.
    pub verified: bool,
    /// Nodes of the state grid.
    pub grid_states: usize,
    /// Disturbance states (occupied chain cells).
    pub disturbance_states: usize,
}

/// One scenario flown at a point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioFigures {
    /// The scenario's name.
    pub name: String,
    /// The start `(SOC_0, M_FR,0 [g], P_FC,0 [W])`.
    pub x0: [f64; 3],
    /// Mean exit time \[s\].
    pub mean_exit_s: f64,
    /// 95% interval of the mean \[s\].
    pub ci95_s: [f64; 2],
    /// Sample standard deviation \[s\].
    pub std_exit_s: f64,
    /// The value the solve predicts from the start \[s\] (for delta = 1 the expected exit time).
    pub predicted_s: f64,
    /// Mean SOC of the runs at their exit \[-\].
    pub soc_at_exit: f64,
    /// Runs per exit cause.
    pub exit_causes: BTreeMap<String, usize>,
    /// Runs.
    pub runs: usize,
}

/// Wall-clock seconds of a point (not part of its numbers: they differ from run to run).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// Mission, chain and problem.
    pub setup_s: f64,
    /// The solve.
    pub solve_s: f64,
    /// The closed loops.
    pub simulate_s: f64,
    /// The whole point.
    pub total_s: f64,
    /// Whether the mission and chain came from an earlier point of the same runner.
    pub mission_reused: bool,
}

/// The result file of one point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointResult {
    /// The point's index.
    pub index: usize,
    /// The planned fingerprint of its configuration.
    pub fingerprint: String,
    /// How it ended.
    pub status: PointStatus,
    /// Why it failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The aircraft's mass \[kg\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
    /// The solve.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solve: Option<SolveFigures>,
    /// The scenarios, in the sweep file's order.
    #[serde(default)]
    pub scenarios: Vec<ScenarioFigures>,
    /// Seconds.
    pub wall: Wall,
}

/// What a run tells as it goes (nothing by default).
pub trait RunObserver {
    /// The run starts: `to_run` points to compute, `skipped` already finished.
    fn begin(&mut self, _to_run: usize, _skipped: usize) {}
    /// A point is finished (done or failed) and its file written.
    fn point(&mut self, _result: &PointResult) {}
}

/// An observer that ignores everything.
pub struct Quiet;

impl RunObserver for Quiet {}

/// The result file of point `index` in a sweep folder.
pub fn point_path(dir: &Path, index: usize) -> PathBuf {
    dir.join(POINTS_DIR).join(format!("{index:06}.json"))
}

/// Reads the result file of point `index`, if there is a readable one.
pub fn read_point(dir: &Path, index: usize) -> Option<PointResult> {
    let text = std::fs::read_to_string(point_path(dir, index)).ok()?;
    serde_json::from_str(&text).ok()
}

/// What a run did.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct RunSummary {
    /// Points computed and done.
    pub done: usize,
    /// Points computed and failed.
    pub failed: usize,
    /// Points skipped, already finished.
    pub skipped: usize,
}

/// The missions and chains a runner has built, by the parameters and mission settings they
/// depend on (at most [`MISSION_CACHE`] kept).
#[derive(Default)]
pub struct MissionCache {
    entries: HashMap<String, Arc<(Mission, EstimatedChain)>>,
}

/// The most missions a runner keeps.
pub const MISSION_CACHE: usize = 16;

impl MissionCache {
    /// The mission and chain of `cfg`, built or reused (`true` when reused).
    pub fn get(&mut self, cfg: &Config) -> Result<(Arc<(Mission, EstimatedChain)>, bool)> {
        let key = crate::output::sha256_hex(
            &serde_json::to_vec(&(&cfg.params, &cfg.mission)).unwrap_or_default(),
        );
        if let Some(e) = self.entries.get(&key) {
            return Ok((e.clone(), true));
        }
        let mission = Mission::from_config(&cfg.params, &cfg.mission)?;
        let chain = mission.chain(&cfg.mission.chain)?;
        if self.entries.len() >= MISSION_CACHE {
            self.entries.clear();
        }
        let e = Arc::new((mission, chain));
        self.entries.insert(key, e.clone());
        Ok((e, false))
    }
}

/// Solves and flies one point's configuration, on the caller's rayon pool (the solve's
/// `threads` unset: the current pool).
pub fn compute(
    plan: &Plan,
    cfg: &Config,
    cache: &mut MissionCache,
    wall: &mut Wall,
) -> Result<(f64, SolveFigures, Vec<ScenarioFigures>)> {
    let t0 = Instant::now();
    let (entry, reused) = cache.get(cfg)?;
    wall.mission_reused = reused;
    let setup = Setup::from_chain(cfg, entry.0.clone(), entry.1.clone())?;
    // A point estimated beyond `solver.max_estimated_hours` fails before it solves.
    crate::limits::check_solve(&setup, &cfg.solver)?;
    let instance = setup.instance()?;
    wall.setup_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let report = sdcoc::solver::Executor::new(&instance, cfg.solver.to_sdcoc())
        .certified_bounds()
        .run()?;
    wall.solve_s = t1.elapsed().as_secs_f64();
    let sol = &report.solution;
    let solve = SolveFigures {
        iterations: sol.iterations,
        converged: sol.termination == sdcoc::Termination::Converged,
        verified: sol.termination == sdcoc::Termination::Converged
            && report.bounds.is_some_and(|b| b.verified),
        grid_states: sol.grid.n_nodes(),
        disturbance_states: setup.cells.len(),
    };
    let t2 = Instant::now();
    let init = setup.initial_distribution();
    let mut scenarios = Vec::new();
    for s in &plan.spec.scenarios {
        let x0 = [
            s.soc0,
            s.m_fr0_g.unwrap_or(cfg.simulation.m_fr0_g),
            s.p_fc0_w.unwrap_or(cfg.simulation.p_fc0_w),
        ];
        crate::settings::check_start_state(&cfg.params, x0)?;
        let r = experiment::closed_loop(&setup.problem, sol, x0, &init, &cfg.simulation, true)?;
        let predicted_s = experiment::predicted_value_s(&setup.problem, sol, x0, &init);
        let mut exit_causes = BTreeMap::new();
        for c in &r.exit_cause {
            *exit_causes.entry(c.to_string()).or_insert(0) += 1;
        }
        let soc_at_exit = r.mc.trajectories.as_ref().map_or(f64::NAN, |t| {
            t.iter()
                .map(|tr| tr.x[tr.x.len().saturating_sub(3)])
                .sum::<f64>()
                / t.len().max(1) as f64
        });
        scenarios.push(ScenarioFigures {
            name: s.name.clone(),
            x0,
            mean_exit_s: r.mean_exit_s,
            ci95_s: [r.ci95_s.0, r.ci95_s.1],
            std_exit_s: r.std_exit_s,
            predicted_s,
            soc_at_exit,
            exit_causes,
            runs: r.exit_s.len(),
        });
    }
    wall.simulate_s = t2.elapsed().as_secs_f64();
    Ok((cfg.params.airframe.mass_kg, solve, scenarios))
}

/// Runs point `index` of `plan` on the current rayon pool and returns its result (a failure
/// of the pipeline is a failed result, not an error).
pub fn run_point(plan: &Plan, index: usize, cache: &mut MissionCache) -> PointResult {
    let t0 = Instant::now();
    let mut wall = Wall::default();
    let fingerprint = plan
        .points
        .get(index)
        .map(|p| p.fingerprint.clone())
        .unwrap_or_default();
    let outcome = plan
        .config(index)
        .and_then(|cfg| compute(plan, &cfg, cache, &mut wall).map_err(Into::into));
    wall.total_s = t0.elapsed().as_secs_f64();
    match outcome {
        Ok((mass, solve, scenarios)) => PointResult {
            index,
            fingerprint,
            status: PointStatus::Done,
            error: None,
            mass_kg: Some(mass),
            solve: Some(solve),
            scenarios,
            wall,
        },
        Err(e) => PointResult {
            index,
            fingerprint,
            status: PointStatus::Failed,
            error: Some(super::chain_text(&e)),
            mass_kg: None,
            solve: None,
            scenarios: Vec::new(),
            wall,
        },
    }
}

/// Runs the selected points of the sweep in `dir` that are not finished, `threads` threads
/// each (default: rayon's, all cores), telling `observer`; failed points are run again only
/// with `retry_failed`.
pub fn run(
    dir: &Path,
    selection: Selection,
    threads: Option<usize>,
    retry_failed: bool,
    observer: &mut dyn RunObserver,
) -> std::result::Result<RunSummary, SweepError> {
    let plan = Plan::read(dir)?;
    let indices = selection
        .indices(plan.points.len())
        .map_err(|message| SweepError::Folder {
            dir: dir.to_path_buf(),
            message,
        })?;
    let finished = |i: usize| {
        read_point(dir, i).is_some_and(|r| {
            r.fingerprint == plan.points[i].fingerprint
                && (r.status == PointStatus::Done || !retry_failed)
        })
    };
    let todo: Vec<usize> = indices.iter().copied().filter(|&i| !finished(i)).collect();
    let mut summary = RunSummary {
        skipped: indices.len() - todo.len(),
        ..RunSummary::default()
    };
    observer.begin(todo.len(), summary.skipped);
    let pool = match threads {
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| SweepError::Folder {
                    dir: dir.to_path_buf(),
                    message: format!("cannot start {n} threads: {e}"),
                })?,
        ),
        None => None,
    };
    let mut cache = MissionCache::default();
    std::fs::create_dir_all(dir.join(POINTS_DIR)).map_err(|source| SweepError::Io {
        path: dir.join(POINTS_DIR),
        source,
    })?;
    for i in todo {
        let r = match &pool {
            Some(p) => p.install(|| run_point(&plan, i, &mut cache)),
            None => run_point(&plan, i, &mut cache),
        };
        let json = serde_json::to_vec_pretty(&r).map_err(|e| SweepError::Folder {
            dir: dir.to_path_buf(),
            message: format!("serialising point {i}: {e}"),
        })?;
        crate::output::write_file_atomic(&point_path(dir, i), &json)?;
        match r.status {
            PointStatus::Done => summary.done += 1,
            PointStatus::Failed => summary.failed += 1,
        }
        observer.point(&r);
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_every_point_once() {
        for total in [0, 1, 7, 8, 10] {
            for n in 1..6 {
                let mut all: Vec<usize> = (0..n)
                    .flat_map(|k| Selection::Shard { k, n }.indices(total).unwrap())
                    .collect();
                all.sort_unstable();
                assert_eq!(all, (0..total).collect::<Vec<_>>());
            }
        }
        assert!(Selection::Shard { k: 3, n: 3 }.indices(5).is_err());
        assert!(Selection::Index(5).indices(5).is_err());
    }

    #[test]
    fn points_with_the_same_mission_share_its_chain() {
        let mut base = Config::default();
        base.mission.repetitions = 1;
        let mut cache = MissionCache::default();
        let (first, reused) = cache.get(&base).unwrap();
        assert!(!reused);
        // Another grid or solver setting: the same mission and chain, not built again.
        let mut other_solve = base.clone();
        other_solve.solver.delta = 0.9;
        other_solve.grid.soc = crate::grid::AxisSpec::uniform(0.2, 0.8, 5);
        let (again, reused) = cache.get(&other_solve).unwrap();
        assert!(reused && Arc::ptr_eq(&first, &again));
        // Another airframe mass or chain setting: built again, and equal to a fresh build.
        let mut heavier = base.clone();
        heavier.params.airframe.mass_kg *= 1.1;
        let mut bins = base.clone();
        bins.mission.chain.power_bins += 1;
        for cfg in [heavier, bins] {
            let (e, reused) = cache.get(&cfg).unwrap();
            assert!(!reused && !Arc::ptr_eq(&first, &e));
            let m = Mission::from_config(&cfg.params, &cfg.mission).unwrap();
            assert_eq!(e.0.motor_power_w, m.motor_power_w);
            assert_eq!(
                e.1.cells().len(),
                m.chain(&cfg.mission.chain).unwrap().cells().len()
            );
        }
        assert_eq!(cache.entries.len(), 3);
        // At most MISSION_CACHE entries are kept.
        for k in 0..MISSION_CACHE {
            let mut c = base.clone();
            c.mission.chain.power_bins = 3 + k;
            cache.get(&c).unwrap();
        }
        assert!(cache.entries.len() <= MISSION_CACHE);
    }
}
